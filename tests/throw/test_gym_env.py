"""Gymnasium versions of the throw; the step engine against the batched one."""

from __future__ import annotations

import importlib.util
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from robolearn.errors import ParameterError
from robolearn.throw import ThrowEnv
from robolearn.throw.gym_env import ThrowEpisodicEnv, ThrowStepEnv

THETA = np.array([300.0, 100.0, -200.0, 500.0, 200.0, -300.0, 400.0, 100.0, 0.0, -100.0])
NEEDS_DM_CONTROL = pytest.mark.skipif(
    importlib.util.find_spec("dm_control") is None,
    reason="dm_control is not installed (the extra robolearn[dmc]; no labmaze wheel for Python 3.13)")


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


def test_registered_on_import_robolearn_without_importing_the_env():
    import subprocess
    import sys

    code = ("import sys, robolearn, gymnasium as gym; "
            "assert 'robolearn/ThrowEpisodic-v0' in gym.registry; "
            "assert 'robolearn/ThrowStep-v0' in gym.registry; "
            "assert 'robolearn.throw' not in sys.modules; "
            "spec = gym.registry['robolearn/ThrowEpisodic-v0']; "
            "assert spec.vector_entry_point.endswith('ThrowEpisodicVectorEnv')")
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("profile", ["course", "physical"])
def test_normalized_actions_pass_the_checker_without_warnings(profile):
    for env in (ThrowEpisodicEnv(profile, normalize_actions=True),
                ThrowStepEnv(profile, normalize_actions=True)):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env, skip_render_check=True)
        assert not [w for w in caught if "action space" in str(w.message)]
        assert env.action_space.low.min() == -1.0 and env.action_space.high.max() == 1.0
    env = ThrowEpisodicEnv(profile, normalize_actions=True, theta_bound=500.0)
    env.reset(seed=0)
    a = THETA / 500.0
    assert env.step(a)[1] == pytest.approx(ThrowEnv(profile).reward(THETA), rel=1e-12)


def test_make_with_render_mode():
    env = gym.make("robolearn/ThrowEpisodic-v0", render_mode="rgb_array")
    assert env.unwrapped.render_mode == "rgb_array"
    env = gym.make("robolearn/ThrowStep-v0", render_mode="rgb_array")
    assert env.unwrapped.render_mode == "rgb_array"
    with pytest.raises(ParameterError, match="render_mode"):
        ThrowEpisodicEnv("course", render_mode="human")


@pytest.mark.parametrize("profile", ["course", "physical"])
def test_vector_episodic_env_is_native_and_batched(profile):
    from robolearn.throw.gym_env import ThrowEpisodicVectorEnv

    venv = gym.make_vec("robolearn/ThrowEpisodic-v0", num_envs=6, profile=profile,
                        vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, ThrowEpisodicVectorEnv)
    assert isinstance(venv.unwrapped, gym.vector.VectorEnv)
    obs, _ = venv.reset(seed=3)
    assert obs.shape == (6, 2)
    thetas = np.random.default_rng(0).normal(scale=300.0, size=(6, 10))
    obs, rewards, term, trunc, info = venv.step(thetas)
    np.testing.assert_array_equal(rewards, ThrowEnv(profile).rewards(thetas))
    assert term.all() and not trunc.any() and info["final_obs"].shape == (6, 2)
    np.testing.assert_allclose(obs, np.tile(obs[0], (6, 1)))  # same-step autoreset
    venv.close()


def test_seeded_make_vec_run_reproduces_itself():
    def run(seed):
        venv = gym.make_vec("robolearn/ThrowEpisodic-v0", num_envs=5, normalize_actions=True,
                            vectorization_mode="vector_entry_point")
        venv.reset(seed=seed)
        out = [venv.step(venv.action_space.sample())[1] for _ in range(3)]
        venv.close()
        return np.array(out)

    np.testing.assert_array_equal(run(7), run(7))
    assert not np.array_equal(run(7), run(8))


@pytest.mark.parametrize("profile, mode", [("course", "offset"), ("course", "torque"),
                                           ("physical", "offset"), ("physical", "torque")])
def test_step_vector_env_equals_single_envs(profile, mode):
    n, bound = 3, 1e12  # a wide box: row 1 diverges at step 20 and restarts early
    venv = gym.make_vec("robolearn/ThrowStep-v0", num_envs=n, profile=profile, mode=mode,
                        base_theta=THETA, action_bound=bound,
                        vectorization_mode="vector_entry_point")
    singles = [ThrowStepEnv(profile, mode=mode, base_theta=THETA, action_bound=bound)
               for _ in range(n)]
    vobs, _ = venv.reset(seed=0)
    sobs = np.array([e.reset(seed=0)[0] for e in singles])
    np.testing.assert_array_equal(vobs, sobs)
    rng = np.random.default_rng(1)
    scale = 0.05 if mode == "offset" else 50.0
    diverged = 0
    for t in range(130):  # 99 steps, the autoreset step and row 1's second episode
        actions = scale * rng.standard_normal((n, 2))
        if t == 20:
            actions[1] = 1e9
        vobs, vr, vterm, _, vinfo = venv.step(actions)
        outs = []
        for e, a in zip(singles, actions, strict=True):
            if e._done:
                outs.append((e.reset()[0], 0.0, False, False, 0.0))
            else:
                o, r, d, _, info = e.step(a)
                outs.append((o, r, d, info["diverged"], info["torque_cost"]))
        # One engine: the vector env is the single env's stepper, bit for bit.
        np.testing.assert_array_equal(vobs, np.array([o[0] for o in outs]))
        np.testing.assert_array_equal(vr, [o[1] for o in outs])
        assert vterm.tolist() == [o[2] for o in outs]
        assert vinfo["diverged"].tolist() == [o[3] for o in outs]
        np.testing.assert_array_equal(vinfo["torque_cost"], [o[4] for o in outs])
        diverged += int(vinfo["diverged"].sum())
    assert diverged == 1
    venv.close()


