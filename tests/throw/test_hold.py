"""The physical profile's rigid hold and release (robolearn.throw.hold), against closed forms,
MuJoCo's own kinematics, the step-based users and the former weld."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robolearn import dmp
from robolearn.throw import DIVERGENCE_BOUND, ThrowEnv, get_profile, hold, reference
from robolearn.throw.kinematics import jacobian
from robolearn.throw.model import ThrowLayout, build_model, set_torque_mode
from robolearn.throw.stepping import StepEngine, ThrowStepper

THETA = np.array([300.0, 100.0, -200.0, 500.0, 200.0, -300.0, 400.0, 100.0, 0.0, -100.0])
PHYSICAL = get_profile("physical")


def _arm_model():
    spec = hold.arm_spec(PHYSICAL)
    m = spec.compile()
    return m


def test_held_ball_is_part_of_link2_with_its_mass_and_inertia():
    """M_held(q) = M_arm(q) + m J^T J + I_ball [[1, 1], [1, 1]] and the ball's weight
    acts on the joints: the rigid body model of a point mass with its sphere inertia."""
    held, arm = hold.build_held_model(PHYSICAL), _arm_model()
    assert held.neq == 0 and held.nq == 2
    ball = held.body("ball").id
    assert held.body_parentid[ball] == held.body("link2").id and held.body_jntnum[ball] == 0
    assert held.body_gravcomp[ball] == 0.0  # the arm carries the ball's weight
    m, r = 0.1, 0.05
    rng = np.random.default_rng(0)
    for q in rng.uniform(-np.pi, np.pi, size=(5, 2)):
        mats, bias = [], []
        for model in (held, arm):
            d = mujoco.MjData(model)
            d.qpos[:] = q
            mujoco.mj_forward(model, d)
            full = np.zeros((2, 2))
            mujoco.mj_fullM(model, d, full)
            mats.append(full)
            bias.append(d.qfrc_bias - d.qfrc_gravcomp)
        J = jacobian(q)
        expected = m * J.T @ J + 0.4 * m * r * r * np.ones((2, 2))
        np.testing.assert_allclose(mats[0] - mats[1], expected, atol=1e-12)
        # at rest: the bias is gravity; the ball's part is -J^T (0, -m g)
        np.testing.assert_allclose(bias[0] - bias[1], J.T @ [0.0, m * 9.81], atol=1e-12)


def test_release_state_is_mujocos_tip_pose_and_velocity():
    held = hold.build_held_model(PHYSICAL)
    d = mujoco.MjData(held)
    rng = np.random.default_rng(1)
    for q, qd in zip(rng.uniform(-3, 3, size=(5, 2)), rng.normal(scale=5, size=(5, 2)),
                     strict=True):
        d.qpos[:], d.qvel[:] = q, qd
        mujoco.mj_forward(held, d)
        b = hold.ball_states(np.r_[0.3, q, qd])
        ball = held.body("ball").id
        np.testing.assert_allclose(b[1:4], d.xpos[ball], atol=1e-14)
        np.testing.assert_allclose(b[4:8], d.xquat[ball], atol=1e-14)
        vel = np.zeros(6)  # [angular, linear] at the body origin, world frame
        mujoco.mj_objectVelocity(held, d, mujoco.mjtObj.mjOBJ_BODY, ball, vel, 0)
        np.testing.assert_allclose(b[8:11], vel[3:], atol=1e-12)
        np.testing.assert_allclose(b[11:14], vel[:3], atol=1e-12)  # about y: world = local


def test_flight_starts_on_the_tip_and_is_ballistic():
    r = ThrowEnv("physical").rollout(THETA)
    b = hold.ball_states(np.r_[0.5, r.q[50], r.qd[50]])
    np.testing.assert_array_equal(r.ball_pos[50], b[[1, 3]])
    np.testing.assert_array_equal(r.ball_vel[50], b[[8, 10]])
    dvz = np.diff(r.ball_vel[50:, 1]) / 0.01
    np.testing.assert_allclose(dvz, -9.81, rtol=1e-9)
    np.testing.assert_allclose(np.diff(r.ball_vel[50:, 0]), 0.0, atol=1e-12)


def test_ball_without_contact_steps_the_same_with_euler_as_with_implicitfast():
    """The ball model's Euler (no contact) is the MJCF's implicitfast, bit for bit."""
    model = hold.ball_spec(PHYSICAL).compile()
    hold.configure_ball(model, PHYSICAL)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    implicit = hold.ball_spec(PHYSICAL).compile()
    hold.configure_ball(implicit, PHYSICAL)
    implicit.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    x0 = hold.ball_states(np.array([[0.5, 0.3, -1.2, 6.0, -9.0]]))
    runs = [mujoco.rollout.rollout(m, mujoco.MjData(m), x0, np.zeros((1, 245, 0)))[0]
            for m in (model, implicit)]
    np.testing.assert_array_equal(runs[0], runs[1])


def test_calm_flights_cannot_reach_the_divergence_bound():
    """A flight called calm stays far inside the bound on MuJoCo's ball model (checked at
    the largest calm entries); anything larger, NaN or a ground contact is not calm."""
    model = hold.ball_spec(PHYSICAL).compile()
    hold.configure_ball(model, PHYSICAL)
    limit = 1e-4 * DIVERGENCE_BOUND
    rng = np.random.default_rng(4)
    balls = hold.ball_states(np.c_[np.full(6, 0.5), rng.uniform(-3, 3, (6, 2)),
                                   rng.normal(scale=20, size=(6, 2))])
    edge = balls[:3].copy()
    edge[:, [1, 3, 8, 10, 12]] = limit * np.array([[1, -1, 1, -1, 1], [-1, 1, -1, 1, -1],
                                                   [1, 1, -1, -1, 1]])
    balls = np.concatenate([balls, edge])
    assert hold.calm_flights(PHYSICAL, balls, 0.49).all()
    states = mujoco.rollout.rollout(model, mujoco.MjData(model), balls,
                                    np.zeros((len(balls), 245, 0)))[0]
    assert np.abs(states).max() < 0.01 * DIVERGENCE_BOUND
    np.testing.assert_allclose(states[:, -1, 0], 0.5 + 245 * 0.002, rtol=1e-12)  # no reset
    wild = np.repeat(balls[:1], 3, axis=0)
    wild[0, 8], wild[1, 12], wild[2, 3] = 1.01 * limit, -2 * limit, np.nan
    assert not hold.calm_flights(PHYSICAL, wild, 0.49).any()
    assert not hold.calm_flights(get_profile("physical", ground=True), balls, 0.49).any()
    assert not hold.calm_flights(PHYSICAL, balls, 1e4).any()  # too long to bound


@pytest.mark.parametrize("options", [{}, {"ground": True}, {"release_time": 0.505}])
def test_stepper_and_vector_steps_equal_the_batched_rollout(options):
    """ThrowStepper (one control step at a time, the flight on the whole MJCF) and its
    StepEngine (every physics step of a control step in one call) give ThrowEnv's packed
    split-model states."""
    prof = get_profile("physical", **options)
    env = ThrowEnv(prof, nthread=0)
    theta = 0.5 * THETA
    ref = env.rollout(theta)
    with env.engine.lock:
        traj = dmp.trajectories(theta[None], prof.dmp)
        states, _ = env.engine.simulate(traj.q, traj.qd).concatenated()
    model = build_model(prof)
    stepper = ThrowStepper(prof, model, base_theta=theta)
    total, done = 0.0, False
    rows = []
    while not done:
        out = stepper.step(np.zeros((1, 2)))
        total += out.reward[0]
        done = out.done[0]
        rows.append(stepper.states[0].copy())
    k = prof.n_substeps
    np.testing.assert_allclose(np.array(rows), states[0, k - 1 :: k], rtol=1e-12, atol=1e-12)
    assert total == pytest.approx(ref.reward, rel=1e-12)
    # the engine alone, all substeps of a throw in one call per control step
    lay = ThrowLayout.of(model)
    eng = StepEngine(prof, model)
    x = env.initial_state[None].copy()
    ctrl = np.empty((1, model.nu))
    got = []
    for i in range(prof.n_control_steps):
        ctrl[:, lay.act_pos], ctrl[:, lay.act_vel] = traj.q[0, i], traj.qd[0, i]
        sub, _ = eng.advance(x, ctrl)
        got.append(sub[0].copy())
        x = sub[:, -1].copy()
    eng.close()
    np.testing.assert_allclose(np.concatenate(got), states[0], rtol=1e-12, atol=1e-12)
    env.close()


def test_torque_mode_held_model_follows_the_flight_model():
    model = build_model(PHYSICAL)
    set_torque_mode(model)
    held = hold.build_held_model(PHYSICAL, like=model)
    np.testing.assert_array_equal(held.actuator_gainprm, model.actuator_gainprm)
    np.testing.assert_array_equal(held.actuator_biasprm, model.actuator_biasprm)


def test_weld_reference_is_the_former_profile():
    """The former weld model reproduces the profile's numbers of before the rigid hold
    (docs/throw.md up to 2026-12), and the rigid hold differs from it by what the docs say."""
    w = reference.weld_throw(THETA)
    assert w["reward"][0] == pytest.approx(-262309.723106, abs=5e-7)
    np.testing.assert_allclose(w["ball"][0], [1.973126, -4.120532], atol=5e-7)
    diff = reference.weld_difference(n=20, seed=3)
    assert 1e-4 < diff["reward_rel_median"] < diff["reward_rel_max"] < 0.05
    assert 1e-3 < diff["weld_lag_max_m"] < 2e-2 and 1e-3 < diff["landing_max_m"] < 0.1


def test_held_steps_and_the_hold_rule():
    assert hold.held_steps(PHYSICAL) == 250  # 0.5 s of 2 ms steps
    assert hold.held_steps(get_profile("physical", release_time=0.505)) == 253
    assert hold.held_steps(get_profile("physical", release_time=0.0)) == 0
    assert hold.holds(PHYSICAL, 0.498) and not hold.holds(PHYSICAL, 0.5 - 1e-12)


@pytest.mark.slow  # a process pool and a Dask cluster: ~10-25 s
def test_physical_search_writes_the_same_bytes_serial_pool_and_dask(tmp_path):
    """Policy search on the physical profile: serial, --workers 2 and a Dask cluster give
    byte-identical results.npz (the rigid hold is as deterministic as the course)."""
    from distributed import LocalCluster

    from robolearn.policy_search.config import RunConfig
    from robolearn.policy_search.runner import run_experiment

    cfg = RunConfig(profile="physical", trials=2, iterations=2, samples=5, alpha=0.4,
                    learn_sigma=True)
    run_experiment(cfg, tmp_path / "serial")
    run_experiment(cfg, tmp_path / "pool", workers=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        run_experiment(cfg, tmp_path / "dask", scheduler=cluster.scheduler_address)
    ref = (tmp_path / "serial" / "results.npz").read_bytes()
    assert (tmp_path / "pool" / "results.npz").read_bytes() == ref
    assert (tmp_path / "dask" / "results.npz").read_bytes() == ref
