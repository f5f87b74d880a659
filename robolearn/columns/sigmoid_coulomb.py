"""Smooth Coulomb friction with an algebraic sigmoid ``Fc_j dq_j / sqrt(dq_j^2 + v^2)``.

It approaches its level more slowly than tanh (as ``1 - v^2 / (2 dq^2)``), which suits
joints whose friction keeps rising well beyond the breakaway velocity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn.columns.term import Term, positive_scale, register

__all__ = ["SigmoidCoulomb"]


@register
@dataclass(frozen=True)
class SigmoidCoulomb(Term):
    """Coulomb friction ``Fc dq / sqrt(dq^2 + velocity^2)`` (``velocity`` > 0)."""

    velocity: float = 0.1

    key = "sigmoid"
    prefix = "Fc"
    slot = "coulomb"
    order = 30
    what = "Coulomb friction"
    model_field = "dof_frictionloss"
    passive = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity", positive_scale("velocity", self.velocity))

    def feature(self, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        return dq / np.sqrt(dq * dq + self.velocity**2)

    def d_dq(self, dq: np.ndarray) -> np.ndarray:
        v2 = self.velocity**2
        return v2 / (dq * dq + v2) ** 1.5

    def arguments(self) -> tuple[float, ...]:
        return (self.velocity,)
