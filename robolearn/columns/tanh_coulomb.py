"""Smooth Coulomb friction ``Fc_j tanh(dq_j / v)``: the sign function with a velocity scale."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn.columns.term import Term, positive_scale, register

__all__ = ["TanhCoulomb"]


@register
@dataclass(frozen=True)
class TanhCoulomb(Term):
    """Coulomb friction ``Fc tanh(dq / velocity)``; ``velocity`` (> 0, in the joint's
    velocity unit) is where the friction reaches 76% of its level."""

    velocity: float = 0.1

    key = "tanh"
    prefix = "Fc"
    slot = "coulomb"
    order = 30
    what = "Coulomb friction"
    model_field = "dof_frictionloss"
    passive = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity", positive_scale("velocity", self.velocity))

    def feature(self, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        return np.tanh(dq / self.velocity)

    def d_dq(self, dq: np.ndarray) -> np.ndarray:
        return (1.0 - np.tanh(dq / self.velocity) ** 2) / self.velocity

    def arguments(self) -> tuple[float, ...]:
        return (self.velocity,)
