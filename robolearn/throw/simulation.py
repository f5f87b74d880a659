"""What a batched rollout returns: :class:`Simulation` (private to the throw package's
engine and strategies, re-exported as :class:`robolearn.throw.Simulation`)."""

from __future__ import annotations

import numpy as np

from robolearn.throw import scoring

__all__ = ["Simulation", "packed_diverged"]


def packed_diverged(outs, packs, batch: int, expected: float) -> np.ndarray:
    """:func:`robolearn.throw.scoring.diverged` of consecutive packed segments (B,)."""
    peak = upeak = 0.0
    for (st, se), pk in zip(outs, packs, strict=True):
        sp, up, final = pk.peaks(st, se, batch)
        peak, upeak = np.maximum(peak, sp), np.maximum(upeak, up)
    return scoring.diverged_from_peaks(final, peak, upeak, expected)


class Simulation:
    """A simulated batch of B throws.

    Attributes
    ----------
    torque_sq : ndarray (B,)
        Sum over all physics steps of ``||u||^2``.
    ball : ndarray (B, 2)
        Ball position after the last step.
    diverged : ndarray (B,) of bool
        :func:`robolearn.throw.scoring.diverged`.

    :meth:`segments` gives the full states and sensors (built on demand: the course's
    packed outputs are unpacked only when asked for).
    """

    def __init__(self, torque_sq, ball, diverged, segments) -> None:
        self.torque_sq = torque_sq
        self.ball = ball
        self.diverged = diverged
        self._segments = segments

    def segments(self) -> list:
        """[(states (B, n, nstate), sensordata (B, n, nsensor)), ...] of consecutive segments.

        Call it under the engine's lock, before the next simulation (it may read the
        engine's reused buffers). Concatenated, ``states[:, k]`` is the state after physics step ``k`` and
        ``sensordata[:, k]`` the sensors evaluated during step ``k``.
        """
        if callable(self._segments):
            self._segments = self._segments()
        return self._segments

    def concatenated(self) -> tuple[np.ndarray, np.ndarray]:
        """States and sensors of all segments joined on the step axis (copies)."""
        segs = self.segments()
        if len(segs) == 1:
            s, e = segs[0]
            return s.copy(), e.copy()
        return (np.concatenate([s for s, _ in segs], axis=1),
                np.concatenate([e for _, e in segs], axis=1))
