"""The step-based throwing task as a dm_control environment (suite style).

>>> from robolearn.throw import dmc
>>> env = dmc.load("throw_offset", profile="course")
>>> ts = env.reset()            # dm_env.TimeStep (StepType.FIRST)
>>> ts = env.step([0.0, 0.0])   # one 0.01 s control step

Tasks (``SUITE``): ``throw_offset`` (action: joint-angle offsets on the DMP
reference, rad) and ``throw_torque`` (action: joint torques, N m). The task
logic is :class:`robolearn.throw.stepping.ThrowStepper`, shared with the
Gymnasium ``ThrowStepEnv``; an episode is 99 control steps and ends with a
discount of 0. Observations: ``position`` (q), ``velocity`` (qd), ``ball_position``,
``ball_velocity`` and ``time``.
"""

from __future__ import annotations

import collections
import contextlib
import os
import sys

import mujoco
import numpy as np

from robolearn.assets import model_path
from robolearn.throw.model import configure_model, set_torque_mode
from robolearn.throw.profiles import ThrowProfile, get_profile
from robolearn.throw.stepping import ThrowStepper, action_bound_for, check_mode


@contextlib.contextmanager
def _quiet_gl_choice():
    """Import dm_control without its GLFW probe on a Linux machine with no display.

    dm_control picks its OpenGL backend when it is imported: ``MUJOCO_GL`` if set, else
    GLFW first, whose import prints ``GLFWError: ... DISPLAY environment variable is
    missing`` without a display (and then fails to render anyway). There, and only while
    importing, ``MUJOCO_GL=disable`` tells it to pick none; the throw renders through
    :mod:`robolearn.throw.render`'s headless EGL/OSMesa path, and a set ``MUJOCO_GL``
    is left alone.
    """
    headless = (sys.platform.startswith("linux") and "MUJOCO_GL" not in os.environ
                and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"))
    if not headless:
        yield
        return
    os.environ["MUJOCO_GL"] = "disable"
    try:
        yield
    finally:
        del os.environ["MUJOCO_GL"]


with _quiet_gl_choice():
    from dm_control import mujoco as dm_mujoco
    from dm_control.rl import control
    from dm_control.suite import base
    from dm_control.utils import containers
    from dm_env import specs

__all__ = ["SUITE", "Physics", "ThrowTask", "load", "throw_offset", "throw_torque"]

SUITE = containers.TaggedTasks()


class Physics(dm_mujoco.Physics):
    """dm_control Physics of the throw: records the joint torque of every physics step."""

    throw_stepper: ThrowStepper | None = None
    throw_usq: float = 0.0

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics steps one by one, summing ``||u||^2`` of each."""
        model, data = self.model.ptr, self.data.ptr
        for _ in range(nstep):
            if self.throw_stepper is not None:  # held or free (the physical profile's hold)
                self.throw_usq += self.throw_stepper.physics_step(model, data)
            else:
                mujoco.mj_step(model, data)


class ThrowTask(base.Task):
    """Suite-style task: throw the ball at the target in 99 control steps.

    Parameters
    ----------
    profile : ThrowProfile
    mode : {"offset", "torque"}
    base_theta : ndarray (10,) or None
        DMP parameters of the reference (``"offset"`` mode).
    action_bound : float or None
        Half-width of the action box (default
        :data:`~robolearn.throw.stepping.ACTION_BOUNDS`: 1 rad / 2000 N m).
    random : int, numpy RandomState or None
        Unused by the deterministic task; kept for the dm_control interface.
    """

    def __init__(self, profile: ThrowProfile, mode: str = "offset", base_theta=None,
                 action_bound: float | None = None, random=None) -> None:
        super().__init__(random=random)
        self.profile = profile
        self.mode = mode
        self.base_theta = base_theta
        self.action_bound = action_bound_for(mode, action_bound)
        self.stepper: ThrowStepper | None = None
        self._reward = 0.0
        self._done = False

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        b = self.action_bound
        return specs.BoundedArray((2,), np.float64, np.full(2, -b), np.full(2, b), name="action")

    def initialize_episode(self, physics: Physics) -> None:
        if self.stepper is None:
            self.stepper = ThrowStepper(
                self.profile, physics.model.ptr, mode=self.mode, base_theta=self.base_theta
            )
        self.stepper.reset(physics.model.ptr, physics.data.ptr)
        physics.throw_stepper = self.stepper
        physics.throw_usq = 0.0
        self._reward = 0.0
        self._done = False

    def before_step(self, action, physics: Physics) -> None:
        physics.throw_usq = 0.0
        self.stepper.before(physics.data.ptr, np.asarray(action, dtype=float))

    def after_step(self, physics: Physics) -> None:
        self._reward, self._done = self.stepper.after(
            physics.model.ptr, physics.data.ptr, physics.throw_usq
        )

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        obs = self.stepper.observation(physics.data.ptr)
        return collections.OrderedDict(
            position=obs[0:2].copy(),
            velocity=obs[2:4].copy(),
            ball_position=obs[4:6].copy(),
            ball_velocity=obs[6:8].copy(),
            time=obs[8:9].copy(),
        )

    def get_reward(self, physics: Physics) -> float:
        return float(self._reward)

    def get_termination(self, physics: Physics) -> float | None:
        return 0.0 if self._done else None


def _physics(profile: ThrowProfile, mode: str) -> Physics:
    physics = Physics.from_xml_path(str(model_path(profile.model_file)))
    configure_model(physics.model.ptr, profile)
    if mode == "torque":
        set_torque_mode(physics.model.ptr)
    return physics


def load(task_name: str = "throw_offset", profile: str | ThrowProfile = "course",
         base_theta=None, action_bound: float | None = None,
         environment_kwargs: dict | None = None) -> control.Environment:
    """Build a task of :data:`SUITE` (``"throw_offset"`` or ``"throw_torque"``)."""
    from robolearn.errors import ParameterError

    if task_name not in SUITE:
        raise ParameterError("task_name", f"unknown task {task_name!r} (choose from "
                             f"{', '.join(SUITE)})")
    return SUITE[task_name](profile=profile, base_theta=base_theta, action_bound=action_bound,
                            environment_kwargs=environment_kwargs)


def _make(mode: str, profile, base_theta, action_bound, environment_kwargs):
    check_mode(mode)
    prof = get_profile(profile)
    physics = _physics(prof, mode)
    task = ThrowTask(prof, mode=mode, base_theta=base_theta, action_bound=action_bound)
    kwargs = dict(environment_kwargs or {})
    kwargs.setdefault("time_limit", float("inf"))
    return control.Environment(physics, task, n_sub_steps=prof.n_substeps, **kwargs)


@SUITE.add("robolearn")
def throw_offset(profile="course", base_theta=None, action_bound=None, environment_kwargs=None):
    """Step-based throw, action = joint-angle offsets on the DMP reference (rad)."""
    return _make("offset", profile, base_theta, action_bound, environment_kwargs)


@SUITE.add("robolearn")
def throw_torque(profile="course", base_theta=None, action_bound=None, environment_kwargs=None):
    """Step-based throw, action = joint torques (N m)."""
    return _make("torque", profile, base_theta, action_bound, environment_kwargs)
