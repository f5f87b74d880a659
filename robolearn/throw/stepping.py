"""One throw, one control step at a time: the engine of the step-based environments.

:class:`ThrowStepper` applies an action for one control step (``n_substeps``
physics steps), performs the ball release and returns the step's reward. It
works on any ``(MjModel, MjData)`` pair built from the profile's MJCF (the
Gymnasium environment owns its own; the dm_control task uses its
``Physics``'s), so the Gymnasium and dm_control versions of the task are the
same code. With ``mode="offset"`` and zero actions the step rewards sum to
:meth:`robolearn.throw.ThrowEnv.reward` of ``base_theta`` (tested).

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

from robolearn import dmp
from robolearn.errors import ParameterError
from robolearn.throw.env import _ee_velocity, forward_kinematics
from robolearn.throw.profiles import DIVERGENCE_BOUND, DIVERGENCE_PENALTY, ThrowProfile

__all__ = ["MODES", "ThrowStepper", "set_torque_mode"]

MODES = ("offset", "torque")


def set_torque_mode(model: mujoco.MjModel) -> None:
    """Turn the PD actuators of a throw model into direct torque motors."""
    for name in ("p1", "p2"):
        a = model.actuator(name).id
        model.actuator_gainprm[a, :] = 0.0
        model.actuator_gainprm[a, 0] = 1.0
        model.actuator_biasprm[a, :] = 0.0
    for name in ("v1", "v2"):
        a = model.actuator(name).id
        model.actuator_gainprm[a, :] = 0.0
        model.actuator_biasprm[a, :] = 0.0


class ThrowStepper:
    """Step logic of one throwing episode on a given model/data pair.

    Parameters
    ----------
    profile : ThrowProfile
    model : MjModel
        Built from the profile's MJCF and configured
        (:func:`robolearn.throw.env.configure_model`, plus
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
        if mode not in MODES:
            raise ParameterError("mode", f"must be one of {', '.join(MODES)}, got {mode!r}")
        self.profile = profile
        self.mode = mode
        if base_theta is None:
            base_theta = np.zeros(profile.n_params)
        base_theta = np.asarray(base_theta, dtype=float)
        if base_theta.shape != (profile.n_params,) or not np.all(np.isfinite(base_theta)):
            raise ParameterError("base_theta", f"must be {profile.n_params} finite numbers")
        self.base_theta = base_theta
        traj = dmp.trajectories(base_theta, profile.dmp)
        self.q_des, self.qd_des = traj.q[0], traj.qd[0]
        self.n_steps = profile.n_control_steps
        j1, j2 = model.joint("j1"), model.joint("j2")
        self._q = np.array([j1.qposadr[0], j2.qposadr[0]])
        self._v = np.array([j1.dofadr[0], j2.dofadr[0]])
        if profile.exact_course:
            bx, bz = model.joint("bx"), model.joint("bz")
            self._bq = np.array([bx.qposadr[0], bz.qposadr[0]])
            self._bv = np.array([bx.dofadr[0], bz.dofadr[0]])
            self._eq = None
        else:
            b = model.joint("ball")
            self._bq = np.array([b.qposadr[0], b.qposadr[0] + 2])
            self._bv = np.array([b.dofadr[0], b.dofadr[0] + 2])
            self._eq = model.equality("hold").id
        self._sens = np.array([model.sensor_adr[model.sensor(n).id] for n in ("u1", "u2")])
        self._act = [model.actuator(n).id for n in ("p1", "p2", "v1", "v2")]
        self.step_index = 0
        self.released = False
        self.diverged = False
        self.torque_cost = 0.0
        self.distance_cost = 0.0
        self.last_u = np.zeros(2)

    # ------------------------------------------------------------------ state
    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Put the arm at the DMP start and the ball on the end effector."""
        mujoco.mj_resetData(model, data)
        data.qpos[self._q] = self.profile.dmp.start
        if self.profile.exact_course:
            data.qpos[self._bq] = forward_kinematics(np.array(self.profile.dmp.start))
        else:
            mujoco.mj_kinematics(model, data)
            adr = model.joint("ball").qposadr[0]
            data.qpos[adr : adr + 3] = data.site("ee").xpos
            data.qpos[adr + 3 : adr + 7] = data.xquat[model.body("link2").id]
            data.eq_active[self._eq] = 1
        mujoco.mj_forward(model, data)
        self.step_index = 0
        self.released = False
        self.diverged = False
        self.torque_cost = 0.0
        self.distance_cost = 0.0
        self.last_u = np.zeros(2)

    def ball(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Ball position and velocity (x, z) in the course's convention."""
        if self.profile.exact_course and not self.released:
            q, qd = data.qpos[self._q], data.qvel[self._v]
            return forward_kinematics(q), _ee_velocity(q, qd)
        pos = data.qpos[self._bq].copy()
        vel = data.qvel[self._bv].copy()
        if self.profile.exact_course:
            vel[1] -= self.profile.gravity * self.profile.control_dt
        return pos, vel

    def observation(self, data: mujoco.MjData) -> np.ndarray:
        """``[q1, q2, qd1, qd2, ball_x, ball_z, ball_vx, ball_vz, t]`` (float64, 9)."""
        pos, vel = self.ball(data)
        t = self.step_index * self.profile.control_dt
        return np.concatenate([data.qpos[self._q], data.qvel[self._v], pos, vel, [t]])

    # ------------------------------------------------------------------- step
    def before(self, data: mujoco.MjData, action: np.ndarray) -> None:
        """Set the controls of the current control step."""
        i = self.step_index
        if self.mode == "offset":
            data.ctrl[self._act[0:2]] = self.q_des[i] + action
            data.ctrl[self._act[2:4]] = self.qd_des[i]
        else:
            data.ctrl[self._act[0:2]] = action
            data.ctrl[self._act[2:4]] = 0.0
        if self._eq is not None:
            data.eq_active[self._eq] = int(data.time < self.profile.release_time - 1e-9)

    def record_substep(self, data: mujoco.MjData) -> float:
        """Squared joint torque of the physics step just taken (sensors of its start)."""
        u = data.sensordata[self._sens]
        self.last_u = u.copy()
        return float(u @ u)

    def after(self, model: mujoco.MjModel, data: mujoco.MjData, usq: float) -> tuple[float, bool]:
        """Finish the control step: release, costs, divergence. Returns (reward, done)."""
        p = self.profile
        i = self.step_index
        step_torque = p.torque_weight * usq / p.n_substeps
        self.torque_cost += step_torque
        if p.exact_course and i == p.release_step:
            q, qd = data.qpos[self._q], data.qvel[self._v]
            data.qpos[self._bq] = forward_kinematics(q)
            vel = _ee_velocity(q, qd)
            vel[1] += p.gravity * model.opt.timestep
            data.qvel[self._bv] = vel
            self.released = True
        elif not p.exact_course and data.time >= p.release_time - 1e-9:
            self.released = True
        self.step_index = i + 1
        state = np.concatenate([data.qpos, data.qvel])
        expected = self.step_index * p.control_dt
        if (
            not np.all(np.isfinite(state))
            or np.abs(state).max() >= DIVERGENCE_BOUND
            or abs(data.time - expected) > 1e-6
            or not np.isfinite(step_torque)
        ):
            self.diverged = True
            return DIVERGENCE_PENALTY, True
        reward = -step_torque
        done = self.step_index >= self.n_steps
        if done:
            diff = np.asarray(p.target) - data.qpos[self._bq]
            self.distance_cost = p.distance_weight * float(diff @ diff)
            reward -= self.distance_cost
        return reward, done

    def control_step(
        self, model: mujoco.MjModel, data: mujoco.MjData, action: np.ndarray
    ) -> tuple[float, bool]:
        """Apply ``action`` for one control step; returns (reward, done)."""
        self.before(data, action)
        usq = 0.0
        for _ in range(self.profile.n_substeps):
            mujoco.mj_step(model, data)
            usq += self.record_substep(data)
        return self.after(model, data, usq)
