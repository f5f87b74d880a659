"""Gymnasium and dm_control versions of the throw; the step engine against the batched one."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from robolearn.errors import ParameterError
from robolearn.throw import ThrowEnv
from robolearn.throw.gym_env import ThrowEpisodicEnv, ThrowStepEnv

THETA = np.array([300.0, 100.0, -200.0, 500.0, 200.0, -300.0, 400.0, 100.0, 0.0, -100.0])


def _check(env) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium's advice on unbounded boxes etc.
        check_env(env, skip_render_check=True)


@pytest.mark.parametrize("profile", ["course", "physical"])
def test_env_checker(profile):
    _check(ThrowEpisodicEnv(profile))
    _check(ThrowStepEnv(profile))
    _check(ThrowStepEnv(profile, mode="torque"))


@pytest.mark.parametrize("profile", ["course", "physical"])
def test_step_env_return_equals_batched_reward(profile):
    ref = ThrowEnv(profile).reward(THETA)
    env = ThrowStepEnv(profile, base_theta=THETA)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (9,) and obs[8] == 0.0
    total, done, steps = 0.0, False, 0
    while not done:
        obs, r, done, truncated, info = env.step(np.zeros(2))
        total += r
        steps += 1
        assert not truncated
    assert steps == 99
    assert total == pytest.approx(ref, rel=1e-9)
    assert info["torque_cost"] + info["distance_cost"] == pytest.approx(-ref, rel=1e-9)
    with pytest.raises(ParameterError, match="reset"):
        env.step(np.zeros(2))


def test_episodic_env_reward_and_info():
    env = ThrowEpisodicEnv("course")
    obs, _ = env.reset(seed=1)
    np.testing.assert_allclose(obs, [0.0, -2.0], atol=1e-12)
    obs, r, term, trunc, info = env.step(np.zeros(10))
    assert term and not trunc
    assert r == pytest.approx(-210403.84)
    np.testing.assert_allclose(obs, [0.0, -3.128], atol=1e-9)
    assert info["diverged"] is False and info["torque_cost"] < 1e-20


def test_offsets_change_the_return():
    env = ThrowStepEnv("course")
    env.reset()
    total = sum(env.step(np.array([0.3, -0.2]))[1] for _ in range(99))
    assert total != pytest.approx(-210403.84)


def test_torque_mode_zero_torque_is_rest():
    env = ThrowStepEnv("course", mode="torque")
    env.reset()
    total = sum(env.step(np.zeros(2))[1] for _ in range(99))
    assert total == pytest.approx(-210403.84, rel=1e-9)
    env.reset()
    obs, r, *_ = env.step(np.array([100.0, 0.0]))  # unit inertia: qd = u dt
    assert obs[2] == pytest.approx(1.0) and r == pytest.approx(-1e-4 * 100.0**2)


def test_registered_ids():
    env = gym.make("robolearn/ThrowEpisodic-v0")
    assert env.unwrapped.sim.profile.name == "course"
    env = gym.make("robolearn/ThrowStep-v0", profile="physical", mode="torque")
    assert env.unwrapped.profile.name == "physical"


def test_bad_arguments():
    with pytest.raises(ParameterError, match="mode"):
        ThrowStepEnv("course", mode="velocity")
    with pytest.raises(ParameterError, match="base_theta"):
        ThrowStepEnv("course", base_theta=np.zeros(3))
    with pytest.raises(ParameterError, match="theta_bound"):
        ThrowEpisodicEnv("course", theta_bound=-1.0)


def test_dm_control_timesteps():
    import dm_env

    from robolearn.throw import dmc

    ref = ThrowEnv("course").reward(THETA)
    env = dmc.load("throw_offset", profile="course", base_theta=THETA)
    spec = env.action_spec()
    assert spec.shape == (2,) and spec.maximum[0] == 1.0
    ts = env.reset()
    assert isinstance(ts, dm_env.TimeStep) and ts.first()
    assert set(ts.observation) == {"position", "velocity", "ball_position", "ball_velocity",
                                   "time"}
    np.testing.assert_allclose(ts.observation["ball_position"], [0.0, -2.0], atol=1e-12)
    total, n = 0.0, 0
    while not ts.last():
        ts = env.step(np.zeros(2))
        assert ts.step_type in (dm_env.StepType.MID, dm_env.StepType.LAST)
        total += ts.reward
        n += 1
    assert n == 99 and ts.discount == 0.0
    assert total == pytest.approx(ref, rel=1e-9)
    assert env.reset().first()  # a second episode starts cleanly


def test_dm_control_physical_torque_task():
    from robolearn.throw import dmc

    env = dmc.load("throw_torque", profile="physical")
    ts = env.reset()
    for _ in range(5):
        ts = env.step(np.zeros(2))
    # Gravity compensation holds the arm (the ball's weight sags it only a little).
    assert np.abs(ts.observation["position"] - [-np.pi, 0.0]).max() < 0.05
    assert ts.reward < 0.0
    with pytest.raises(ParameterError, match="task_name"):
        dmc.load("juggle")
