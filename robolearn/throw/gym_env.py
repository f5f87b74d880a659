"""Gymnasium versions of the throwing task: episodic and step-based.

``ThrowEpisodicEnv``
    One step per episode. The action is theta (the 10 DMP weights); the reward
    is the throw's return (:meth:`robolearn.throw.ThrowEnv.reward`); the
    observation is the ball position (x, z): at the start on reset, at the
    final time after the step. ``info`` carries the cost split and ``diverged``.
``ThrowStepEnv``
    99 control steps of 0.01 s. The action is, per step, a joint-angle offset
    added to the DMP reference of ``base_theta`` (``mode="offset"``) or the
    joint torques themselves (``mode="torque"``). Observation
    ``[q1, q2, qd1, qd2, ball_x, ball_z, ball_vx, ball_vz, t]``. Reward per step
    ``-torque_weight ||u||^2``, plus ``-distance_weight ||target - ball||^2`` on
    the last step, so the return equals the episodic reward (zero offsets give
    exactly ``ThrowEnv(profile).reward(base_theta)``).

Vector forms (``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``):

``ThrowEpisodicVectorEnv``
    N one-step episodes per ``step`` in ONE batched rollout (the engine of
    :class:`robolearn.throw.ThrowEnv`); same-step autoreset (every step is a whole episode).
``ThrowStepVectorEnv``
    N step-based episodes advanced together in native code by the same
    :class:`~robolearn.throw.stepping.ThrowStepper` as ``ThrowStepEnv`` (one
    :func:`mujoco.rollout` call per control step; no Python loop over the environments);
    next-step autoreset, like Gymnasium's own vector envs.

The ids ``robolearn/ThrowEpisodic-v0`` and ``robolearn/ThrowStep-v0`` are registered on
``import robolearn`` (string entry points, nothing imported until ``make``). Every env
takes ``normalize_actions=True`` to act in [-1, 1] (scaled by the bound), and
``render_mode="rgb_array"`` (the vector envs render one frame per environment). The single
envs pass :func:`gymnasium.utils.env_checker.check_env`.

Actions are never clipped: an action outside the action space (or NaN) raises
:class:`~robolearn.errors.ParameterError` naming the entry and the bound. The episodic
box is ``[-THETA_BOUND, THETA_BOUND]`` (1e4) by default, wide enough for every throw the
project's searches find (CMA-ES reaches ``|theta|`` ~ 1300-4400); the step envs' defaults
are :data:`robolearn.throw.stepping.ACTION_BOUNDS`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.throw.env import ThrowEnv
from robolearn.throw.kinematics import forward_kinematics
from robolearn.throw.model import FULLPHYSICS, build_model, set_torque_mode
from robolearn.throw.profiles import ThrowProfile, get_profile
from robolearn.throw.stepping import ThrowStepper, action_bound_for, check_mode

__all__ = ["THETA_BOUND", "ThrowEpisodicEnv", "ThrowEpisodicVectorEnv", "ThrowStepEnv",
           "ThrowStepVectorEnv"]

#: Default half-width of the episodic envs' theta box. The searches are unbounded; their
#: best throws reach ``|theta|`` ~ 1300 (course) to ~ 4400 (physical, CMA-ES, 200 iterations),
#: and an action outside the box raises instead of being clipped.
THETA_BOUND = 1e4

_RENDER_MODES = (None, "rgb_array")


def _as_actions(actions, rows: int, n: int, name: str) -> np.ndarray:
    """``actions`` as a ``(rows, n)`` float array: ``rows * n`` numbers (one action of the
    space per environment), else :class:`ParameterError` naming ``name``."""
    a = validate.array(name, actions, finite=False)
    ok = a.shape in ((n,), (1, n)) if rows == 1 else a.shape == (rows, n)
    if not ok:  # same size is not enough: (10, 1) is ten actions of one number, not one
        want = f"({n},)" if rows == 1 else f"({rows}, {n})"
        raise ParameterError(name, f"must have shape {want} (the action space), got {a.shape}")
    return a.reshape(rows, n)


def _check_reset(seed, options) -> int | None:
    """Gymnasium's ``reset`` arguments: a seed (or None; returned as an ``int``) and no
    options (None or empty)."""
    if seed is not None:
        seed = validate.seed("seed", seed, strict=True)
    if options is not None:
        validate.instance("options", options, dict)
        if options:
            raise ParameterError("options", f"this env takes no reset options, got {list(options)}")
    return seed


def _check_action(space: spaces.Box, action: np.ndarray, scale: float,
                  name: str = "action") -> None:
    """Refuse a NaN or an action outside ``space`` (never clip it silently)."""
    if not np.all(np.isfinite(action)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(action))[0])
        raise ParameterError(name, f"contains NaN or inf (first at index {bad})")
    out = (action < space.low) | (action > space.high)
    if out.any():
        i = tuple(int(k) for k in np.argwhere(out)[0])
        raise ParameterError(
            name, f"entry {i} = {action[i]:g} lies outside the action space "
            f"[{space.low[i[-1]]:g}, {space.high[i[-1]]:g}] (the bound is {scale:g}; "
            "pass a larger one to the env rather than clipping)")


def _render_mode(render_mode):
    if render_mode not in _RENDER_MODES:
        raise ParameterError("render_mode", f"must be 'rgb_array' or None, got {render_mode!r}")
    return render_mode


def _action_box(bound: float, n: int, normalize: bool) -> spaces.Box:
    b = 1.0 if normalize else bound
    return spaces.Box(-b, b, shape=(n,), dtype=np.float64)


#: Bytes one environment of a vector env holds at least (spaces, observations, rewards,
#: the batched rollout's per-row state); checked before anything is allocated.
_BYTES_PER_ENV = 4096


def _check_envs_memory(num_envs: int) -> None:
    """``num_envs`` against the memory budget before any allocation (a raw MemoryError
    from ``batch_space`` otherwise)."""
    validate.check_memory("num_envs", float(num_envs) * _BYTES_PER_ENV, f"{num_envs} environments")


class _Episodic:
    """What the single and the vector episodic env share: spaces, scaling, the batched call."""

    def _setup(self, profile, theta_bound, normalize_actions, render_mode, nthread) -> None:
        self.theta_bound = validate.positive("theta_bound", theta_bound)
        self.normalize_actions = validate.flag("normalize_actions", normalize_actions)
        self.render_mode = _render_mode(render_mode)
        self.sim = ThrowEnv(profile, nthread=nthread)
        n = self.sim.profile.n_params
        self._n = n
        self.single_action = _action_box(self.theta_bound, n, self.normalize_actions)
        self.single_observation = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64)
        self._start = forward_kinematics(np.array(self.sim.profile.dmp.start))
        self._last_thetas: np.ndarray | None = None

    def _thetas(self, actions, rows: int, name: str) -> np.ndarray:
        a = _as_actions(actions, rows, self._n, name)
        _check_action(self.single_action, a, self.theta_bound, name)
        return a * self.theta_bound if self.normalize_actions else a

    def _run(self, thetas: np.ndarray):
        out = self.sim.evaluate(thetas)
        self._last_thetas = thetas.copy()
        obs = np.nan_to_num(out.ball_final, nan=0.0, posinf=0.0, neginf=0.0)
        info = {"torque_cost": out.torque_cost, "distance_cost": out.distance_cost,
                "diverged": out.diverged}
        return obs, out.rewards, info

    def _frames(self, n: int) -> tuple[np.ndarray, ...] | None:
        """Per environment: its last throw's final state (the start before any step)."""
        if self.render_mode != "rgb_array":
            return None
        from robolearn.throw.render import render_rollout

        frames = []
        for i in range(n):
            theta = np.zeros(self._n) if self._last_thetas is None else self._last_thetas[i]
            result = self.sim.rollout(theta)
            last = len(result.time) - 1 if result.diverged_index is None else max(
                result.diverged_index - 1, 0)
            frames.append(render_rollout(result, self.sim.model,
                                         [0 if self._last_thetas is None else last])[0])
        return tuple(frames)


