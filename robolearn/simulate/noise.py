"""Additive Gaussian measurement noise on the recorded channels (never on the physics)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn import validate

__all__ = ["Noise"]


@dataclass(frozen=True)
class Noise:
    """Standard deviations of additive Gaussian measurement noise per channel group."""

    q: float = 0.0
    dq: float = 0.0
    ddq: float = 0.0
    u: float = 0.0

    def __post_init__(self) -> None:
        for name in ("q", "dq", "ddq", "u"):
            validate.non_negative(f"noise {name}", getattr(self, name))

    @property
    def any(self) -> bool:
        return any(getattr(self, n) > 0 for n in ("q", "dq", "ddq", "u"))

    def apply(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, u: np.ndarray,
              rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The four channels with this noise added (unchanged, and no draws, when zero)."""
        channels = [validate.array(name, x, finite=False)
                    for name, x in (("q", q), ("dq", dq), ("ddq", ddq), ("u", u))]
        validate.instance("rng", rng, np.random.Generator, "numpy Generator")
        if not self.any:
            return q, dq, ddq, u
        return tuple(x + std * rng.standard_normal(x.shape)
                     for x, std in zip(channels, (self.q, self.dq, self.ddq, self.u), strict=True))

