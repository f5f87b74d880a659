"""Rotor inertia (MuJoCo ``armature``): column ``ddq_j``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn.columns.term import Term, register

__all__ = ["Armature"]


@register
@dataclass(frozen=True)
class Armature(Term):
    """Rotor inertia on the mass matrix's diagonal, ``Ia_j ddq_j``."""

    key = "armature"
    prefix = "Ia"
    slot = "armature"
    order = 10
    what = "armature"
    model_field = "dof_armature"

    def feature(self, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        return ddq

    def d_ddq(self, dq: np.ndarray) -> np.ndarray:
        return np.ones_like(dq)
