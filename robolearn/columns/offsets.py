"""A constant joint-torque offset ``u0_j`` (column 1): a bias of the torque sensor or the
motor-current reading, which no MuJoCo parameter has (its value in a model file is 0)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn.columns.term import Term, register

__all__ = ["Offsets"]


@register
@dataclass(frozen=True)
class Offsets(Term):
    """Torque offset ``u0_j`` (either sign; the last columns of a regressor)."""

    key = "offsets"
    prefix = "u0"
    slot = "offsets"
    order = 100
    what = "torque offset"
    non_negative = False

    def feature(self, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        return np.ones_like(dq)
