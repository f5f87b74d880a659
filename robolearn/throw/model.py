"""The throw's MuJoCo model: build and configure it, its named layout, its initial state.

- :func:`build_model` / :func:`configure_model` write a profile's constants into the MJCF;
- :class:`ThrowLayout` holds every address the task needs, looked up by name once
  (in the spirit of dm_control's ``Physics.named``): nobody computes ``1 + qposadr``;
- :func:`reset_data` and :func:`initial_state` put the arm at the DMP start and the ball
  on the end effector (held by the weld in the physical profile);
- :func:`eq_schedule` is the physical profile's weld on/off sequence per physics step.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robolearn.assets import model_path
from robolearn.throw.kinematics import forward_kinematics
from robolearn.throw.profiles import ThrowProfile

__all__ = [
    "FULLPHYSICS",
    "StateColumns",
    "ThrowLayout",
    "build_model",
    "configure_model",
    "eq_schedule",
    "initial_state",
    "reset_data",
    "set_torque_mode",
]

#: The state spec of every rollout (``[time, qpos, qvel, act, ...]``).
FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
_CTRL = mujoco.mjtState.mjSTATE_CTRL.value
_EQ_ACTIVE = mujoco.mjtState.mjSTATE_EQ_ACTIVE.value


def build_model(profile: ThrowProfile) -> mujoco.MjModel:
    """Load the profile's MJCF and write the profile's constants into it.

    The gains, gravity and control period in the XML already equal the
    defaults; setting them from the profile keeps one source of truth and
    allows overrides (``get_profile("physical", torque_limit=50)``).
    """
    model = mujoco.MjModel.from_xml_path(str(model_path(profile.model_file)))
    configure_model(model, profile)
    return model


def configure_model(model: mujoco.MjModel, profile: ThrowProfile, prefix: str = "") -> None:
    """Write the profile's gains, gravity, timestep, target and options into ``model``.

    ``prefix``: configure the throw whose elements are named ``prefix + name`` (the
    copies of a packed model, :mod:`robolearn.throw.packed`); the target site and the
    ground belong to the unprefixed throw only.

    The physical profile's constraint solver runs without warm start and with sparse
    Jacobians: the two settings under which the weld's solve in a model of several
    throws (one constraint island each) did not depend on the other throws, bit for bit
    (:class:`robolearn.throw.packed.PackedPhysical`; with warm start or MuJoCo's
    automatic dense/sparse switch at 60 dofs the copies drifted apart at ~1e-12). It is
    CG rather than the MJCF's Newton: on the weld's small islands it takes three cheap
    iterations where Newton takes one expensive one, and a packed hold step costs ~1.5x
    as much with Newton. Together these move the physical numbers by ~1e-14 relative from the
    MJCF's defaults (tested to 1e-12).
    """
    for name in ("p1", "p2"):
        a = model.actuator(prefix + name).id
        model.actuator_gainprm[a, 0] = profile.kp
        model.actuator_biasprm[a, 1] = -profile.kp
    for name in ("v1", "v2"):
        a = model.actuator(prefix + name).id
        model.actuator_gainprm[a, 0] = profile.kd
        model.actuator_biasprm[a, 2] = -profile.kd
    model.opt.gravity[:] = (0.0, 0.0, -profile.gravity)
    model.opt.timestep = profile.control_dt / profile.n_substeps
    if not profile.exact_course:
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_WARMSTART.value
        model.opt.jacobian = mujoco.mjtJacobian.mjJAC_SPARSE.value
        model.opt.solver = mujoco.mjtSolver.mjSOL_CG.value
    if profile.torque_limit is not None:
        for name in ("j1", "j2"):
            j = model.joint(prefix + name).id
            model.jnt_actfrclimited[j] = 1
            model.jnt_actfrcrange[j] = (-profile.torque_limit, profile.torque_limit)
    if prefix:
        return
    site = model.site("target").id
    model.site_pos[site] = (profile.target[0], 0.0, profile.target[1])
    if "ground" in {model.geom(i).name for i in range(model.ngeom)}:
        g = model.geom("ground").id
        if profile.ground:
            model.geom_conaffinity[g] = 1
            # The broad phase filters on per-body unions compiled from the geoms.
            body = model.geom_bodyid[g]
            model.body_conaffinity[body] |= 1
        else:  # no contact: do not draw a floor the ball would pass through
            model.geom_rgba[g, 3] = 0.0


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


@dataclass(frozen=True)
class StateColumns:
    """Columns of the task's quantities in a full-physics state vector ``[time, qpos, qvel, ...]``.

    Attributes
    ----------
    time : int
    arm_q, arm_v : ndarray (2,)
        Joint angles and velocities of j1, j2.
    ball_q, ball_v : ndarray (2,)
        Ball position and velocity (x, z).
    """

    time: int
    arm_q: np.ndarray
    arm_v: np.ndarray
    ball_q: np.ndarray
    ball_v: np.ndarray


@dataclass(frozen=True)
class ThrowLayout:
    """Every address of a throw model the task uses, looked up by name once.

    Attributes
    ----------
    arm_q, arm_v : ndarray (2,)
        ``qpos`` / ``qvel`` addresses of the hinges j1, j2.
    ball_q, ball_v : ndarray (2,)
        ``qpos`` / ``qvel`` addresses of the ball's x and z (course: slides bx, bz;
        physical: the free joint's x and z components).
    ball_free : slice or None
        Physical profile: the ball free joint's 7 ``qpos`` entries (position, quaternion).
    torque : ndarray (2,)
        ``sensordata`` addresses of the joint torques u1, u2.
    act_pos, act_vel : ndarray (2,)
        Position (desired angle) and velocity (desired rate) actuators.
    weld : int or None
        Id of the weld equality holding the ball (physical profile), else None.
    exact_course : bool
        The model is the course's (slide-joint ball, hand-over at the release).
    nstate : int
        Size of a full-physics state.
    control_spec : int
        ``mjtState`` bits of the rollout controls (``CTRL``, plus ``EQ_ACTIVE`` with a weld).
    ncontrol : int
        Size of one control vector under ``control_spec``.
    state : StateColumns
        The same quantities as columns of a full-physics state.
    """

    arm_q: np.ndarray
    arm_v: np.ndarray
    ball_q: np.ndarray
    ball_v: np.ndarray
    ball_free: slice | None
    torque: np.ndarray
    act_pos: np.ndarray
    act_vel: np.ndarray
    weld: int | None
    exact_course: bool
    nstate: int
    control_spec: int
    ncontrol: int
    state: StateColumns

    @classmethod
    def of(cls, model: mujoco.MjModel) -> ThrowLayout:
        """The layout of a throw model (course or physical MJCF)."""
        arm = [model.joint(n) for n in ("j1", "j2")]
        arm_q = np.array([j.qposadr[0] for j in arm])
        arm_v = np.array([j.dofadr[0] for j in arm])
        names = {model.joint(i).name for i in range(model.njnt)}
        exact = "bx" in names
        if exact:
            bx, bz = model.joint("bx"), model.joint("bz")
            ball_q = np.array([bx.qposadr[0], bz.qposadr[0]])
            ball_v = np.array([bx.dofadr[0], bz.dofadr[0]])
            ball_free, weld, spec = None, None, _CTRL
        else:
            free = model.joint("ball")
            adr, dadr = free.qposadr[0], free.dofadr[0]
            ball_q = np.array([adr, adr + 2])  # x and z of the free joint's position
            ball_v = np.array([dadr, dadr + 2])
            ball_free = slice(adr, adr + 7)
            weld, spec = model.equality("hold").id, _CTRL | _EQ_ACTIVE
        q0, v0 = 1, 1 + model.nq  # [time, qpos, qvel, ...]
        return cls(
            arm_q=arm_q, arm_v=arm_v, ball_q=ball_q, ball_v=ball_v, ball_free=ball_free,
            torque=np.array([model.sensor_adr[model.sensor(n).id] for n in ("u1", "u2")]),
            act_pos=np.array([model.actuator(n).id for n in ("p1", "p2")]),
            act_vel=np.array([model.actuator(n).id for n in ("v1", "v2")]),
            weld=weld, exact_course=exact,
            nstate=mujoco.mj_stateSize(model, FULLPHYSICS),
            control_spec=spec, ncontrol=mujoco.mj_stateSize(model, spec),
            state=StateColumns(0, q0 + arm_q, v0 + arm_v, q0 + ball_q, v0 + ball_v),
        )


def reset_data(model: mujoco.MjModel, data: mujoco.MjData, profile: ThrowProfile,
               layout: ThrowLayout | None = None) -> None:
    """Reset ``data``: arm at the DMP start at rest, ball on the end effector (weld on)."""
    layout = ThrowLayout.of(model) if layout is None else layout
    mujoco.mj_resetData(model, data)
    start = np.array(profile.dmp.start)
    data.qpos[layout.arm_q] = start
    if layout.exact_course:
        data.qpos[layout.ball_q] = forward_kinematics(start)
    else:
        mujoco.mj_kinematics(model, data)
        # Place the ball where the weld (relative pose taken at qpos0) wants it.
        free = layout.ball_free
        data.qpos[free.start : free.start + 3] = data.site("ee").xpos
        data.qpos[free.start + 3 : free.stop] = data.xquat[model.body("link2").id]
        data.eq_active[layout.weld] = 1
    mujoco.mj_forward(model, data)


def initial_state(model: mujoco.MjModel, profile: ThrowProfile,
                  layout: ThrowLayout | None = None) -> np.ndarray:
    """Full-physics state at t = 0 (see :func:`reset_data`), shape ``(nstate,)``."""
    data = mujoco.MjData(model)
    reset_data(model, data, profile, layout)
    state = np.empty(mujoco.mj_stateSize(model, FULLPHYSICS))
    mujoco.mj_getState(model, data, state, FULLPHYSICS)
    return state


def eq_schedule(profile: ThrowProfile, model: mujoco.MjModel) -> np.ndarray | None:
    """Weld on (1) / off (0) per physics step for the physical profile; None for the course."""
    if profile.exact_course:
        return None
    n = profile.n_control_steps * profile.n_substeps
    t = np.arange(n) * model.opt.timestep
    return (t < profile.release_time - 1e-9).astype(float)


def weld_on(profile: ThrowProfile, time: float) -> bool:
    """Whether the weld holds the ball at ``time`` (the rule :func:`eq_schedule` tabulates)."""
    return time < profile.release_time - 1e-9
