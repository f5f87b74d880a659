"""Viscous friction (MuJoCo ``damping``): column ``dq_j``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn.columns.term import Term, register

__all__ = ["Viscous"]


@register
@dataclass(frozen=True)
class Viscous(Term):
    """Viscous damping ``Fv_j dq_j``."""

    key = "viscous"
    prefix = "Fv"
    slot = "viscous"
    order = 20
    what = "viscous friction"
    model_field = "dof_damping"
    passive = True

    def feature(self, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        return dq

    def d_dq(self, dq: np.ndarray) -> np.ndarray:
        return np.ones_like(dq)
