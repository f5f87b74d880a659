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

Both are registered as ``robolearn/ThrowEpisodic-v0`` and ``robolearn/ThrowStep-v0``
when this module is imported, and pass :func:`gymnasium.utils.env_checker.check_env`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from robolearn.errors import ParameterError
from robolearn.throw.env import ThrowEnv
from robolearn.throw.model import build_model, set_torque_mode
from robolearn.throw.profiles import ThrowProfile, get_profile
from robolearn.throw.stepping import ThrowStepper

__all__ = ["ThrowEpisodicEnv", "ThrowStepEnv"]


class ThrowEpisodicEnv(gym.Env):
    """The throw as a one-step episode: action = theta, reward = return.

    Parameters
    ----------
    profile : str or ThrowProfile
        ``"course"`` or ``"physical"``.
    theta_bound : float
        Half-width of the action box (theta components lie in [-bound, bound]).
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 - gymnasium's API

    def __init__(self, profile: str | ThrowProfile = "course", theta_bound: float = 1000.0):
        if not (np.isfinite(theta_bound) and theta_bound > 0):
            raise ParameterError("theta_bound", f"must be positive, got {theta_bound!r}")
        self.sim = ThrowEnv(profile, nthread=0)
        n = self.sim.profile.n_params
        self.action_space = spaces.Box(-theta_bound, theta_bound, shape=(n,), dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64)
        self._start = self.sim.rollout(np.zeros(n)).ball_pos[0].copy()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        return self._start.copy(), {}

    def step(self, action):
        out = self.sim.evaluate(np.asarray(action, dtype=float)[None])
        info = {
            "torque_cost": float(out.torque_cost[0]),
            "distance_cost": float(out.distance_cost[0]),
            "diverged": bool(out.diverged[0]),
        }
        obs = np.nan_to_num(out.ball_final[0], nan=0.0, posinf=0.0, neginf=0.0)
        return obs, float(out.rewards[0]), True, False, info

    def close(self) -> None:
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
        Half-width of the action box; default 1 rad (offset) or 2000 N m (torque).
    render_mode : {"rgb_array", None}
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 100}  # noqa: RUF012

    def __init__(
        self,
        profile: str | ThrowProfile = "course",
        mode: str = "offset",
        base_theta=None,
        action_bound: float | None = None,
        render_mode: str | None = None,
    ) -> None:
        self.profile = get_profile(profile)
        self.model = build_model(self.profile)
        if mode == "torque":
            set_torque_mode(self.model)
        self.data = mujoco.MjData(self.model)
        self.stepper = ThrowStepper(self.profile, self.model, mode=mode, base_theta=base_theta)
        if action_bound is None:
            action_bound = 1.0 if mode == "offset" else 2000.0
        if not (np.isfinite(action_bound) and action_bound > 0):
            raise ParameterError("action_bound", f"must be positive, got {action_bound!r}")
        if render_mode not in (None, "rgb_array"):
            raise ParameterError("render_mode", f"must be 'rgb_array' or None, got {render_mode!r}")
        self.render_mode = render_mode
        self.action_space = spaces.Box(-action_bound, action_bound, shape=(2,), dtype=np.float64)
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
        action = np.clip(np.asarray(action, dtype=float).reshape(2), -1e12, 1e12)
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


def _register() -> None:
    for env_id, entry in (
        ("robolearn/ThrowEpisodic-v0", "robolearn.throw.gym_env:ThrowEpisodicEnv"),
        ("robolearn/ThrowStep-v0", "robolearn.throw.gym_env:ThrowStepEnv"),
    ):
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry)


_register()
