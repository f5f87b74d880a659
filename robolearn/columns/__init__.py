"""Regressor column sets: :class:`ColumnSet` and its per-joint :class:`Term` kinds.

Below both the simulation (which applies a term as passive friction,
:class:`PassiveFriction`) and identification (whose regressor has the columns); it imports
only :mod:`robolearn.errors`.

A new friction model is one module of this package defining one registered
:class:`Term` subclass; modules are discovered here, so nothing else is edited.
"""

from __future__ import annotations

import importlib
import pkgutil

from robolearn.columns.column_set import FLAG_TERMS, ColumnSet, as_column_set, declared
from robolearn.columns.passive import PassiveFriction, passive_friction
from robolearn.columns.term import TERMS, Term, parse_term, register

for _info in pkgutil.iter_modules(__path__):
    if _info.name not in ("column_set", "term", "passive"):
        importlib.import_module(f"{__name__}.{_info.name}")
del _info

from robolearn.columns.armature import Armature  # noqa: E402
from robolearn.columns.coulomb import Coulomb  # noqa: E402
from robolearn.columns.offsets import Offsets  # noqa: E402
from robolearn.columns.sigmoid_coulomb import SigmoidCoulomb  # noqa: E402
from robolearn.columns.stribeck import Stribeck  # noqa: E402
from robolearn.columns.tanh_coulomb import TanhCoulomb  # noqa: E402
from robolearn.columns.viscous import Viscous  # noqa: E402

__all__ = ["FLAG_TERMS", "TERMS", "Armature", "ColumnSet", "Coulomb", "Offsets", "PassiveFriction",
           "SigmoidCoulomb",
           "Stribeck", "TanhCoulomb", "Term", "Viscous", "as_column_set", "declared", "parse_term",
           "passive_friction", "register"]
