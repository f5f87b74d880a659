"""One throw, one control step at a time: the engine of the step-based environments.

:class:`ThrowStepper` applies an action for one control step (``n_substeps``
physics steps), performs the ball release and returns the step's reward. It
works on any ``(MjModel, MjData)`` pair built from the profile's MJCF (the
Gymnasium environment owns its own; the dm_control task uses its
``Physics``'s), so the Gymnasium and dm_control versions of the task are the
same code. With ``mode="offset"`` and zero actions the step rewards sum to
:meth:`robolearn.throw.ThrowEnv.reward` of ``base_theta`` (tested). Physics steps go
through :meth:`ThrowStepper.physics_step`: in the physical profile the held steps run on
the held model, the ball rigidly part of link 2, and ``data`` shows the ball on the tip
(:class:`robolearn.throw.hold.HeldPhysics`); after the release ``data`` steps as it is.

Action modes
------------
``"offset"``
    Offsets (rad) added to the desired joint angles of the DMP of
    ``base_theta`` at this step; the PD law tracks the shifted reference.
``"torque"``
    Joint torques (N m) applied directly; the PD actuators become plain
    motors (position actuators with gain 1, no bias, velocity actuators off).
    The physical profile still adds its native gravity compensation.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robolearn import dmp, validate
from robolearn.errors import ParameterError
from robolearn.throw import hold, scoring
from robolearn.throw.model import ThrowLayout, reset_data, set_torque_mode
from robolearn.throw.profiles import ThrowProfile
from robolearn.throw.strategy import strategy_of

__all__ = ["ACTION_BOUNDS", "MODES", "ThrowStepper", "action_bound_for", "check_mode",
           "set_torque_mode"]

MODES = ("offset", "torque")

#: Default half-width of a step-based env's action box, per mode: joint-angle offsets of
#: 1 rad, joint torques of 2000 N m (the one definition; Gymnasium and dm_control use it).
ACTION_BOUNDS = {"offset": 1.0, "torque": 2000.0}


def check_mode(mode: str) -> str:
    """``mode`` if it is one of :data:`MODES`; else :class:`ParameterError`."""
    if mode not in MODES:
        raise ParameterError("mode", f"must be one of {', '.join(MODES)}, got {mode!r}")
    return mode


def action_bound_for(mode: str, value: float | None = None) -> float:
    """Half-width of the action box: ``value`` (a finite number > 0) or the mode's default."""
    if value is None:
        return ACTION_BOUNDS[check_mode(mode)]
    return validate.positive("action_bound", value)


