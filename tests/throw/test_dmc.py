"""The dm_control suite task of the throw: named Physics, a Task on the step engine."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from robolearn.errors import ParameterError
from robolearn.throw import ThrowEnv
from robolearn.throw.gym_env import ThrowStepEnv, ThrowStepVectorEnv

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("dm_control") is None,
    reason="dm_control is not installed (the extra robolearn[dmc]; no labmaze wheel for Python 3.13)")

THETA = np.array([300.0, 100.0, -200.0, 500.0, 200.0, -300.0, 400.0, 100.0, 0.0, -100.0])
MODES = [("course", "offset"), ("course", "torque"), ("physical", "offset"),
         ("physical", "torque")]


def _actions(mode: str) -> np.ndarray:
    scale = 0.05 if mode == "offset" else 50.0
    return scale * np.random.default_rng(5).standard_normal((99, 2))


def _dmc_episode(profile: str, mode: str, actions: np.ndarray):
    from robolearn.throw import dmc

    env = dmc.load(f"throw_{mode}", profile=profile, base_theta=THETA)
    ts = env.reset()
    obs = [np.concatenate(list(ts.observation.values()))]
    rewards = []
    for a in actions:
        ts = env.step(a)
        obs.append(np.concatenate(list(ts.observation.values())))
        rewards.append(ts.reward)
    assert ts.last() and ts.discount == 0.0
    return np.array(obs), np.array(rewards)


@pytest.mark.parametrize("profile, mode", MODES)
def test_dm_control_and_gymnasium_are_one_engine(profile, mode):
    actions = _actions(mode)
    dobs, drew = _dmc_episode(profile, mode, actions)
    env = ThrowStepEnv(profile, mode=mode, base_theta=THETA)
    venv = ThrowStepVectorEnv(2, profile=profile, mode=mode, base_theta=THETA)
    gobs, vobs = [env.reset(seed=0)[0]], [venv.reset(seed=0)[0][0]]
    grew, vrew = [], []
    for a in actions:
        o, r, *_ = env.step(a)
        gobs.append(o)
        grew.append(r)
        o, r, *_ = venv.step(np.stack([a, -a]))
        vobs.append(o[0])
        vrew.append(r[0])
    for obs, rew in ((gobs, grew), (vobs, vrew)):  # bit for bit
        np.testing.assert_array_equal(dobs, np.array(obs))
        np.testing.assert_array_equal(drew, np.array(rew))


# Returns of the seeded episodes above, captured before the step engines were merged into
# one (the Gymnasium single env, the dm_control task and, to rounding, the vector env).
REFERENCE_RETURNS = {("course", "offset"): -234650.08766437645,
                     ("course", "torque"): -294036.8639086936}


@pytest.mark.parametrize("profile, mode", sorted(REFERENCE_RETURNS))
def test_returns_are_the_captured_reference(profile, mode):
    _, rewards = _dmc_episode(profile, mode, _actions(mode))
    assert rewards.sum() == pytest.approx(REFERENCE_RETURNS[profile, mode], rel=1e-13)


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


@pytest.mark.parametrize("profile", ["course", "physical"])
def test_physics_named_readouts(profile):
    from robolearn.throw import dmc

    env = dmc.load("throw_torque", profile=profile)
    physics, lay = env.physics, env.physics.layout
    ts = env.reset()
    np.testing.assert_array_equal(physics.arm_angles(), [-np.pi, 0.0])
    np.testing.assert_array_equal(ts.observation["position"], physics.arm_angles())
    env.step(np.array([100.0, -50.0]))
    k = env.task.profile.n_substeps
    assert physics.step_states().shape == (k, lay.nstate)
    assert physics.step_torques().shape == (k, 2)
    np.testing.assert_array_equal(physics.step_states()[-1], physics.full_state())
    np.testing.assert_array_equal(physics.arm_velocities(), physics.data.qvel[lay.arm_v])
    np.testing.assert_array_equal(physics.ball_position(), physics.data.qpos[lay.ball_q])
    np.testing.assert_array_equal(physics.ball_velocity(), physics.data.qvel[lay.ball_v])
    if profile == "course":  # torque mode, unit inertia, no gravity: qd = u dt
        assert physics.step_torques()[0].tolist() == [100.0, -50.0]
        np.testing.assert_allclose(physics.arm_velocities(), [1.0, -0.5], rtol=1e-9)


def test_task_reads_reward_and_termination_from_the_physics():
    from robolearn.throw import dmc
    from robolearn.throw.scoring import DIVERGENCE_PENALTY

    env = dmc.load("throw_offset", profile="course", base_theta=THETA)
    physics, task = env.physics, env.task
    env.reset()
    before = dict(vars(task))
    for _ in range(98):
        ts = env.step(np.zeros(2))
    assert task.get_termination(physics) is None
    ts = env.step(np.zeros(2))
    assert ts.last() and task.get_termination(physics) == 0.0
    assert vars(task).keys() == before.keys() and task._rules is not None  # no episode state
    assert task.get_reward(physics) == ts.reward
    u = physics.step_torques()
    torque = 1e-4 * float(u[0] @ u[0])
    distance = 1e4 * float(np.sum((np.array([2.0, 1.0]) - physics.ball_position()) ** 2))
    assert ts.reward == pytest.approx(-torque - distance, rel=1e-12)
    # Move the ball onto the target: the reward, read from the physics, loses its distance.
    physics.data.qpos[physics.layout.ball_q] = (2.0, 1.0)
    assert task.get_reward(physics) == pytest.approx(-torque, rel=1e-12)
    # A blown-up step ends the episode with the penalty of the divergence rule.
    env = dmc.load("throw_torque", profile="course", action_bound=1e12)
    env.reset()
    ts = env.step(np.array([1e9, 0.0]))
    assert ts.last() and ts.reward == DIVERGENCE_PENALTY
    assert env.task.get_reward(env.physics) == DIVERGENCE_PENALTY


def test_physics_without_engine_refuses_to_step():
    from robolearn.throw import dmc

    physics = dmc.Physics.from_xml_path(str(__import__("robolearn.assets", fromlist=["x"])
                                            .model_path("pend2d_course.xml")))
    with pytest.raises(ParameterError, match="attach"):
        physics.step(1)


def test_step_envs_have_no_second_rollout():
    import robolearn.throw.dmc as dmc_module
    import robolearn.throw.gym_env as gym_module
    from robolearn.throw.stepping import StepEngine, ThrowStepper

    for module in (gym_module, dmc_module):
        assert not any(getattr(v, "__name__", "") == "mujoco.rollout" for v in vars(module).values())
    assert isinstance(ThrowStepEnv().stepper, ThrowStepper)
    assert isinstance(ThrowStepVectorEnv(2).stepper, ThrowStepper)
    assert isinstance(dmc_module.load().physics.engine, StepEngine)
