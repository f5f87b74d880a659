"""Kinematics of the unit-length 2-link arm and the course's ball hand-over.

Pure functions on batches (leading axes are free): :func:`forward_kinematics`,
:func:`jacobian`, :func:`ee_velocity` (``J(q) qd`` without forming ``J``),
:func:`tip_pose` / :func:`tip_twist` (link 2's tip frame in 3-D, where the physical
profile's ball leaves the hand), and the course's ball hand-over with its velocity
convention, written once: :func:`hand_over` (the ball's state when it leaves the end
effector), :func:`release_ball` (the same on a batch of MuJoCo full-physics states) and
:func:`course_ball` (the ball as the course reports it, held or flying).

The convention: the course's ball flight is explicit Euler, MuJoCo's semi-implicit; the
two position sequences coincide when MuJoCo's ball velocity runs one gravity increment
``(0, g dt)`` ahead, so :func:`hand_over` adds it and :func:`course_ball` removes it
from the reported velocity (see ``models/pend2d_course.xml``).
"""

from __future__ import annotations

import numpy as np

from robolearn import validate
from robolearn.errors import ArgumentTypeError, ParameterError

__all__ = ["course_ball", "ee_velocity", "forward_kinematics", "hand_over", "jacobian",
           "release_ball", "tip_pose", "tip_twist"]


def forward_kinematics(q: np.ndarray) -> np.ndarray:
    """End-effector position ``(x, z)`` of the unit-length 2-link arm, ``q`` of shape (..., 2).

    ``p(q) = (sin q1 + sin(q1 + q2), cos q1 + cos(q1 + q2))`` (the course's convention).
    """
    q = validate.array("q", q, shape=(..., 2), finite=False)  # a diverged state stays NaN
    q12 = q[..., 0] + q[..., 1]
    return np.stack(
        [np.sin(q[..., 0]) + np.sin(q12), np.cos(q[..., 0]) + np.cos(q12)], axis=-1
    )


def jacobian(q: np.ndarray) -> np.ndarray:
    """Jacobian ``dp/dq`` of :func:`forward_kinematics`, shape (..., 2, 2)."""
    q = validate.array("q", q, shape=(..., 2), finite=False)
    q12 = q[..., 0] + q[..., 1]
    c1, c12, s1, s12 = np.cos(q[..., 0]), np.cos(q12), np.sin(q[..., 0]), np.sin(q12)
    return np.stack([np.stack([c1 + c12, c12], -1), np.stack([-s1 - s12, -s12], -1)], -2)


def ee_velocity(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """End-effector velocity ``J(q) qd`` for batches of shape (..., 2), without forming ``J``."""
    q = validate.array("q", q, shape=(..., 2), finite=False)
    qd = validate.array("qd", qd, shape=(..., 2), finite=False)
    if qd.shape != q.shape:
        raise ParameterError("qd", f"shape {qd.shape} differs from q's {q.shape}")
    q12 = q[..., 0] + q[..., 1]
    c12, s12 = np.cos(q12), np.sin(q12)
    w12 = qd[..., 0] + qd[..., 1]
    vx = np.cos(q[..., 0]) * qd[..., 0] + c12 * w12
    vz = -np.sin(q[..., 0]) * qd[..., 0] - s12 * w12
    return np.stack([vx, vz], axis=-1)


def tip_pose(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose of link 2's tip frame in the world, ``q`` of shape (..., 2).

    The arm turns about +y in the x-z plane, so the tip frame is link 2's frame turned
    by ``q1 + q2`` about y, at :func:`forward_kinematics`. Returns the position
    ``(x, 0, z)`` (..., 3) and MuJoCo's quaternion ``(w, x, y, z)`` (..., 4),
    ``(cos(a/2), 0, sin(a/2), 0)`` with ``a = q1 + q2``.
    """
    q = np.asarray(q, dtype=float)
    xz = forward_kinematics(q)
    half = 0.5 * (q[..., 0] + q[..., 1])
    zero = np.zeros_like(half)
    pos = np.stack([xz[..., 0], zero, xz[..., 1]], axis=-1)
    return pos, np.stack([np.cos(half), zero, np.sin(half), zero], axis=-1)


def tip_twist(q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear velocity of link 2's tip (world, (..., 3)) and link 2's angular velocity
    (..., 3), ``(0, qd1 + qd2, 0)``: the same in the world and in the tip's frame (the
    rotation is about y)."""
    qd = np.asarray(qd, dtype=float)
    v = ee_velocity(q, qd)
    zero = np.zeros_like(v[..., 0])
    return (np.stack([v[..., 0], zero, v[..., 1]], axis=-1),
            np.stack([zero, qd[..., 0] + qd[..., 1], zero], axis=-1))


def hand_over(q: np.ndarray, qd: np.ndarray, gravity_step: float) -> tuple[np.ndarray, np.ndarray]:
    """The course's hand-over: the simulated ball's position and velocity (..., 2) when it
    leaves the end effector: ``p(q)`` and ``J(q) qd + (0, gravity_step)`` (the gravity
    increment ``g dt`` of the convention in the module docstring)."""
    vel = ee_velocity(q, qd)
    vel[..., 1] += gravity_step
    return forward_kinematics(q), vel


def course_ball(q: np.ndarray, qd: np.ndarray, ball_q: np.ndarray, ball_v: np.ndarray,
                released, gravity_step: float) -> tuple[np.ndarray, np.ndarray]:
    """The course's ball as reported (..., 2): on the end effector while held (``p(q)``,
    ``J(q) qd``), else the simulated ball with the gravity increment taken off its
    velocity. ``released``: bool, or bool array over the leading axes. New arrays."""
    released = np.asarray(released, dtype=bool)
    pos = np.array(ball_q, dtype=float, copy=True)
    vel = np.array(ball_v, dtype=float, copy=True)
    vel[..., 1] = np.where(released, vel[..., 1] - gravity_step, vel[..., 1])
    held = ~released
    if held.any():
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        if held.ndim == 0:
            return forward_kinematics(q), ee_velocity(q, qd)
        pos[held] = forward_kinematics(q[held])
        vel[held] = ee_velocity(q[held], qd[held])
    return pos, vel


def release_ball(state: np.ndarray, columns, gravity_step: float) -> np.ndarray:
    """The course's hand-over: states (B, nstate) with the ball put on the end effector.

    The ball takes :func:`hand_over`'s position and velocity (the end effector's, plus
    the gravity increment on the vertical velocity).

    Parameters
    ----------
    state : ndarray (B, nstate)
        Full-physics states (``mjSTATE_FULLPHYSICS``).
    columns : StateColumns
        Named columns of the state (:attr:`robolearn.throw.model.ThrowLayout.state`).
    gravity_step : float
        ``g * timestep``.

    Returns
    -------
    ndarray (B, nstate)
        A new array.
    """
    mid = np.array(validate.array("state", state, ndim=2, finite=False), copy=True)
    for field in ("arm_q", "arm_v", "ball_q", "ball_v"):
        if not hasattr(columns, field):
            raise ArgumentTypeError(
                "columns", f"must be the state columns of a ThrowLayout, got {type(columns).__name__}")
    width = 1 + max(int(np.max(getattr(columns, f))) for f in ("arm_q", "arm_v", "ball_q", "ball_v"))
    if mid.shape[1] < width:
        raise ParameterError("state", f"needs at least {width} columns for these state columns, "
                             f"got shape {mid.shape}")
    validate.finite("gravity_step", gravity_step)
    mid[:, columns.ball_q], mid[:, columns.ball_v] = hand_over(
        mid[:, columns.arm_q], mid[:, columns.arm_v], gravity_step)
    return mid
