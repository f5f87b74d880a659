"""Reference implementations: the course task in plain numpy, and the former weld model.

:func:`weld_model` / :func:`weld_throw`: the physical profile as it was until 2026-12 (the
ball held by a soft weld equality until the release), rolled naively, one throw per model
with one ``MjData``; the naive floor of ``benchmarks/bench_throw.py`` and the reference of
the rigid hold's measured difference (docs/throw.md).

The course task, :func:`course_throw`, straight from the course's specification:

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

__all__ = ["WELD_XML", "course_throw", "weld_controls", "weld_model", "weld_throw"]

#: The soft weld that held the physical profile's ball until 2026-12 (``models/pend2d.xml``).
WELD_XML = ('<equality><weld name="hold" body1="ball" body2="link2" anchor="0 0 1" '
            'solref="0.004 1"/></equality>')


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


def weld_model(profile=None):
    """The physical profile's former model: the free ball held by a soft weld until release.

    The flight MJCF (``models/pend2d.xml``) plus the weld equality ``hold`` it carried until
    2026-12 (ball to link 2, anchor at the tip, solref 0.004 s = 2 time steps), configured
    like the profile (:func:`robolearn.throw.model.configure_model`). Rolled with the
    weld's on/off as ``mjSTATE_EQ_ACTIVE`` control (on for the held physics steps,
    :func:`robolearn.throw.hold.holds`), it reproduces the former physical numbers; it is
    the naive floor of ``benchmarks/bench_throw.py`` and the reference of the rigid hold's
    measured difference (docs/throw.md).
    """
    import mujoco

    from robolearn.assets import model_path
    from robolearn.throw.model import configure_model
    from robolearn.throw.profiles import get_profile

    profile = get_profile("physical" if profile is None else profile)
    xml = model_path(profile.model_file).read_text()
    xml = xml.replace("<actuator>", WELD_XML + "\n  <actuator>", 1)
    model = mujoco.MjModel.from_xml_string(xml)
    configure_model(model, profile)
    return model


def weld_controls(profile, q_des: np.ndarray, qd_des: np.ndarray) -> np.ndarray:
    """Rollout controls of :func:`weld_model` (B, physics steps, 5): desired angles and rates
    held over each control step's physics steps, and the weld on (1) for the held steps."""
    from robolearn.throw.hold import holds

    n, k = profile.n_control_steps, profile.n_substeps
    batch = q_des.shape[0]
    ctrl = np.empty((batch, n, k, 5))
    ctrl[:, :, :, 0:2] = q_des[:, :n, None]
    ctrl[:, :, :, 2:4] = qd_des[:, :n, None]
    dt = profile.control_dt / k
    ctrl[:, :, :, 4] = holds(profile, np.arange(n * k) * dt).reshape(n, k)
    return ctrl.reshape(batch, n * k, 5)


def weld_initial_state(model, profile) -> np.ndarray:
    """The weld model's state at t = 0: arm at the DMP start, ball at the tip, weld on."""
    import mujoco

    from robolearn.throw.model import FULLPHYSICS, ThrowLayout, reset_data

    data = mujoco.MjData(model)
    reset_data(model, data, profile, ThrowLayout.of(model))
    state = np.empty(mujoco.mj_stateSize(model, FULLPHYSICS))
    mujoco.mj_getState(model, data, state, FULLPHYSICS)
    return state


def weld_throw(thetas: np.ndarray, profile=None, model=None) -> dict[str, np.ndarray]:
    """Throws of the former weld model, rolled naively: ``mujoco.rollout`` of one throw per
    model with one ``MjData`` (the calling thread), the weld on/off as control.

    Returns ``reward``, ``torque``, ``dist`` (B,), ``ball`` (B, 2) and ``diverged`` (B,)
    (:func:`robolearn.throw.scoring.score`), and ``states`` (B, physics steps, nstate).
    """
    import mujoco
    from mujoco import rollout

    from robolearn import dmp
    from robolearn.throw import scoring
    from robolearn.throw.model import ThrowLayout
    from robolearn.throw.profiles import get_profile

    profile = get_profile("physical" if profile is None else profile)
    model = weld_model(profile) if model is None else model
    thetas = np.atleast_2d(np.asarray(thetas, dtype=float))
    traj = dmp.trajectories(thetas, profile.dmp)
    ctrl = weld_controls(profile, traj.q, traj.qd)
    x0 = np.tile(weld_initial_state(model, profile), (thetas.shape[0], 1))
    spec = mujoco.mjtState.mjSTATE_CTRL.value | mujoco.mjtState.mjSTATE_EQ_ACTIVE.value
    states, sens = rollout.rollout(model, mujoco.MjData(model), x0, ctrl, control_spec=spec)
    lay = ThrowLayout.of(model)
    u = sens[:, :, lay.torque]
    expected = ctrl.shape[1] * model.opt.timestep
    bad = scoring.diverged([(states, u)], expected)
    reward, parts = scoring.score(profile, (u * u).reshape(len(u), -1).sum(axis=1),
                                  states[:, -1, lay.state.ball_q], bad)
    return {"reward": reward, "torque": parts["torque_cost"], "dist": parts["distance_cost"],
            "ball": parts["ball_final"], "diverged": parts["diverged"], "states": states}


def weld_difference(n: int = 100, seed: int = 0, scale: float = 300.0) -> dict[str, float]:
    """How the rigid hold differs from the former soft weld on the same thetas.

    ``n`` thetas ``~ N(0, scale^2)`` (seeded), thrown by :class:`robolearn.throw.ThrowEnv`
    ("physical": the rigid hold) and by :func:`weld_throw`. Returns the median and the
    largest relative reward difference, the median and the largest distance between the
    two final ball positions (m), the weld's largest lag behind the tip while held (m)
    and the largest difference of the ball's release velocity (m/s).
    """
    from robolearn.throw.env import ThrowEnv
    from robolearn.throw.hold import held_steps
    from robolearn.throw.kinematics import ee_velocity, forward_kinematics
    from robolearn.throw.model import ThrowLayout

    thetas = np.random.default_rng(seed).normal(scale=scale, size=(n, 10))
    with ThrowEnv("physical", nthread=0) as env:
        rigid = env.evaluate(thetas)
        profile = env.profile
    model = weld_model(profile)
    weld = weld_throw(thetas, profile, model)
    cols = ThrowLayout.of(model).state
    h = held_steps(profile)
    st = weld["states"][:, :h]
    lag = np.linalg.norm(st[:, :, cols.ball_q] - forward_kinematics(st[:, :, cols.arm_q]), axis=2)
    last = weld["states"][:, h - 1]  # the state at the release
    dv = np.linalg.norm(last[:, cols.ball_v] - ee_velocity(last[:, cols.arm_q], last[:, cols.arm_v]),
                        axis=1)
    rel = np.abs(rigid.rewards / weld["reward"] - 1.0)
    dist = np.linalg.norm(rigid.ball_final - weld["ball"], axis=1)
    return {"throws": n, "reward_rel_median": float(np.median(rel)), "reward_rel_max": float(rel.max()),
            "landing_median_m": float(np.median(dist)), "landing_max_m": float(dist.max()),
            "weld_lag_max_m": float(lag.max()), "release_velocity_max_ms": float(dv.max())}
