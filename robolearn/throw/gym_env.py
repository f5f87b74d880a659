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
    N step-based episodes whose ``N`` ``MjData`` advance together in native code
    (:func:`mujoco.rollout` of one control step from the current states; no Python loop
    over the environments); next-step autoreset, like Gymnasium's own vector envs.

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

from robolearn import dmp, validate
from robolearn.errors import ParameterError
from robolearn.mjwarn import captured_warnings
from robolearn.throw import scoring
from robolearn.throw.env import ThrowEnv
from robolearn.throw.kinematics import ee_velocity, forward_kinematics, release_ball
from robolearn.throw.model import (
    ThrowLayout,
    build_model,
    initial_state,
    set_torque_mode,
)
from robolearn.throw.profiles import ThrowProfile, get_profile
from robolearn.throw.stepping import StepRollout, ThrowStepper, action_bound_for, check_mode

__all__ = ["THETA_BOUND", "ThrowEpisodicEnv", "ThrowEpisodicVectorEnv", "ThrowStepEnv",
           "ThrowStepVectorEnv"]

#: Default half-width of the episodic envs' theta box. The searches are unbounded; their
#: best throws reach |theta| ~ 1300 (course) to ~ 4400 (physical, CMA-ES, 200 iterations),
#: and an action outside the box raises instead of being clipped.
THETA_BOUND = 1e4

_RENDER_MODES = (None, "rgb_array")


def _check_action(space: spaces.Box, action: np.ndarray, scale: float) -> None:
    """Refuse a NaN or an action outside ``space`` (never clip it silently)."""
    if not np.all(np.isfinite(action)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(action))[0])
        raise ParameterError("action", f"contains NaN or inf (first at index {bad})")
    out = (action < space.low) | (action > space.high)
    if out.any():
        i = tuple(int(k) for k in np.argwhere(out)[0])
        raise ParameterError(
            "action", f"entry {i} = {action[i]:g} lies outside the action space "
            f"[{space.low[i[-1]]:g}, {space.high[i[-1]]:g}] (the bound is {scale:g}; "
            "pass a larger one to the env rather than clipping)")


def _render_mode(render_mode):
    if render_mode not in _RENDER_MODES:
        raise ParameterError("render_mode", f"must be 'rgb_array' or None, got {render_mode!r}")
    return render_mode


def _action_box(bound: float, n: int, normalize: bool) -> spaces.Box:
    b = 1.0 if normalize else bound
    return spaces.Box(-b, b, shape=(n,), dtype=np.float64)


class _Episodic:
    """What the single and the vector episodic env share: spaces, scaling, the batched call."""

    def _setup(self, profile, theta_bound, normalize_actions, render_mode, nthread) -> None:
        self.theta_bound = validate.positive("theta_bound", theta_bound)
        self.normalize_actions = bool(normalize_actions)
        self.render_mode = _render_mode(render_mode)
        self.sim = ThrowEnv(profile, nthread=nthread)
        n = self.sim.profile.n_params
        self._n = n
        self.single_action = _action_box(self.theta_bound, n, self.normalize_actions)
        self.single_observation = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64)
        self._start = forward_kinematics(np.array(self.sim.profile.dmp.start))
        self._last_thetas: np.ndarray | None = None

    def _thetas(self, actions) -> np.ndarray:
        a = np.asarray(actions, dtype=float).reshape(-1, self._n)
        _check_action(self.single_action, a, self.theta_bound)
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
        super().reset(seed=seed)
        return self._start.copy(), {}

    def step(self, action):
        obs, rewards, info = self._run(self._thetas(action))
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
        self._setup(profile, theta_bound, normalize_actions, render_mode, nthread=nthread)
        self.num_envs = int(num_envs)
        self.single_action_space = self.single_action
        self.single_observation_space = self.single_observation
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.action_space.seed(seed)
        return np.tile(self._start, (self.num_envs, 1)), {}

    def step(self, actions):
        thetas = self._thetas(actions)
        if thetas.shape[0] != self.num_envs:
            raise ParameterError("actions", f"expected {self.num_envs} rows, got {thetas.shape[0]}")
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


