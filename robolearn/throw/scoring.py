"""The throw's score and its one divergence rule (every throw consumer uses these).

Score (like Gymnasium's ``reacher._get_rew``): :func:`score` returns
``reward, parts`` with

    reward = -torque_weight * sum_i ||u_i||^2 - distance_weight * ||target - b_final||^2

Divergence (:func:`diverged`): an episode diverged when any state coordinate or joint
torque is non-finite or reaches :data:`DIVERGENCE_BOUND` in magnitude, or when MuJoCo
reset the simulation after a bad acceleration (the time jumps back). A diverged
episode scores :data:`DIVERGENCE_PENALTY`, which lies below every score a
non-diverged episode can reach: with every state and torque inside the bound the
costs are bounded (:func:`worst_finite_cost`; :func:`robolearn.throw.get_profile`
refuses weights for which that bound is not far above the penalty). Its parts say so:
``diverged`` is True, the costs are ``inf`` and the final ball position is NaN
(unknown: what MuJoCo leaves after a reset is not the throw's outcome).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from robolearn import validate
from robolearn.errors import ArgumentTypeError, ParameterError

# the bounds belong to the profiles (get_profile checks the weights against them)
from robolearn.throw.profiles import (
    DIVERGENCE_BOUND,
    DIVERGENCE_PENALTY,
    ThrowProfile,
    worst_finite_cost,
)

__all__ = [
    "DIVERGENCE_BOUND",
    "DIVERGENCE_PENALTY",
    "distance_cost",
    "diverged",
    "diverged_from_peaks",
    "diverged_steps",
    "score",
    "torque_cost",
    "worst_finite_cost",
]

def diverged(segments: Iterable[tuple[np.ndarray, np.ndarray]], expected_time: float) -> np.ndarray:
    """The divergence rule: one flag per episode.

    Parameters
    ----------
    segments : list of (states, sensors)
        Consecutive pieces of a batch of episodes: ``states`` (B, n, nstate)
        full-physics states (time in column 0) after each physics step, ``sensors``
        (B, n, nsensor) the torque sensors (or all sensors) during each step.
    expected_time : float
        Simulation time at the end of the last segment when nothing was reset.

    Returns
    -------
    ndarray (B,) of bool
    """
    segments = _check_segments(segments)
    validate.finite("expected_time", expected_time)
    peak = upeak = 0.0
    with np.errstate(invalid="ignore", over="ignore"):
        for states, sens in segments:
            # |time| <= the episode length, far below the bound: include it, so that the
            # reduction runs over whole contiguous rows. NaN propagates through max.
            peak = np.maximum(peak, _peak(states))
            upeak = np.maximum(upeak, _peak(sens))
    return diverged_from_peaks(segments[-1][0][:, -1, 0], peak, upeak, expected_time)


def _check_segments(segments) -> list:
    """``segments`` as a non-empty list of ``(states (B, n, nstate), sensors (B, n, k))``."""
    if isinstance(segments, (str, bytes, np.ndarray)) or not isinstance(segments, Iterable):
        raise ArgumentTypeError("segments", f"must be a list of (states, sensors) pairs, got "
                                f"{type(segments).__name__}")
    out = []
    for i, seg in enumerate(segments):
        if isinstance(seg, (str, bytes)) or not isinstance(seg, Sequence | np.ndarray) or len(seg) != 2:
            raise ParameterError("segments", f"entry {i} is not a (states, sensors) pair")
        states, sens = (x if isinstance(x, np.ndarray) and x.dtype.kind == "f"
                        else validate.array("segments", x, finite=False) for x in seg)
        if states.ndim != 3 or states.shape[2] < 1 or sens.ndim < 2 or sens.shape[0] != states.shape[0]:
            raise ParameterError("segments", f"entry {i}: states must be (B, n, nstate) and sensors "
                                 f"(B, n, k), got {states.shape} and {sens.shape}")
        out.append((states, sens))
    if not out or out[-1][0].shape[1] == 0:
        raise ParameterError("segments", "needs at least one segment with a step")
    return out


def _peak(x: np.ndarray) -> np.ndarray:
    """``|x|.max()`` per episode (first axis) without an ``abs`` temporary; NaN propagates."""
    flat = x.reshape(x.shape[0], -1)
    return np.maximum(flat.max(axis=1), -flat.min(axis=1))


def diverged_from_peaks(final_time, state_peak, torque_peak, expected_time: float) -> np.ndarray:
    """The rule itself, on per-episode summaries (how :func:`diverged` and packed runs apply it).

    Parameters
    ----------
    final_time : ndarray (B,)
        Simulation time after the last step.
    state_peak, torque_peak : ndarray (B,)
        Largest magnitude of any state coordinate / joint torque over the episode (NaN if
        any was NaN).
    expected_time : float
        The final time when nothing was reset.
    """
    with np.errstate(invalid="ignore"):
        bad = ~(np.abs(final_time - expected_time) <= 1e-6 * max(expected_time, 1.0))
        bad |= ~(state_peak < DIVERGENCE_BOUND)
        bad |= ~(torque_peak < DIVERGENCE_BOUND)
    return bad


def diverged_steps(states: np.ndarray, sensors: np.ndarray, timestep: float) -> np.ndarray:
    """The rule of :func:`diverged` step by step: (B, n) flags of one episode-long segment.

    ``states`` (B, n, nstate) after each physics step (time in column 0, the episode
    starting at t = 0) and ``sensors`` (B, n, nsensor) during it. Used to cut a recorded
    rollout where it diverged; :func:`diverged` of the same arrays is ``.any(axis=1)``.
    """
    n = states.shape[1]
    expected = np.arange(1, n + 1) * timestep
    with np.errstate(invalid="ignore", over="ignore"):
        bad = ~(np.abs(states[:, :, 0] - expected) <= 1e-6 * np.maximum(expected, 1.0))
        bad |= ~(np.abs(states).max(axis=2) < DIVERGENCE_BOUND)
        bad |= ~(np.abs(sensors).max(axis=2) < DIVERGENCE_BOUND)
    return bad


def torque_cost(profile: ThrowProfile, usq) -> np.ndarray:
    """``torque_weight * usq / n_substeps`` for ``usq`` = sum of ``||u||^2`` over physics steps."""
    with np.errstate(over="ignore", invalid="ignore"):
        return profile.torque_weight * np.asarray(usq, dtype=float) / profile.n_substeps


def distance_cost(profile: ThrowProfile, ball) -> np.ndarray:
    """``distance_weight * ||target - ball||^2`` for ball positions (..., 2)."""
    with np.errstate(over="ignore", invalid="ignore"):
        diff = np.asarray(profile.target, dtype=float) - np.asarray(ball, dtype=float)
        return profile.distance_weight * (diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1])


def score(profile: ThrowProfile, usq: np.ndarray, ball_final: np.ndarray,
          diverged_flags: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    """Rewards and their parts for a batch of episodes.

    Parameters
    ----------
    profile : ThrowProfile
    usq : array_like (B,)
        Sum over all physics steps of the squared joint torques ``||u||^2``.
    ball_final : array_like (B, 2)
        Ball position at the last step.
    diverged_flags : array_like (B,) of bool or None
        :func:`diverged` of the episodes (None: none diverged).

    Returns
    -------
    reward : ndarray (B,)
    parts : dict
        ``torque_cost``, ``distance_cost`` (B,), ``ball_final`` (B, 2) and ``diverged``
        (B,) bool; a diverged episode has infinite costs and a NaN ball position.
    """
    validate.instance("profile", profile, ThrowProfile)
    usq = validate.array("usq", usq, ndim=(0, 1), finite=False)
    ball_final = validate.array("ball_final", ball_final, shape=(..., 2), finite=False)
    tc = np.array(torque_cost(profile, usq), dtype=float, ndmin=1)
    ball = np.array(ball_final, dtype=float, ndmin=2)
    if ball.ndim != 2 or ball.shape[0] != tc.shape[0]:
        raise ParameterError("ball_final", f"needs one (x, z) per episode ({tc.shape[0]}), got "
                             f"shape {np.shape(ball_final)}")
    if diverged_flags is not None:
        flags = np.asarray(diverged_flags)
        if flags.dtype.kind not in "biu" or flags.shape not in ((tc.shape[0],), ()):
            raise ParameterError("diverged_flags", f"needs one bool per episode ({tc.shape[0]}), "
                                 f"got {flags.dtype} of shape {flags.shape}")
    dc = np.array(distance_cost(profile, ball), dtype=float, ndmin=1)
    with np.errstate(over="ignore", invalid="ignore"):
        reward = -tc - dc
    bad = ~np.isfinite(reward)
    if diverged_flags is not None:
        bad |= np.asarray(diverged_flags, dtype=bool)
    if bad.any():
        reward = np.where(bad, DIVERGENCE_PENALTY, reward)
        tc[bad] = np.inf
        dc[bad] = np.inf
        ball[bad] = np.nan
    return reward, {"torque_cost": tc, "distance_cost": dc, "ball_final": ball, "diverged": bad}