def _cma_best_throw(iterations: int = 60) -> np.ndarray:
    """The best throw of a short seeded CMA-ES search on the course profile."""
    from robolearn.policy_search import CMAES

    env = ThrowEnv("course", nthread=0)
    es = CMAES([0.0] * 10, 10.0, samples=25, seed=0)
    best, best_r = None, -np.inf
    for _ in range(iterations):
        thetas = es.ask()
        r = env.rewards(thetas)
        es.tell(thetas, r)
        if r.max() > best_r:
            best, best_r = thetas[np.argmax(r)].copy(), r.max()
    return best


def test_best_cma_throw_scores_the_same_through_gym_make():
    best = _cma_best_throw()
    assert np.abs(best).max() > 1000.0  # outside the old +-1000 box, which clipped it
    ref = ThrowEnv("course").reward(best)
    assert ref > -20.0
    env = gym.make("robolearn/ThrowEpisodic-v0")
    assert env.action_space.contains(best)
    env.reset(seed=0)
    assert env.step(best)[1] == ref
    venv = gym.make_vec("robolearn/ThrowEpisodic-v0", num_envs=2,
                        vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    assert venv.step(np.stack([best, -best]))[1][0] == ref
    venv.close()


def test_actions_outside_the_space_raise_never_clip():
    from robolearn.throw.gym_env import ThrowEpisodicVectorEnv, ThrowStepVectorEnv

    env = ThrowEpisodicEnv("course", theta_bound=500.0)
    env.reset(seed=0)
    with pytest.raises(ParameterError, match=r"entry \(0, 3\) = 501 lies outside .*500"):
        env.step(np.r_[0.0, 0.0, 0.0, 501.0, np.zeros(6)])
    with pytest.raises(ParameterError, match="NaN"):
        env.step(np.full(10, np.nan))
    env = ThrowEpisodicEnv("course", normalize_actions=True)
    env.reset(seed=0)
    with pytest.raises(ParameterError, match="outside"):
        env.step(np.full(10, 1.001))
    venv = ThrowEpisodicVectorEnv(2, theta_bound=10.0)
    venv.reset(seed=0)
    with pytest.raises(ParameterError, match=r"entry \(1, 0\)"):
        venv.step(np.array([np.zeros(10), np.r_[-11.0, np.zeros(9)]]))
    step = ThrowStepEnv("course", mode="torque")
    step.reset(seed=0)
    with pytest.raises(ParameterError, match="2000"):
        step.step(np.array([0.0, 2000.5]))
    sv = ThrowStepVectorEnv(2, normalize_actions=True)
    sv.reset(seed=0)
    with pytest.raises(ParameterError, match="outside"):
        sv.step(np.array([[0.0, 0.0], [1.5, 0.0]]))


@NEEDS_DM_CONTROL
def test_action_bound_defaults_have_one_home():
    from robolearn.throw import dmc
    from robolearn.throw.gym_env import ThrowStepVectorEnv
    from robolearn.throw.stepping import ACTION_BOUNDS

    for mode, bound in ACTION_BOUNDS.items():
        assert ThrowStepEnv("course", mode=mode).action_space.high.tolist() == [bound, bound]
        assert ThrowStepVectorEnv(1, mode=mode).single_action_space.high[0] == bound
        assert dmc.load(f"throw_{mode}").action_spec().maximum.tolist() == [bound, bound]
    with pytest.raises(ParameterError, match="action_bound"):
        ThrowStepVectorEnv(1, action_bound=0.0)


@NEEDS_DM_CONTROL
def test_dm_control_import_prints_nothing_without_a_display():
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY",
                                                            "MUJOCO_GL")}
    code = ("import os; from robolearn.throw import dmc; "
            "assert 'MUJOCO_GL' not in os.environ; dmc.load('throw_offset').reset()")
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert res.stdout == "" and res.stderr == ""


@pytest.fixture
def gl() -> str:
    from robolearn.throw.render import gl_backend

    backend = gl_backend()
    if backend is None:
        pytest.skip("no headless OpenGL backend (EGL: libegl1 + a driver; OSMesa: libosmesa6)")
    return backend


def test_vector_envs_render_one_frame_per_env(gl):
    venv = gym.make_vec("robolearn/ThrowEpisodic-v0", num_envs=3, render_mode="rgb_array",
                        vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    start = venv.render()
    assert len(start) == 3 and all(np.array_equal(f, start[0]) for f in start)
    venv.step(np.stack([np.zeros(10), THETA, -THETA]))
    frames = venv.render()
    assert len(frames) == 3 and frames[0].shape == (240, 320, 3)
    assert not np.array_equal(frames[1], frames[2]) and not np.array_equal(frames[0], start[0])
    single = gym.make("robolearn/ThrowEpisodic-v0", render_mode="rgb_array")
    single.reset(seed=0)
    single.step(THETA)
    np.testing.assert_array_equal(single.render(), frames[1])
    venv.close()

    svenv = gym.make_vec("robolearn/ThrowStep-v0", num_envs=2, mode="torque",
                         render_mode="rgb_array", vectorization_mode="vector_entry_point")
    svenv.reset(seed=0)
    for _ in range(10):
        svenv.step(np.array([[0.0, 0.0], [1000.0, -1000.0]]))
    frames = svenv.render()
    assert len(frames) == 2 and frames[0].shape == (240, 320, 3)
    assert not np.array_equal(frames[0], frames[1])
    svenv.close()