class ThrowStepEnv(gym.Env):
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
        self.profile = get_profile(profile)
        self.model = build_model(self.profile)
        if mode == "torque":
            set_torque_mode(self.model)
        self.data = mujoco.MjData(self.model)
        self.stepper = ThrowStepper(self.profile, self.model, mode=mode, base_theta=base_theta)
        self.action_bound = action_bound_for(mode, action_bound)
        self.normalize_actions = bool(normalize_actions)
        self.render_mode = _render_mode(render_mode)
        self.action_space = _action_box(self.action_bound, 2, self.normalize_actions)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(9,), dtype=np.float64)
        self._renderer = None
        self._done = True

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.stepper.reset(self.model, self.data)
        self._done = False
        return self.stepper.observation(self.data), {}

    def step(self, action):
        if self._done:
            raise ParameterError("step", "episode is over; call reset() first")
        action = np.asarray(action, dtype=float).reshape(2)
        _check_action(self.action_space, action, self.action_bound)
        if self.normalize_actions:
            action = action * self.action_bound
        action = np.clip(action, -1e9, 1e9)  # beyond MuJoCo's control range; |u| > 1e8 diverges
        with captured_warnings():
            reward, done = self.stepper.control_step(self.model, self.data, action)
        self._done = done
        obs = np.nan_to_num(self.stepper.observation(self.data), nan=0.0, posinf=0, neginf=0)
        info = {
            "u": self.stepper.last_u.copy(),
            "torque_cost": self.stepper.torque_cost,
            "distance_cost": self.stepper.distance_cost,
            "diverged": self.stepper.diverged,
        }
        return obs, float(reward), bool(done), False, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from robolearn.throw.render import make_renderer, render_frame

        if self._renderer is None:
            self._renderer = make_renderer(self.model, 240, 320)
        pos, _ = self.stepper.ball(self.data)
        return render_frame(self._renderer, self.model, self.data, ball=pos)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class ThrowStepVectorEnv(VectorEnv):
    """``num_envs`` step-based throws advanced together in native code.

    Each ``step`` rolls every environment's ``MjData`` one control step (``n_substeps``
    physics steps) with :func:`mujoco.rollout` from the current full-physics states: one
    native call, no Python loop over the environments. Rewards, observations, release
    and divergence follow :class:`ThrowStepEnv` exactly (tested). Next-step autoreset:
    the step after an environment's last one resets it (reward 0, not terminated).
    Parameters as :class:`ThrowStepEnv`, plus ``num_envs`` and ``nthread``.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 100,  # noqa: RUF012
                                "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, profile: str | ThrowProfile = "course",
                 mode: str = "offset", base_theta=None, action_bound: float | None = None,
                 normalize_actions: bool = False, render_mode: str | None = None,
                 nthread: int | None = 0):
        validate.positive_int("num_envs", num_envs)
        check_mode(mode)
        self.render_mode = _render_mode(render_mode)
        self._renderer = None
        from robolearn.throw._engine import check_nthread

        self.num_envs = int(num_envs)
        self.profile = p = get_profile(profile)
        self.mode = mode
        self.model = build_model(p)
        if mode == "torque":
            set_torque_mode(self.model)
        self.layout = ThrowLayout.of(self.model)
        ref = ThrowStepper(p, self.model, mode=mode, base_theta=base_theta)  # validates theta
        traj = dmp.trajectories(ref.base_theta, p.dmp)
        self._q_des, self._qd_des = traj.q[0], traj.qd[0]
        self.action_bound = action_bound_for(mode, action_bound)
        self.normalize_actions = bool(normalize_actions)
        self.single_action_space = _action_box(self.action_bound, 2, self.normalize_actions)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, shape=(9,), dtype=np.float64)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        nthread = check_nthread(nthread)
        self._runner = StepRollout(p, self.model, nthread)  # holds and releases included
        self._initial = initial_state(self.model, p, self.layout)
        n, k, lay = self.num_envs, p.n_substeps, self.layout
        self._state = np.tile(self._initial, (n, 1))
        self._ctrl = np.zeros((n, k, lay.ncontrol))
        self._out = np.empty((n, k, lay.nstate))
        self._sens = np.empty((n, k, self.model.nsensordata))
        self._t = np.zeros(n, dtype=int)
        self._released = np.zeros(n, dtype=bool)
        self._reset_next = np.zeros(n, dtype=bool)
        self._torque = np.zeros(n)

    def _obs(self) -> np.ndarray:
        p, cols, st = self.profile, self.layout.state, self._state
        q, qd = st[:, cols.arm_q], st[:, cols.arm_v]
        pos, vel = st[:, cols.ball_q].copy(), st[:, cols.ball_v].copy()
        if p.exact_course:
            held = ~self._released
            pos[held] = forward_kinematics(q[held])
            vel[held] = ee_velocity(q[held], qd[held])
            vel[~held, 1] -= p.gravity * p.control_dt
        obs = np.concatenate([q, qd, pos, vel, (self._t * p.control_dt)[:, None]], axis=1)
        return np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)

    def _reset_rows(self, rows) -> None:
        self._state[rows] = self._initial
        self._t[rows] = 0
        self._released[rows] = False
        self._torque[rows] = 0.0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.action_space.seed(seed)
        self._reset_rows(slice(None))
        self._reset_next[:] = False
        return self._obs(), {}

    def step(self, actions):
        p, lay = self.profile, self.layout
        a = np.asarray(actions, dtype=float).reshape(self.num_envs, 2)
        _check_action(self.single_action_space, a, self.action_bound)
        if self.normalize_actions:
            a = a * self.action_bound
        a = np.clip(a, -1e9, 1e9)
        restart = self._reset_next.copy()
        if restart.any():
            self._reset_rows(restart)
        live = ~restart
        i = np.minimum(self._t, p.n_control_steps - 1)
        if self.mode == "offset":
            self._ctrl[:, :, 0:2] = (self._q_des[i] + a)[:, None]
            self._ctrl[:, :, 2:4] = self._qd_des[i][:, None]
        else:
            self._ctrl[:, :, 0:2] = a[:, None]
            self._ctrl[:, :, 2:4] = 0.0
        with captured_warnings():
            self._runner.step(self._state, self._ctrl, self._out, self._sens)
        u = self._sens[:, :, lay.torque]
        with np.errstate(over="ignore", invalid="ignore"):
            usq = (u * u).reshape(self.num_envs, -1).sum(axis=1)
        step_torque = scoring.torque_cost(p, usq)
        new = self._out[:, -1].copy()
        t_next = self._t + 1
        if p.exact_course:
            hand = live & (self._t == p.release_step)
            if hand.any():
                new[hand] = release_ball(new[hand], lay.state, p.gravity * self.model.opt.timestep)
                self._released |= hand
        else:
            self._released |= new[:, 0] >= p.release_time - 1e-9
        # The divergence rule of every throw, on this control step's states and torques.
        shifted = self._out.copy()
        shifted[:, :, 0] -= (self._t * p.control_dt)[:, None]
        bad = scoring.diverged([(shifted, u)], p.control_dt) & live
        done = live & ((t_next >= p.n_control_steps) | bad)
        rewards = np.where(live, -step_torque, 0.0)
        self._torque += np.where(live, step_torque, 0.0)
        last = done & ~bad
        dist = np.zeros(self.num_envs)
        if last.any():
            dist[last] = scoring.distance_cost(p, new[last][:, lay.state.ball_q])
            rewards[last] -= dist[last]
        rewards[bad] = scoring.DIVERGENCE_PENALTY
        self._state[live] = new[live]
        self._t[live] = t_next[live]
        self._reset_next = done
        info = {"torque_cost": np.where(bad, np.inf, self._torque),
                "distance_cost": np.where(bad, np.inf, dist), "diverged": bad,
                "u": u.mean(axis=1)}
        return self._obs(), rewards, done, np.zeros(self.num_envs, dtype=bool), info

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One frame per environment: its current state, the ball where the task says it is."""
        if self.render_mode != "rgb_array":
            return None
        from robolearn.throw.model import FULLPHYSICS
        from robolearn.throw.render import make_renderer, render_frame

        if self._renderer is None:
            self._renderer = make_renderer(self.model, 240, 320)
            self._render_data = mujoco.MjData(self.model)
        data, obs = self._render_data, self._obs()
        frames = []
        for state, ob in zip(self._state, obs, strict=True):
            mujoco.mj_setState(self.model, data, state, FULLPHYSICS)
            mujoco.mj_forward(self.model, data)
            frames.append(render_frame(self._renderer, self.model, data, ball=ob[4:6]))
        return tuple(frames)

    def close_extras(self, **kwargs) -> None:
        self._runner.close()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _register() -> None:
    """Register the ids now (``import robolearn`` does it as soon as gymnasium is imported)."""
    from robolearn import register_gymnasium_envs

    register_gymnasium_envs()


_register()