class ThrowEpisodicEnv(_Episodic, gym.Env):
    """The throw as a one-step episode: action = theta, reward = return.

    Parameters
    ----------
    profile : str or ThrowProfile
        ``"course"`` or ``"physical"``.
    theta_bound : float
        Half-width of the theta box (theta components lie in [-bound, bound]; default
        :data:`THETA_BOUND`). A theta outside it raises, it is never clipped.
    normalize_actions : bool
        Act in [-1, 1]^10; theta = action * theta_bound.
    render_mode : {"rgb_array", None}
        ``render()`` draws the last throw's final state (the start before any step).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 1}  # noqa: RUF012

    def __init__(self, profile: str | ThrowProfile = "course", theta_bound: float = THETA_BOUND,
                 normalize_actions: bool = False, render_mode: str | None = None):
        self._setup(profile, theta_bound, normalize_actions, render_mode, nthread=0)
        self.action_space = self.single_action
        self.observation_space = self.single_observation

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        seed = _check_reset(seed, options)
        super().reset(seed=seed)
        return self._start.copy(), {}

    def step(self, action):
        obs, rewards, info = self._run(self._thetas(action, 1, "action"))
        info = {k: (bool(v[0]) if k == "diverged" else float(v[0])) for k, v in info.items()}
        return obs[0], float(rewards[0]), True, False, info

    def render(self):
        frames = self._frames(1)
        return None if frames is None else frames[0]

    def close(self) -> None:
        self.sim.close()


class ThrowEpisodicVectorEnv(_Episodic, VectorEnv):
    """``num_envs`` episodic throws per ``step``, simulated in one batched rollout.

    Every step is a whole episode: ``terminations`` are all True and the environments
    reset in the same step (``AutoresetMode.SAME_STEP``): the returned observation is the
    start again and ``infos["final_obs"]`` the ball where it ended. Parameters as
    :class:`ThrowEpisodicEnv`, plus ``num_envs`` and ``nthread`` (rollout threads; None:
    all cores).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 1,  # noqa: RUF012
                                "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int = 1, profile: str | ThrowProfile = "course",
                 theta_bound: float = THETA_BOUND, normalize_actions: bool = False,
                 render_mode: str | None = None, nthread: int | None = None):
        validate.positive_int("num_envs", num_envs)
        _check_envs_memory(num_envs)
        self._setup(profile, theta_bound, normalize_actions, render_mode, nthread=nthread)
        self.num_envs = int(num_envs)
        self.single_action_space = self.single_action
        self.single_observation_space = self.single_observation
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)

    def reset(self, *, seed=None, options=None):
        seed = _check_reset(seed, options)
        super().reset(seed=seed)
        self.action_space.seed(seed)
        return np.tile(self._start, (self.num_envs, 1)), {}

    def step(self, actions):
        thetas = self._thetas(actions, self.num_envs, "actions")
        final, rewards, info = self._run(thetas)
        info["final_obs"] = final
        done = np.ones(self.num_envs, dtype=bool)
        return (np.tile(self._start, (self.num_envs, 1)), rewards.copy(), done,
                np.zeros(self.num_envs, dtype=bool), info)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One frame per environment: its last throw's final state (the start before any step)."""
        return self._frames(self.num_envs)

    def close_extras(self, **kwargs) -> None:
        self.sim.close()


