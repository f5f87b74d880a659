"""Coulomb friction (MuJoCo ``frictionloss``): column ``sign(dq_j)``.

Exact for MuJoCo's inverse dynamics whenever the joint moves (its soft friction constraint
is saturated); the smooth forms (:mod:`.tanh_coulomb`, :mod:`.sigmoid_coulomb`) fill the same
slot for real joints, whose friction changes sign smoothly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn.columns.term import Term, register

__all__ = ["Coulomb"]


@register
@dataclass(frozen=True)
class Coulomb(Term):
    """Dry friction ``Fc_j sign(dq_j)`` (its derivative is 0 wherever it exists)."""

    key = "coulomb"
    prefix = "Fc"
    slot = "coulomb"
    order = 30
    what = "Coulomb friction"
    model_field = "dof_frictionloss"

    def feature(self, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        return np.sign(dq)
