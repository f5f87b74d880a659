"""Kinematics of the unit-length 2-link arm and the course's ball hand-over.

Pure functions on batches (leading axes are free): :func:`forward_kinematics`,
:func:`jacobian`, :func:`ee_velocity` (``J(q) qd`` without forming ``J``) and
:func:`release_ball`, which puts the ball on the end effector in a batch of
MuJoCo full-physics states at the course's release.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ee_velocity", "forward_kinematics", "jacobian", "release_ball"]


def forward_kinematics(q: np.ndarray) -> np.ndarray:
    """End-effector position ``(x, z)`` of the unit-length 2-link arm, ``q`` of shape (..., 2).

    ``p(q) = (sin q1 + sin(q1 + q2), cos q1 + cos(q1 + q2))`` (the course's convention).
    """
    q = np.asarray(q, dtype=float)
    q12 = q[..., 0] + q[..., 1]
    return np.stack(
        [np.sin(q[..., 0]) + np.sin(q12), np.cos(q[..., 0]) + np.cos(q12)], axis=-1
    )


def jacobian(q: np.ndarray) -> np.ndarray:
    """Jacobian ``dp/dq`` of :func:`forward_kinematics`, shape (..., 2, 2)."""
    q = np.asarray(q, dtype=float)
    q12 = q[..., 0] + q[..., 1]
    c1, c12, s1, s12 = np.cos(q[..., 0]), np.cos(q12), np.sin(q[..., 0]), np.sin(q12)
    return np.stack([np.stack([c1 + c12, c12], -1), np.stack([-s1 - s12, -s12], -1)], -2)


def ee_velocity(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """End-effector velocity ``J(q) qd`` for batches of shape (..., 2), without forming ``J``."""
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    q12 = q[..., 0] + q[..., 1]
    c12, s12 = np.cos(q12), np.sin(q12)
    w12 = qd[..., 0] + qd[..., 1]
    vx = np.cos(q[..., 0]) * qd[..., 0] + c12 * w12
    vz = -np.sin(q[..., 0]) * qd[..., 0] - s12 * w12
    return np.stack([vx, vz], axis=-1)


def release_ball(state: np.ndarray, columns, gravity_step: float) -> np.ndarray:
    """The course's hand-over: states (B, nstate) with the ball put on the end effector.

    The ball takes the end effector's position and velocity. MuJoCo's semi-implicit
    Euler flight then equals the course's explicit-Euler flight when the ball's
    velocity runs one gravity increment ``gravity_step = g dt`` ahead (see
    ``models/pend2d_course.xml``), so that increment is added to the vertical velocity.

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
    mid = np.array(state, dtype=float, copy=True)
    q, qd = mid[:, columns.arm_q], mid[:, columns.arm_v]
    mid[:, columns.ball_q] = forward_kinematics(q)
    bd = ee_velocity(q, qd)
    bd[:, 1] += gravity_step
    mid[:, columns.ball_v] = bd
    return mid