class ThrowStepper:
    """Step logic of one throwing episode on a given model/data pair.

    Parameters
    ----------
    profile : ThrowProfile
    model : MjModel
        Built from the profile's MJCF and configured
        (:func:`robolearn.throw.model.configure_model`, plus
        :func:`set_torque_mode` for ``mode="torque"``).
    mode : {"offset", "torque"}
    base_theta : ndarray (10,) or None
        DMP parameters of the reference trajectory (``"offset"`` mode); None = zeros.
    """

    def __init__(
        self,
        profile: ThrowProfile,
        model: mujoco.MjModel,
        mode: str = "offset",
        base_theta: np.ndarray | None = None,
    ) -> None:
        self.profile = profile
        self.mode = check_mode(mode)
        if base_theta is None:
            base_theta = np.zeros(profile.n_params)
        base_theta = np.asarray(base_theta, dtype=float)
        if base_theta.shape != (profile.n_params,) or not np.all(np.isfinite(base_theta)):
            raise ParameterError("base_theta", f"must be {profile.n_params} finite numbers")
        self.base_theta = base_theta
        traj = dmp.trajectories(base_theta, profile.dmp)
        self.q_des, self.qd_des = traj.q[0], traj.qd[0]
        self.n_steps = profile.n_control_steps
        self.layout = ThrowLayout.of(model)
        self.strategy = strategy_of(profile)
        self._hold = self.strategy.step_physics(profile, model, self.layout)
        self._clear()

    # ------------------------------------------------------------------ state
    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Put the arm at the DMP start and the ball on the end effector."""
        reset_data(model, data, self.profile, self.layout)
        self._clear()

    def _clear(self) -> None:
        """The episode's counters and flags at step 0."""
        self.step_index = 0
        self.released = False
        self.diverged = False
        self.torque_cost = 0.0
        self.distance_cost = 0.0
        self.last_u = np.zeros(2)
        self._peak_u = 0.0

    def ball(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Ball position and velocity (x, z) in the course's convention."""
        return self.strategy.ball(self.profile, data, self.layout, self.released)

    def observation(self, data: mujoco.MjData) -> np.ndarray:
        """``[q1, q2, qd1, qd2, ball_x, ball_z, ball_vx, ball_vz, t]`` (float64, 9)."""
        pos, vel = self.ball(data)
        t = self.step_index * self.profile.control_dt
        lay = self.layout
        return np.concatenate([data.qpos[lay.arm_q], data.qvel[lay.arm_v], pos, vel, [t]])

    # ------------------------------------------------------------------- step
    def before(self, data: mujoco.MjData, action: np.ndarray) -> None:
        """Set the controls of the current control step."""
        i, lay = self.step_index, self.layout
        if self.mode == "offset":
            data.ctrl[lay.act_pos] = self.q_des[i] + action
            data.ctrl[lay.act_vel] = self.qd_des[i]
        else:
            data.ctrl[lay.act_pos] = action
            data.ctrl[lay.act_vel] = 0.0

    def physics_step(self, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """Advance ``data`` one physics step (held or free) and record its torque
        (:meth:`record_substep`); returns the step's ``||u||^2``."""
        if self._hold is None:
            mujoco.mj_step(model, data)
        else:
            self._hold.step(model, data)
        return self.record_substep(data)

    def record_substep(self, data: mujoco.MjData) -> float:
        """Squared joint torque of the physics step just taken (sensors of its start)."""
        u = data.sensordata[self.layout.torque]
        self.last_u = u.copy()
        self._peak_u = float(np.maximum(self._peak_u, np.abs(u).max()))  # NaN propagates
        return float(u @ u)

    def after(self, model: mujoco.MjModel, data: mujoco.MjData, usq: float) -> tuple[float, bool]:
        """Finish the control step: release, costs, divergence. Returns (reward, done)."""
        p, lay = self.profile, self.layout
        i = self.step_index
        step_torque = float(scoring.torque_cost(p, usq))
        self.torque_cost += step_torque
        if not self.released and self.strategy.released(p, i, data.time):
            self.strategy.release(p, model, data, lay)
            self.released = True
        self.step_index = i + 1
        # The divergence rule of every throw, on this step's state and peak torque.
        state = np.concatenate([[data.time], data.qpos, data.qvel])
        peak_u, self._peak_u = self._peak_u, 0.0
        if scoring.diverged([(state[None, None], np.array([[[peak_u]]]))],
                            self.step_index * p.control_dt)[0]:
            self.diverged = True
            self.torque_cost = self.distance_cost = np.inf
            return scoring.DIVERGENCE_PENALTY, True
        reward = -step_torque
        done = self.step_index >= self.n_steps
        if done:
            self.distance_cost = float(scoring.distance_cost(p, data.qpos[lay.ball_q]))
            reward -= self.distance_cost
        return reward, done

    def control_step(
        self, model: mujoco.MjModel, data: mujoco.MjData, action: np.ndarray
    ) -> tuple[float, bool]:
        """Apply ``action`` for one control step; returns (reward, done)."""
        self.before(data, action)
        usq = 0.0
        for _ in range(self.profile.n_substeps):
            usq += self.physics_step(model, data)
        return self.after(model, data, usq)


class StepRollout:
    """Physics steps of N step-based throws from their current states in native code.

    The engine of the vector step env: :meth:`step` rolls every throw ``nstep`` physics
    steps with :func:`mujoco.rollout` (no Python loop over the throws). In the physical
    profile the held steps run on the held model (the ball rigidly part of link 2) and
    the states come back in the flight model's layout with the ball on the tip, exactly
    as :meth:`ThrowStepper.physics_step` does one at a time (tested); a release inside
    the steps switches models there.

    Parameters
    ----------
    profile : ThrowProfile
    model : MjModel
        The configured flight model (torque mode included).
    nthread : int
        Threads of the rollout pool (0: the calling thread).
    """

    def __init__(self, profile: ThrowProfile, model: mujoco.MjModel, nthread: int) -> None:
        from mujoco import rollout as mj_rollout

        self.profile = profile
        self.model = model
        self.layout = ThrowLayout.of(model)
        self._runner = mj_rollout.Rollout(nthread=nthread)
        nd = max(nthread, 1)
        self._datas = [mujoco.MjData(model) for _ in range(nd)]
        self._held = strategy_of(profile).held_model(profile, model)
        if self._held is not None:
            self._held_datas = [mujoco.MjData(self._held) for _ in range(nd)]

    def close(self) -> None:
        """Shut the rollout pool down."""
        self._runner.close()

    def _roll(self, model, datas, x0, ctrl, states, sens) -> None:
        self._runner.rollout([model] * x0.shape[0], datas, x0, ctrl,
                             control_spec=self.layout.control_spec, skip_checks=True,
                             nstep=ctrl.shape[1], state=states, sensordata=sens)

    def step(self, states: np.ndarray, ctrl: np.ndarray, out_states: np.ndarray,
             out_sensors: np.ndarray) -> None:
        """Roll ``states`` (N, nstate) under ``ctrl`` (N, nstep, ncontrol) into
        ``out_states`` (N, nstep, nstate) and ``out_sensors`` (N, nstep, nsensor)."""
        nstep = ctrl.shape[1]
        if self._held is None:
            self._roll(self.model, self._datas, states, ctrl, out_states, out_sensors)
            return
        lay, dt = self.layout, self.model.opt.timestep
        times = states[:, 0][:, None] + dt * np.arange(nstep)
        held = np.count_nonzero(hold.holds(self.profile, times), axis=1)  # held steps first
        for h in np.unique(held):
            rows = np.flatnonzero(held == h)
            x0 = states[rows]
            st = np.empty((len(rows), nstep, lay.nstate))
            se = np.empty((len(rows), nstep, self.model.nsensordata))
            if h > 0:
                hst = np.empty((len(rows), h, hold.HELD_NSTATE))
                self._roll(self._held, self._held_datas, hold.held_states(x0, lay.state),
                           np.ascontiguousarray(ctrl[rows, :h]), hst, se[:, :h])
                st[:, :h] = hold.flight_states(hst, lay.state, lay.nstate)
                x0 = st[:, h - 1]
            if h < nstep:
                self._roll(self.model, self._datas, np.ascontiguousarray(x0),
                           np.ascontiguousarray(ctrl[rows, h:]), st[:, h:], se[:, h:])
            out_states[rows], out_sensors[rows] = st, se
