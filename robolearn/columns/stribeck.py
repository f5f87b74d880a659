"""The Stribeck effect: extra friction at low speed that fades with velocity.

``Fs_j s(dq_j) exp(-(dq_j / vs)^2)``, with ``s`` the sign function or, given a smoothing
scale ``v``, ``tanh(dq / v)``. ``Fs`` is the excess of the static over the Coulomb level
(``F_static - F_coulomb >= 0``); with a Coulomb column the friction is the classical
``(Fc + (Fs_static - Fc) exp(-(dq/vs)^2)) s(dq)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn.columns.term import Term, positive_scale, register

__all__ = ["Stribeck"]


@register
@dataclass(frozen=True)
class Stribeck(Term):
    """Stribeck friction ``Fs s(dq) exp(-(dq / velocity)^2)``.

    Parameters
    ----------
    velocity
        Stribeck velocity ``vs`` (> 0): where the excess has fallen to 1/e.
    smoothing
        0 (default): ``s = sign``; > 0: ``s = tanh(dq / smoothing)`` (smooth, and a passive
        force a simulation can apply).
    """

    velocity: float = 0.1
    smoothing: float = 0.0

    key = "stribeck"
    prefix = "Fs"
    slot = "stribeck"
    order = 40
    what = "Stribeck friction"

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity", positive_scale("velocity", self.velocity))
        if self.smoothing != 0:
            object.__setattr__(self, "smoothing", positive_scale("smoothing", self.smoothing))
        else:
            object.__setattr__(self, "smoothing", 0.0)

    @property
    def passive(self) -> bool:  # type: ignore[override]
        return self.smoothing > 0

    def _s(self, dq: np.ndarray) -> np.ndarray:
        return np.sign(dq) if self.smoothing == 0 else np.tanh(dq / self.smoothing)

    def feature(self, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        return self._s(dq) * np.exp(-((dq / self.velocity) ** 2))

    def d_dq(self, dq: np.ndarray) -> np.ndarray:
        decay = np.exp(-((dq / self.velocity) ** 2))
        ds = (np.zeros_like(dq) if self.smoothing == 0
              else (1.0 - np.tanh(dq / self.smoothing) ** 2) / self.smoothing)
        return decay * (ds - self._s(dq) * 2.0 * dq / self.velocity**2)

    def arguments(self) -> tuple[float, ...]:
        return (self.velocity,) if self.smoothing == 0 else (self.velocity, self.smoothing)
