"""The physical profile and the two MJCF files (incl. Pinocchio parsing of the arm)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robolearn.assets import model_path
from robolearn.throw import ThrowEnv, ee_velocity, get_profile

THETA = np.array([300.0, 100.0, -200.0, 500.0, 200.0, -300.0, 400.0, 100.0, 0.0, -100.0])


@pytest.fixture(scope="module")
def physical() -> ThrowEnv:
    return ThrowEnv("physical")


def test_ball_held_rigidly_then_released(physical):
    r = physical.rollout(THETA)
    assert r.release_index == 50 and not r.diverged
    np.testing.assert_array_equal(r.ball_pos[:51], r.ee_pos[:51])  # part of link 2 until 0.5 s
    np.testing.assert_allclose(r.ball_vel[:51], ee_velocity(r.q[:51], r.qd[:51]), rtol=0, atol=0)
    assert np.abs(r.ball_pos[-1] - r.ee_pos[-1]).max() > 0.5  # and flies off after 0.5 s
    # Free flight without ground: vertical velocity drops by g per second.
    dvz = np.diff(r.ball_vel[52:, 1]) / 0.01
    np.testing.assert_allclose(dvz, -9.81, rtol=1e-6)
    np.testing.assert_allclose(np.diff(r.ball_vel[52:, 0]), 0.0, atol=1e-9)


def test_rewards_batch_and_reward_form(physical):
    thetas = np.stack([THETA, np.zeros(10), -THETA])
    out = physical.evaluate(thetas)
    np.testing.assert_allclose(out.rewards, [physical.reward(t) for t in thetas], rtol=1e-12)
    np.testing.assert_allclose(out.rewards, -out.torque_cost - out.distance_cost)
    diff = np.array([2.0, 1.0]) - out.ball_final
    np.testing.assert_allclose(out.distance_cost, 1e4 * (diff**2).sum(axis=1))
    r = physical.rollout(THETA)
    # Mean of ||u||^2 over the substeps >= ||mean u||^2 (Jensen), and close to it.
    assert 1e-4 * np.sum(r.u**2) <= r.torque_cost <= 1.2 * 1e-4 * np.sum(r.u**2)


def test_gravity_compensation_holds_the_arm(physical):
    r = physical.rollout(np.zeros(10))
    # The links' weight is compensated natively; only the 0.1 kg ball sags the arm a little.
    assert np.abs(r.q - [-np.pi, 0.0]).max() < 0.02
    assert r.ball_pos[-1, 1] < -2.0  # released ball falls


def test_torque_limit_clamps(physical):
    lim = ThrowEnv("physical", torque_limit=20.0)
    r = lim.rollout(THETA)
    assert np.abs(r.u).max() <= 20.0 + 1e-9
    assert np.abs(physical.rollout(THETA).u).max() > 20.0
    assert r.reward != pytest.approx(physical.reward(THETA))


def test_ground_contact_stops_the_ball():
    env = ThrowEnv("physical", ground=True)
    r = env.rollout(np.zeros(10))
    assert r.ball_pos[:, 1].min() > -2.5 - 0.01  # rests on the plane at z = -2.5 (radius 0.05)
    assert ThrowEnv("physical").rollout(np.zeros(10)).ball_pos[-1, 1] < -2.5


def test_profile_constants():
    c, p = get_profile("course"), get_profile("physical")
    assert (c.kp, c.kd, c.gravity, c.n_substeps) == (1400.0, 2 * np.sqrt(1400.0), 10.0, 1)
    assert (p.gravity, p.n_substeps, p.release_time) == (9.81, 5, 0.5)
    m = ThrowEnv("physical").model
    assert m.opt.timestep == pytest.approx(0.002)
    assert m.body("link1").mass[0] == pytest.approx(1.0)
    assert m.body("ball").mass[0] == pytest.approx(0.1)


def test_course_model_is_unit_double_integrator():
    m = ThrowEnv("course").model
    d = mujoco.MjData(m)
    d.qpos[:2] = (-1.0, 0.7)
    d.qvel[:2] = (2.0, -3.0)
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    np.testing.assert_allclose(full, np.eye(4), atol=1e-10)
    np.testing.assert_allclose(d.qfrc_bias[:2], 0.0, atol=1e-10)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    np.testing.assert_allclose(d.qfrc_bias[2:], [0.0, 10.0], atol=1e-12)  # ball: g = 10


def test_pinocchio_parses_the_arm():
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromMJCF(str(model_path("pend2d.xml")))
    assert (model.nq, model.nv) == (2, 2)
    assert [model.names[i] for i in range(1, model.njoints)] == ["j1", "j2"]
    np.testing.assert_allclose([model.inertias[i].mass for i in (1, 2)], [1.0, 1.0])
    data = model.createData()
    rng = np.random.default_rng(0)
    blocks = []
    for _ in range(30):
        q, v, a = rng.normal(size=(3, 2))
        blocks.append(pin.computeJointTorqueRegressor(model, data, q, v, a).copy())
    regressor = np.vstack(blocks)
    assert np.linalg.matrix_rank(regressor, tol=1e-8) == 6  # base parameters of a planar 2R arm


def test_physical_divergence_is_flagged(physical):
    from robolearn.throw import DIVERGENCE_PENALTY

    thetas = np.zeros((2, 10))
    thetas[1] = 1e300
    out = physical.evaluate(thetas)
    assert out.diverged.tolist() == [False, True]
    assert out.rewards[1] == DIVERGENCE_PENALTY and np.isfinite(out.rewards).all()
    r = physical.rollout(thetas[1])
    assert r.diverged and r.reward == DIVERGENCE_PENALTY
