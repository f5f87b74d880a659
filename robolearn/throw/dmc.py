"""The step-based throwing task as a dm_control environment (suite style).

>>> from robolearn.throw import dmc
>>> env = dmc.load("throw_offset", profile="course")
>>> ts = env.reset()            # dm_env.TimeStep (StepType.FIRST)
>>> ts = env.step([0.0, 0.0])   # one 0.01 s control step

Tasks (``SUITE``): ``throw_offset`` (action: joint-angle offsets on the DMP
reference, rad) and ``throw_torque`` (action: joint torques, N m). As in the suite,
:class:`Physics` holds named read-outs and no task state, and :class:`ThrowTask`
computes the observation, reward and termination from the physics. Both run on the
step engine of the Gymnasium ``ThrowStepEnv`` (:mod:`robolearn.throw.stepping`), so the
numbers are the same, bit for bit (tested); an episode is 99 control steps and ends with
a discount of 0. Observations: ``position`` (q), ``velocity`` (qd), ``ball_position``,
``ball_velocity`` and ``time``.
"""

from __future__ import annotations

import collections
import contextlib
import os
import sys

import mujoco
import numpy as np

from robolearn import validate
from robolearn.assets import model_path
from robolearn.errors import ParameterError
from robolearn.throw.model import (
    FULLPHYSICS,
    ThrowLayout,
    configure_model,
    reset_data,
    set_torque_mode,
)
from robolearn.throw.profiles import ThrowProfile, get_profile
from robolearn.throw.stepping import StepEngine, ThrowStepper, action_bound_for, check_mode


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


#: What the import error says to install (dm-control is an extra: its labmaze has no wheel
#: for Python 3.13, where it builds from source with bazel).
INSTALL_HINT = ("robolearn.throw.dmc needs dm_control, which is not installed: "
                "pip install 'robolearn[dmc]' (or pip install dm-control); on Python 3.13 its "
                "dependency labmaze has no wheel and builds from source with bazel")

try:
    with _quiet_gl_choice():
        from dm_control import mujoco as dm_mujoco
        from dm_control.rl import control
        from dm_control.suite import base
        from dm_control.utils import containers
        from dm_env import specs
except ModuleNotFoundError as exc:
    if (exc.name or "").partition(".")[0] not in ("dm_control", "dm_env", "labmaze"):
        raise
    raise ModuleNotFoundError(INSTALL_HINT, name=exc.name) from None

__all__ = ["SUITE", "Physics", "ThrowTask", "load", "throw_offset", "throw_torque"]

SUITE = containers.TaggedTasks()


class Physics(dm_mujoco.Physics):
    """dm_control Physics of the throw: named read-outs, stepped by the step engine.

    It holds no task state. :meth:`step` advances the data through
    :meth:`robolearn.throw.stepping.StepEngine.advance` (the integration of every
    step-based throw, the profile's hold included) and keeps what those physics steps
    recorded (:meth:`step_states`, :meth:`step_torques`), as MuJoCo keeps ``sensordata``.
    Addresses come from :class:`~robolearn.throw.model.ThrowLayout`, looked up by name.
    """

    engine: StepEngine | None = None

    def attach(self, profile: ThrowProfile) -> Physics:
        """Set up the step engine of ``profile`` on this (configured) model."""
        self.engine = engine = StepEngine(profile, self.model.ptr)
        self._throw_state = np.empty(engine.layout.nstate)
        self._throw_substates = np.empty((0, engine.layout.nstate))
        self._throw_torques = np.empty((0, 2))
        return self

    @property
    def layout(self) -> ThrowLayout:
        """Named addresses of the throw model."""
        assert self.engine is not None, "attach() sets the engine up"
        return self.engine.layout

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics steps under the current controls (one native call)."""
        nstep = validate.positive_int("nstep", nstep)
        if self.engine is None:
            raise ParameterError("physics", "no step engine: build it with Physics.attach")
        sub, torques = self.engine.advance(self.full_state()[None], self.data.ctrl[None], nstep)
        self._throw_substates, self._throw_torques = sub[0].copy(), torques[0].copy()
        self.set_full_state(sub[0, -1])

    def full_state(self) -> np.ndarray:
        """The full-physics state ``[time, qpos, qvel, ...]`` (a copy)."""
        mujoco.mj_getState(self.model.ptr, self.data.ptr, self._throw_state, FULLPHYSICS)
        return self._throw_state.copy()

    def set_full_state(self, state: np.ndarray) -> None:
        """Load a full-physics state (body poses updated for rendering)."""
        size = mujoco.mj_stateSize(self.model.ptr, FULLPHYSICS)
        state = validate.array("state", state, shape=(size,), finite=False)
        mujoco.mj_setState(self.model.ptr, self.data.ptr, state, FULLPHYSICS)
        mujoco.mj_kinematics(self.model.ptr, self.data.ptr)

    def arm_angles(self) -> np.ndarray:
        """Joint angles q1, q2 (rad)."""
        return self.data.qpos[self.layout.arm_q].copy()

    def arm_velocities(self) -> np.ndarray:
        """Joint rates qd1, qd2 (rad/s)."""
        return self.data.qvel[self.layout.arm_v].copy()

    def ball_position(self) -> np.ndarray:
        """The ball body's (x, z) in MuJoCo (m)."""
        return self.data.qpos[self.layout.ball_q].copy()

    def ball_velocity(self) -> np.ndarray:
        """The ball body's (vx, vz) in MuJoCo (m/s)."""
        return self.data.qvel[self.layout.ball_v].copy()

    def step_states(self) -> np.ndarray:
        """Full-physics states after each physics step of the last :meth:`step`, (n, nstate)."""
        return self._throw_substates.copy()

    def step_torques(self) -> np.ndarray:
        """Joint torques u1, u2 of each physics step of the last :meth:`step`, (n, 2) N m."""
        return self._throw_torques.copy()


