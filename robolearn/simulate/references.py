"""Reference movements: random minimum-jerk point-to-point segments, slowed to the limits."""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from robolearn import validate
from robolearn.errors import ArgumentTypeError, ParameterError
from robolearn.simulate.config import joint_samples, takes_model

__all__ = [
    "TORQUE_HEADROOM", "TORQUE_ROUNDS", "inverse_dynamics", "min_jerk", "point_to_point_reference",
]


def min_jerk(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 and its first two s-derivatives."""
    s = np.clip(validate.array("s", s, finite=False), 0.0, 1.0)
    p = s**3 * (10 - 15 * s + 6 * s**2)
    dp = 30 * s**2 * (1 - s) ** 2
    ddp = 60 * s * (1 - s) * (1 - 2 * s)
    return p, dp, ddp


def point_to_point_reference(
    n_samples: int,
    rate: float,
    workspace: np.ndarray,
    rng: np.random.Generator,
    segment_duration: tuple[float, float] = (0.4, 1.2),
    max_velocity: np.ndarray | None = None,
    max_torque: np.ndarray | None = None,
    torque: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random minimum-jerk movements between targets drawn uniformly in ``workspace``.

    Parameters
    ----------
    n_samples, rate
        Number of reference samples and their rate (Hz).
    workspace
        Array (n, 2) of per-joint ``[low, high]`` bounds for the targets.
    rng
        Source of the targets and segment durations.
    segment_duration
        ``(shortest, longest)`` segment duration in seconds, drawn uniformly.
    max_velocity
        Per-joint speed limit (``inf`` for none): a segment that would exceed it
        is slowed down (a minimum-jerk move peaks at ``1.875 * distance / duration``).
    max_torque, torque
        Per-joint force limit and a function ``torque(q, dq, ddq) -> (k, n)`` of the
        forces a reference needs (e.g. inverse dynamics): segments that need more
        than :data:`TORQUE_HEADROOM` of a limit are slowed down, for up to
        :data:`TORQUE_ROUNDS` rounds (a move that gravity alone makes infeasible
        stays; the simulator counts saturated samples).

    Returns
    -------
    q, dq, ddq : ndarray, shape (n_samples, n)
        The reference and its derivatives; it starts at rest at the first target.
    """
    n_samples = validate.positive_int("n_samples", n_samples)
    rate = validate.positive("rate", rate)
    workspace = validate.array("workspace", workspace, shape=(None, 2), min_size=2)
    validate.instance("rng", rng, np.random.Generator, "numpy Generator")
    shortest, longest = validate.array("segment_duration", segment_duration, shape=(2,))
    if not 0 < shortest <= longest:
        raise ParameterError("segment_duration", f"must be (shortest, longest) with 0 < shortest <= "
                             f"longest, got {tuple(segment_duration)}")
    if shortest * rate < 1.0:  # else the segments of a long reference are countless
        raise ParameterError("segment_duration", f"the shortest segment ({shortest:g} s) must last at "
                             f"least one sample period (1 / rate = {1.0 / rate:g} s)")
    n = len(workspace)
    validate.check_memory("n_samples", 8.0 * n_samples * (4 * n + 2), f"a reference of {n_samples} samples")
    if max_velocity is not None:
        validate.array("max_velocity", max_velocity, shape=(n,), finite=False)
    if max_torque is not None:
        validate.array("max_torque", max_torque, shape=(n,), finite=False)
    if torque is not None and not callable(torque):
        raise ArgumentTypeError("torque", "must be a function torque(q, dq, ddq), got "
                                f"{type(torque).__name__}")
    lo, hi = workspace[:, 0], workspace[:, 1]
    t = np.arange(n_samples) / rate
    total = t[-1] + 1.0 / rate
    edges = [0.0]
    while edges[-1] < total:
        edges.append(edges[-1] + rng.uniform(*segment_duration))
    n_seg = len(edges) - 1
    targets = lo + (hi - lo) * rng.random((n_seg + 1, len(lo)))
    bounds = np.asarray(edges)
    if max_velocity is not None and np.any(np.isfinite(max_velocity)):
        vmax = np.asarray(max_velocity, dtype=float)
        vmax = np.where(vmax > 0, vmax, np.inf)
        needed = 1.875 * np.max(np.abs(np.diff(targets, axis=0)) / vmax, axis=1)
        bounds = np.concatenate([[0.0], np.cumsum(np.maximum(np.diff(bounds), needed))])
    ref = _min_jerk_segments(t, bounds, targets)
    if torque is None or max_torque is None or not np.any(np.isfinite(max_torque)):
        return ref
    limit = np.where(np.asarray(max_torque, float) > 0, np.asarray(max_torque, float), np.inf)
    step = max(1, min(n_samples // 20_000, int(rate * segment_duration[0] / 10)))
    probe = np.arange(0, n_samples, step)
    for _ in range(TORQUE_ROUNDS):
        seg = np.clip(np.searchsorted(bounds, t[probe], side="right") - 1, 0, n_seg - 1)
        need = np.max(np.abs(torque(*(x[probe] for x in ref))) / limit, axis=1) / TORQUE_HEADROOM
        ratio = np.ones(n_seg)
        np.maximum.at(ratio, seg, need)
        if ratio.max() <= 1.0:
            break
        bounds = np.concatenate([[0.0], np.cumsum(np.diff(bounds) * np.minimum(ratio, 4.0))])
        ref = _min_jerk_segments(t, bounds, targets)
    return ref


#: Share of a declared force limit a reference may need (the rest is left for feedback).
TORQUE_HEADROOM = 0.8
#: Rounds of slowing down segments whose reference needs more than the force limits.
TORQUE_ROUNDS = 6


def _min_jerk_segments(t: np.ndarray, bounds: np.ndarray, targets: np.ndarray):
    """Minimum-jerk moves from ``targets[k]`` to ``targets[k + 1]`` over ``bounds[k]..bounds[k + 1]``."""
    n_seg = len(bounds) - 1
    seg = np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, n_seg - 1)
    duration = (bounds[seg + 1] - bounds[seg])[:, None]
    s = ((t - bounds[seg]) / duration[:, 0])[:, None]
    p, dp, ddp = min_jerk(s)
    delta = targets[seg + 1] - targets[seg]
    return targets[seg] + delta * p, delta * dp / duration, delta * ddp / duration**2


@takes_model
def inverse_dynamics(model: mujoco.MjModel, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
    """``qfrc_inverse`` of :func:`mujoco.mj_inverse` at each sample (a loop; used on a subsample)."""
    q = joint_samples("q", q, model.nq)
    dq, ddq = joint_samples("dq", dq, model.nv), joint_samples("ddq", ddq, model.nv)
    if not len(q) == len(dq) == len(ddq):
        raise ParameterError("dq", f"q, dq and ddq have {len(q)}, {len(dq)} and {len(ddq)} samples")
    data = mujoco.MjData(model)
    out = np.empty_like(q)
    for i in range(len(q)):
        data.qpos[:], data.qvel[:], data.qacc[:] = q[i], dq[i], ddq[i]
        mujoco.mj_inverse(model, data)
        out[i] = data.qfrc_inverse
    return out

