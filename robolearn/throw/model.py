"""The throw's MuJoCo model: build and configure it, its named layout, its initial state.

- :func:`build_model` / :func:`configure_model` write a profile's constants into the MJCF;
- :class:`ThrowLayout` holds every address the task needs, looked up by name once
  (in the spirit of dm_control's ``Physics.named``): nobody computes ``1 + qposadr``;
- :func:`reset_data` and :func:`initial_state` put the arm at the DMP start and the ball
  on the end effector (held rigidly in the physical profile: :mod:`robolearn.throw.hold`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robolearn import validate
from robolearn.assets import model_path
from robolearn.errors import ParameterError
from robolearn.throw.kinematics import forward_kinematics, tip_pose
from robolearn.throw.profiles import ThrowProfile

__all__ = [
    "FULLPHYSICS",
    "StateColumns",
    "ThrowLayout",
    "build_model",
    "configure_model",
    "initial_state",
    "reset_data",
    "set_torque_mode",
]

#: The state spec of every rollout (``[time, qpos, qvel, act, ...]``).
FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
_CTRL = mujoco.mjtState.mjSTATE_CTRL.value


def build_model(profile: ThrowProfile) -> mujoco.MjModel:
    """Load the profile's MJCF and write the profile's constants into it.

    The gains, gravity and control period in the XML already equal the
    defaults; setting them from the profile keeps one source of truth and
    allows overrides (``get_profile("physical", torque_limit=50)``).
    """
    validate.instance("profile", profile, ThrowProfile)
    model = mujoco.MjModel.from_xml_path(str(model_path(profile.model_file)))
    configure_model(model, profile)
    return model


def configure_model(model: mujoco.MjModel, profile: ThrowProfile, prefix: str = "") -> None:
    """Write the profile's gains, gravity, timestep, target and options into ``model``.

    ``prefix``: configure the throw whose elements are named ``prefix + name`` (the
    copies of a packed model, :mod:`robolearn.throw.packed`); the target site and the
    ground belong to the unprefixed throw only.

    The physical profile's constraint solver (only the ball-ground contact of
    ``ground=True`` uses it) runs without warm start and with sparse Jacobians, CG: the
    settings under which a constraint's solve in a model of several throws (one
    constraint island each) does not depend on the other throws, bit for bit
    (:class:`robolearn.throw.packed.PackedPhysical`; with warm start or MuJoCo's
    automatic dense/sparse switch at 60 dofs the copies of the former weld drifted apart
    at ~1e-12). Sparse Jacobians also change the unconstrained dynamics' rounding, so
    these settings are fixed for every physical model, packed or not.
    """
    validate.instance("model", model, mujoco.MjModel)
    validate.instance("profile", profile, ThrowProfile)
    validate.instance("prefix", prefix, str)
    try:
        model.actuator(prefix + "p1")
    except KeyError:
        raise ParameterError("model", f"has no throw named with prefix {prefix!r} (no actuator "
                             f"{prefix + 'p1'!r})") from None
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
    ball_pose, ball_twist : slice or None
        Physical profile: the ball free joint's 7 ``qpos`` (position, quaternion) and 6
        ``qvel`` (linear, angular) entries.
    """

    time: int
    arm_q: np.ndarray
    arm_v: np.ndarray
    ball_q: np.ndarray
    ball_v: np.ndarray
    ball_pose: slice | None = None
    ball_twist: slice | None = None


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
    exact_course : bool
        The model is the course's (slide-joint ball, hand-over at the release).
    nstate : int
        Size of a full-physics state.
    control_spec : int
        ``mjtState`` bits of the rollout controls (``CTRL``: the four actuators).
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
    exact_course: bool
    nstate: int
    control_spec: int
    ncontrol: int
    state: StateColumns

    @classmethod
    def of(cls, model: mujoco.MjModel) -> ThrowLayout:
        """The layout of a throw model (course or physical MJCF; the physical one's flight
        model, with the free ball)."""
        validate.instance("model", model, mujoco.MjModel)
        try:
            return cls._of(model)
        except KeyError as exc:
            raise ParameterError("model", f"not a throw model ({exc.args[0]})") from None

    @classmethod
    def _of(cls, model: mujoco.MjModel) -> ThrowLayout:
        arm = [model.joint(n) for n in ("j1", "j2")]
        arm_q = np.array([j.qposadr[0] for j in arm])
        arm_v = np.array([j.dofadr[0] for j in arm])
        names = {model.joint(i).name for i in range(model.njnt)}
        exact = "bx" in names
        if exact:
            bx, bz = model.joint("bx"), model.joint("bz")
            ball_q = np.array([bx.qposadr[0], bz.qposadr[0]])
            ball_v = np.array([bx.dofadr[0], bz.dofadr[0]])
            ball_free = pose = twist = None
        else:
            free = model.joint("ball")
            adr, dadr = free.qposadr[0], free.dofadr[0]
            ball_q = np.array([adr, adr + 2])  # x and z of the free joint's position
            ball_v = np.array([dadr, dadr + 2])
            ball_free = slice(adr, adr + 7)
        q0, v0 = 1, 1 + model.nq  # [time, qpos, qvel, ...]
        if not exact:
            pose, twist = slice(q0 + adr, q0 + adr + 7), slice(v0 + dadr, v0 + dadr + 6)
        return cls(
            arm_q=arm_q, arm_v=arm_v, ball_q=ball_q, ball_v=ball_v, ball_free=ball_free,
            torque=np.array([model.sensor_adr[model.sensor(n).id] for n in ("u1", "u2")]),
            act_pos=np.array([model.actuator(n).id for n in ("p1", "p2")]),
            act_vel=np.array([model.actuator(n).id for n in ("v1", "v2")]),
            exact_course=exact,
            nstate=mujoco.mj_stateSize(model, FULLPHYSICS),
            control_spec=_CTRL, ncontrol=mujoco.mj_stateSize(model, _CTRL),
            state=StateColumns(0, q0 + arm_q, v0 + arm_v, q0 + ball_q, v0 + ball_v, pose, twist),
        )