def _check_physics(physics) -> None:
    validate.instance("physics", physics, Physics, "robolearn.throw.dmc Physics")


class ThrowTask(base.Task):
    """Suite-style task: throw the ball at the target in 99 control steps.

    The task's rules are :class:`robolearn.throw.stepping.ThrowStepper`'s, applied to the
    physics: the controls of an action, the course's hand-over, the reward and the
    termination of a step (from the physics' states and torques of that step), and the
    observation. The control step reached is the physics time over the control period;
    the task keeps no episode state.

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
        self.mode = check_mode(mode)
        self.base_theta = base_theta
        self.action_bound = action_bound_for(mode, action_bound)
        self._rules: ThrowStepper | None = None

    def rules(self, physics: Physics) -> ThrowStepper:
        """The stepper whose rules this task applies (on ``physics``'s engine)."""
        _check_physics(physics)
        if self._rules is None:
            self._rules = ThrowStepper(self.profile, physics.model.ptr, mode=self.mode,
                                       base_theta=self.base_theta, engine=physics.engine)
        return self._rules

    def steps_done(self, physics: Physics) -> np.ndarray:
        """Control steps completed, from the physics time, shape (1,)."""
        _check_physics(physics)
        return np.array([round(physics.data.time / self.profile.control_dt)])

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        _check_physics(physics)
        b = self.action_bound
        return specs.BoundedArray((2,), np.float64, np.full(2, -b), np.full(2, b), name="action")

    def initialize_episode(self, physics: Physics) -> None:
        _check_physics(physics)
        reset_data(physics.model.ptr, physics.data.ptr, self.profile, physics.layout)

    def before_step(self, action, physics: Physics) -> None:
        _check_physics(physics)
        action = validate.array("action", action)
        if action.size != 2:
            raise ParameterError("action", f"must have shape (2,) (the action spec), got "
                                 f"{action.shape}")
        action = action.reshape(1, 2)
        physics.data.ctrl[:] = self.rules(physics).controls(self.steps_done(physics), action)[0]

    def after_step(self, physics: Physics) -> None:
        _check_physics(physics)
        i = self.steps_done(physics) - 1
        state = physics.full_state()[None]
        final = self.rules(physics).finish(i, state)
        if final is not state:
            physics.set_full_state(final[0])

    def _outcome(self, physics: Physics):
        return self.rules(physics).reward(self.steps_done(physics), physics.step_states()[None],
                                          physics.step_torques()[None],
                                          physics.full_state()[None])

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        _check_physics(physics)
        steps = self.steps_done(physics)
        pos, vel = self.rules(physics).ball(physics.full_state()[None], steps)
        return collections.OrderedDict(
            position=physics.arm_angles(),
            velocity=physics.arm_velocities(),
            ball_position=pos[0],
            ball_velocity=vel[0],
            time=steps * self.profile.control_dt,
        )

    def get_reward(self, physics: Physics) -> float:
        _check_physics(physics)
        return float(self._outcome(physics).reward[0])

    def get_termination(self, physics: Physics) -> float | None:
        _check_physics(physics)
        return 0.0 if self._outcome(physics).done[0] else None


def _physics(profile: ThrowProfile, mode: str) -> Physics:
    physics = Physics.from_xml_path(str(model_path(profile.model_file)))
    configure_model(physics.model.ptr, profile)
    if mode == "torque":
        set_torque_mode(physics.model.ptr)
    return physics.attach(profile)


def load(task_name: str = "throw_offset", profile: str | ThrowProfile = "course",
         base_theta=None, action_bound: float | None = None,
         environment_kwargs: dict | None = None) -> control.Environment:
    """Build a task of :data:`SUITE` (``"throw_offset"`` or ``"throw_torque"``)."""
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
