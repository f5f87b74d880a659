"""The course task in plain numpy, straight from the course's specification.

An independent implementation of the course profile, vectorised over the batch and
looping over the 100 time steps, as a user would write it in an afternoon: it shares
no code with :mod:`robolearn.dmp` or the MuJoCo engine. It is the oracle of the tests
(``tests/throw/test_env.py``) and the numpy baseline of ``benchmarks/bench_throw.py``; it
is not a second simulator of the library (use :class:`robolearn.throw.ThrowEnv`).

Specification (course exercise): DMPs with 5 basis functions per joint, 100 points of
0.01 s, ``alpha = 25``, ``beta = alpha / 4``, ``alpha_z = 8/3``, ``tau = 1``, centres
``exp(-alpha_z k / 4)``, widths ``0.5 / (0.65 (c_{k+1} - c_k)^2)``, start = goal =
``(-pi, 0)``; unit-inertia joints ``qd += u dt, q += qd dt`` under the PD law
``u = 1400 (q_des - q) + 2 sqrt(1400) (qd_des - qd)``; the ball sits on the end effector
up to step 50 and then flies by explicit Euler under g = 10; reward
``-1e-4 sum ||u||^2 - 1e4 ||(2, 1) - b_final||^2``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["course_throw"]


def course_throw(thetas: np.ndarray) -> dict[str, np.ndarray]:
    """Simulate a batch of course throws; arrays have the batch on their first axis.

    Parameters
    ----------
    thetas : ndarray (B, 10) or (10,)

    Returns
    -------
    dict
        ``reward``, ``torque``, ``dist`` (B,); ``q``, ``qd``, ``b``, ``bd``, ``q_des``,
        ``qd_des`` (B, 100, 2); ``u`` (B, 99, 2).
    """
    w = np.atleast_2d(np.asarray(thetas, dtype=float))
    nb = w.shape[0]
    dt, n = 0.01, 100
    alpha, tau, alpha_z = 25.0, 1.0, 8.0 / 3.0
    beta = alpha / 4.0
    start = np.array([-np.pi, 0.0])
    goal = start
    c = np.exp(-alpha_z * np.arange(5) / 4.0)
    h = np.empty(5)
    h[:4] = 0.5 / (0.65 * np.diff(c) ** 2)
    h[4] = h[3]
    w = w.reshape(nb, 2, 5)
    q_des = np.empty((nb, n, 2))
    qd_des = np.empty((nb, n, 2))
    q_des[:, 0] = start
    qd_des[:, 0] = 0.0
    x = 1.0
    for i in range(n - 1):
        psi = np.exp(-h * (x - c) ** 2)
        f = (w @ psi) * x / psi.sum()
        qdd = (alpha * (beta * (goal - q_des[:, i]) - qd_des[:, i] / tau) + f) * tau**2
        qd_des[:, i + 1] = qd_des[:, i] + qdd * dt
        q_des[:, i + 1] = q_des[:, i] + qd_des[:, i + 1] * dt
        x = x - alpha_z * x * tau * dt

    def fk(q):
        a1, a12 = q[:, 0], q[:, 0] + q[:, 1]
        return np.stack([np.sin(a1) + np.sin(a12), np.cos(a1) + np.cos(a12)], axis=1)

    def ee_vel(q, qd):
        a1, a12 = q[:, 0], q[:, 0] + q[:, 1]
        w12 = qd[:, 0] + qd[:, 1]
        return np.stack([np.cos(a1) * qd[:, 0] + np.cos(a12) * w12,
                         -np.sin(a1) * qd[:, 0] - np.sin(a12) * w12], axis=1)

    kp = 1400.0
    kd = 2.0 * np.sqrt(kp)
    q = np.empty((nb, n, 2))
    qd = np.empty((nb, n, 2))
    u = np.empty((nb, n - 1, 2))
    b = np.empty((nb, n, 2))
    bd = np.empty((nb, n, 2))
    q[:, 0] = start
    qd[:, 0] = 0.0
    b[:, 0] = fk(q[:, 0])
    bd[:, 0] = 0.0
    gravity = np.array([0.0, 10.0 * dt])
    for i in range(n - 1):
        u[:, i] = kp * (q_des[:, i] - q[:, i]) + kd * (qd_des[:, i] - qd[:, i])
        qd[:, i + 1] = qd[:, i] + u[:, i] * dt
        q[:, i + 1] = q[:, i] + qd[:, i + 1] * dt
        if i <= 50:
            b[:, i + 1] = fk(q[:, i + 1])
            bd[:, i + 1] = ee_vel(q[:, i + 1], qd[:, i + 1])
        else:
            b[:, i + 1] = b[:, i] + bd[:, i] * dt
            bd[:, i + 1] = bd[:, i] - gravity
    torque = 1e-4 * (u**2).sum(axis=(1, 2))
    dist = 1e4 * ((np.array([2.0, 1.0]) - b[:, -1]) ** 2).sum(axis=1)
    return {"reward": -torque - dist, "torque": torque, "dist": dist, "q": q, "qd": qd,
            "u": u, "b": b, "bd": bd, "q_des": q_des, "qd_des": qd_des}