def _render_states(renderer, model: mujoco.MjModel, data: mujoco.MjData, states: np.ndarray,
                   balls: np.ndarray) -> tuple[np.ndarray, ...]:
    """Frames of full-physics ``states``, the ball drawn at ``balls`` (x, z)."""
    from robolearn.throw.render import render_frame

    frames = []
    for state, ball in zip(states, balls, strict=True):
        mujoco.mj_setState(model, data, state, FULLPHYSICS)
        mujoco.mj_forward(model, data)
        frames.append(render_frame(renderer, model, data, ball=ball))
    return tuple(frames)


class _Stepped:
    """What the single and the vector step env share: model, stepper, spaces, rendering."""

    def _setup(self, num_envs, profile, mode, base_theta, action_bound, normalize_actions,
               render_mode, nthread) -> None:
        check_mode(mode)
        self.render_mode = _render_mode(render_mode)
        self.profile = get_profile(profile)
        self.mode = mode
        self.model = build_model(self.profile)
        if mode == "torque":
            set_torque_mode(self.model)
        self.stepper = ThrowStepper(self.profile, self.model, mode=mode, base_theta=base_theta,
                                    num_envs=num_envs, nthread=nthread)
        self.action_bound = action_bound_for(mode, action_bound)
        self.normalize_actions = validate.flag("normalize_actions", normalize_actions)
        self.single_action = _action_box(self.action_bound, 2, self.normalize_actions)
        self.single_observation = spaces.Box(-np.inf, np.inf, shape=(9,), dtype=np.float64)
        self._renderer = None
        self._render_data = None

    def _actions(self, actions, name: str) -> np.ndarray:
        a = _as_actions(actions, self.stepper.num_envs, 2, name)
        _check_action(self.single_action, a, self.action_bound, name)
        return a * self.action_bound if self.normalize_actions else a

    def _frames(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode != "rgb_array":
            return None
        from robolearn.throw.render import make_renderer

        if self._renderer is None:
            self._renderer = make_renderer(self.model, 240, 320)
            self._render_data = mujoco.MjData(self.model)
        balls = self.stepper.own_observation()[:, 4:6]
        return _render_states(self._renderer, self.model, self._render_data,
                              self.stepper.states, balls)

    def _close(self) -> None:
        self.stepper.close()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class ThrowStepEnv(_Stepped, gym.Env):
    """The throw as 99 control steps (step-based exploration).

    Parameters
    ----------
    profile : str or ThrowProfile
    mode : {"offset", "torque"}
        Per-step action: joint-angle offsets (rad) on the DMP reference, or torques (N m).
    base_theta : array_like (10,) or None
        DMP parameters of the reference trajectory (``"offset"``); None = zeros.
    action_bound : float or None
        Half-width of the action box; default
        :data:`~robolearn.throw.stepping.ACTION_BOUNDS` (1 rad offset, 2000 N m torque).
        An action outside the box raises, it is never clipped.
    render_mode : {"rgb_array", None}
    normalize_actions : bool
        Act in [-1, 1]^2; the action is scaled by ``action_bound``.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 100}  # noqa: RUF012

    def __init__(
        self,
        profile: str | ThrowProfile = "course",
        mode: str = "offset",
        base_theta=None,
        action_bound: float | None = None,
        render_mode: str | None = None,
        normalize_actions: bool = False,
    ) -> None:
        self._setup(1, profile, mode, base_theta, action_bound, normalize_actions,
                    render_mode, nthread=0)
        self.action_space = self.single_action
        self.observation_space = self.single_observation
        self._done = True

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        seed = _check_reset(seed, options)
        super().reset(seed=seed)
        self.stepper.reset()
        self._done = False
        return self.stepper.own_observation()[0], {}

    def step(self, action):
        if self._done:
            raise ParameterError("step", "episode is over; call reset() first")
        out = self.stepper.step(self._actions(action, "action"))
        self._done = bool(out.done[0])
        info = {
            "u": out.u[0].copy(),
            "torque_cost": float(self.stepper.torque_cost[0]),
            "distance_cost": float(self.stepper.distance_cost[0]),
            "diverged": bool(self.stepper.diverged[0]),
        }
        return self.stepper.own_observation()[0], float(out.reward[0]), self._done, False, info

    def render(self):
        frames = self._frames()
        return None if frames is None else frames[0]

    def close(self) -> None:
        self._close()


class ThrowStepVectorEnv(_Stepped, VectorEnv):
    """``num_envs`` step-based throws advanced together in native code.

    The :class:`~robolearn.throw.stepping.ThrowStepper` of :class:`ThrowStepEnv` with
    ``num_envs`` throws: each ``step`` rolls every environment one control step in one
    :func:`mujoco.rollout` call (no Python loop over the environments), so rewards,
    observations, release and divergence are :class:`ThrowStepEnv`'s, bit for bit
    (tested). Next-step autoreset: the step after an environment's last one resets it
    (reward 0, not terminated). Parameters as :class:`ThrowStepEnv`, plus ``num_envs``
    and ``nthread``.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 100,  # noqa: RUF012
                                "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, profile: str | ThrowProfile = "course",
                 mode: str = "offset", base_theta=None, action_bound: float | None = None,
                 normalize_actions: bool = False, render_mode: str | None = None,
                 nthread: int | None = 0):
        from robolearn.throw._engine import check_nthread

        self.num_envs = validate.positive_int("num_envs", num_envs)
        _check_envs_memory(self.num_envs)
        self._setup(self.num_envs, profile, mode, base_theta, action_bound, normalize_actions,
                    render_mode, nthread=check_nthread(nthread))
        self.single_action_space = self.single_action
        self.single_observation_space = self.single_observation
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._reset_next = np.zeros(self.num_envs, dtype=bool)

    def reset(self, *, seed=None, options=None):
        seed = _check_reset(seed, options)
        super().reset(seed=seed)
        self.action_space.seed(seed)
        self.stepper.reset()
        self._reset_next[:] = False
        return self.stepper.own_observation(), {}

    def step(self, actions):
        a = self._actions(actions, "actions")
        restart = self._reset_next.copy()
        if restart.any():
            self.stepper.reset(restart)
        live = ~restart
        out = self.stepper.step(a, live)
        self._reset_next = out.done
        info = {"torque_cost": self.stepper.torque_cost.copy(),
                "distance_cost": np.where(live, out.distance_cost, 0.0),
                "diverged": out.diverged, "u": out.u}
        return (self.stepper.own_observation(), out.reward, out.done,
                np.zeros(self.num_envs, dtype=bool), info)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One frame per environment: its current state, the ball where the task says it is."""
        return self._frames()

    def close_extras(self, **kwargs) -> None:
        self._close()


def _register() -> None:
    """Register the ids now (``import robolearn`` does it as soon as gymnasium is imported)."""
    from robolearn import register_gymnasium_envs

    register_gymnasium_envs()


_register()