def reset_data(model: mujoco.MjModel, data: mujoco.MjData, profile: ThrowProfile,
               layout: ThrowLayout | None = None) -> None:
    """Reset ``data``: arm at the DMP start at rest, ball on the end effector (physical:
    with link 2's tip pose, :func:`~robolearn.throw.kinematics.tip_pose`)."""
    layout = ThrowLayout.of(model) if layout is None else layout
    mujoco.mj_resetData(model, data)
    start = np.array(profile.dmp.start)
    data.qpos[layout.arm_q] = start
    if layout.exact_course:
        data.qpos[layout.ball_q] = forward_kinematics(start)
    else:
        pos, quat = tip_pose(start)  # as robolearn.throw.hold.flight_states places it
        free = layout.ball_free
        assert free is not None  # a full-physics layout has the ball's free joint
        data.qpos[free.start : free.start + 3] = pos
        data.qpos[free.start + 3 : free.stop] = quat
    mujoco.mj_forward(model, data)


def initial_state(model: mujoco.MjModel, profile: ThrowProfile,
                  layout: ThrowLayout | None = None) -> np.ndarray:
    """Full-physics state at t = 0 (see :func:`reset_data`), shape ``(nstate,)``."""
    validate.instance("model", model, mujoco.MjModel)
    validate.instance("profile", profile, ThrowProfile)
    if layout is not None:
        validate.instance("layout", layout, ThrowLayout)
    data = mujoco.MjData(model)
    reset_data(model, data, profile, layout)
    state = np.empty(mujoco.mj_stateSize(model, FULLPHYSICS))
    mujoco.mj_getState(model, data, state, FULLPHYSICS)
    return state
