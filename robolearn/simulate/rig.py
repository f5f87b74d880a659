"""The tracking rig: a copy of the model with PD servos, gravity compensation and force sensors."""

from __future__ import annotations

import mujoco
import numpy as np

from robolearn.errors import ParameterError
from robolearn.mjcf import ModelLike, chain_joints, load_spec, strip_free_bodies
from robolearn.simulate.config import per_joint

_INTEGRATORS = {
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
}


def _limited(spec: mujoco.MjSpec, flag, rng) -> bool:
    """MuJoCo's rule: ``limited="true"``, or ``"auto"`` with autolimits and a range given."""
    if flag == mujoco.mjtLimited.mjLIMITED_TRUE:
        return True
    auto = flag == mujoco.mjtLimited.mjLIMITED_AUTO and bool(spec.compiler.autolimits)
    return auto and float(rng[0]) < float(rng[1])


def _intersect(limits: np.ndarray, j: int, lo: float, hi: float) -> None:
    limits[j] = [max(limits[j, 0], lo), min(limits[j, 1], hi)]


def declared_limits(spec: mujoco.MjSpec, joints) -> dict[str, np.ndarray]:
    """Per-joint ``[low, high]`` limits the file declares, ``+-inf`` where none.

    ``"position"``: the joint ``range`` and the ``ctrlrange`` of position servos on
    the joint (divided by the gear); ``"velocity"``: the ``ctrlrange`` of velocity
    servos; ``"torque"``: the joint's ``actuatorfrcrange``, each actuator's
    ``forcerange`` times its gear, and for direct-force actuators (``motor``:
    fixed gain, no bias) ``ctrlrange`` times gain times gear. ``limited="auto"``
    counts as MuJoCo counts it (autolimits and a range given).
    """
    n = len(joints)
    out = {kind: np.tile([-np.inf, np.inf], (n, 1)) for kind in ("position", "velocity", "torque")}
    index = {joint.name: j for j, joint in enumerate(joints) if joint.name}
    for j, joint in enumerate(joints):
        if _limited(spec, joint.limited, joint.range):
            _intersect(out["position"], j, *joint.range)
        if _limited(spec, joint.actfrclimited, joint.actfrcrange):
            _intersect(out["torque"], j, *joint.actfrcrange)
    for act in spec.actuators:
        j = index.get(act.target)
        if act.trntype != mujoco.mjtTrn.mjTRN_JOINT or j is None:
            continue
        gear = float(act.gear[0]) or 1.0
        if _limited(spec, act.forcelimited, act.forcerange):
            _intersect(out["torque"], j, *np.sort(np.asarray(act.forcerange, float) * abs(gear)))
        if not _limited(spec, act.ctrllimited, act.ctrlrange) or act.gaintype != mujoco.mjtGain.mjGAIN_FIXED:
            continue
        ctrl = np.asarray(act.ctrlrange, float)
        gain, bias = float(act.gainprm[0]), np.asarray(act.biasprm[:3], float)
        if act.biastype == mujoco.mjtBias.mjBIAS_NONE:
            _intersect(out["torque"], j, *np.sort(ctrl * gain * gear))
        elif act.biastype == mujoco.mjtBias.mjBIAS_AFFINE and gain > 0 and bias[0] == 0:
            if bias[1] == -gain:  # position servo: ctrl is the target of gear * q
                _intersect(out["position"], j, *np.sort(ctrl / gear))
            elif bias[1] == 0 and bias[2] == -gain:  # velocity servo
                _intersect(out["velocity"], j, *np.sort(ctrl / gear))
    return out


def tracking_spec(model: ModelLike, **options) -> mujoco.MjSpec:
    """A copy of ``model`` rigged for PD tracking with gravity compensation; see :func:`rig`
    (the same keyword options)."""
    return rig(model, **options)[0]


def rig(
    model: ModelLike,
    *,
    rate: float = 500.0,
    integrator: str = "RK4",
    viscous=0.0,
    coulomb=0.0,
    gravity: float | None = None,
    contact: bool = False,
) -> tuple[mujoco.MjSpec, dict[str, np.ndarray]]:
    """A copy of ``model`` rigged for PD tracking with gravity compensation.

    Existing actuators and sensors are replaced, free bodies are removed (see
    :func:`robolearn.mjcf.strip_free_bodies`), the time step becomes
    ``1 / rate``. ``viscous`` and ``coulomb`` are *added* to the joint
    ``damping`` and ``frictionloss`` the file declares (so the simulated
    friction is the file's plus these). The force limits of the file's
    actuators become each joint's ``actuatorfrcrange``, so the tracking
    controller (gravity compensation included) never exceeds them. Contacts
    are disabled unless ``contact`` (identification data should not contain
    forces the rigid-body model cannot explain). Actuator gains are set later
    (:func:`simulate`), per model. Returns the spec and the file's
    :func:`declared_limits`.
    """
    if integrator not in _INTEGRATORS:
        raise ParameterError("integrator", f"unknown {integrator!r} (choose {sorted(_INTEGRATORS)})")
    if not np.isfinite(rate) or rate <= 0:
        raise ParameterError("rate", f"must be a positive number of Hz, got {rate}")
    spec = load_spec(model)
    strip_free_bodies(spec)
    joints = chain_joints(spec)
    n = len(joints)
    taken = {j.name for j in joints}
    for j, joint in enumerate(joints):
        if not joint.name:  # the rig's actuators and sensors address joints by name
            name = f"q{j + 1}"
            while name in taken:
                name += "_"
            joint.name = name
            taken.add(name)
    viscous = per_joint("viscous", viscous, n)
    coulomb = per_joint("coulomb", coulomb, n)
    declared = declared_limits(spec, joints)
    limits = declared["torque"]
    for item in list(spec.actuators) + list(spec.sensors):
        spec.delete(item)
    spec.option.timestep = 1.0 / rate
    spec.option.integrator = _INTEGRATORS[integrator]
    if integrator == "Euler":
        # Damping is integrated explicitly, so that (dq_next - dq) / dt is exactly qacc.
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
    if not contact:
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    if gravity is not None:
        spec.option.gravity = [0.0, 0.0, -float(gravity)]
    for body in spec.bodies[1:]:
        body.gravcomp = 1.0
    for j, joint in enumerate(joints):
        joint.actgravcomp = True
        # Linear term only: the file's damping plus the added viscous friction.
        joint.damping = [float(joint.damping[0]) + viscous[j], 0.0, 0.0]
        joint.frictionloss = float(joint.frictionloss) + coulomb[j]
        if np.all(np.isfinite(limits[j])):
            joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.actfrcrange = limits[j]
        elif np.any(np.isfinite(limits[j])):
            joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.actfrcrange = np.clip(limits[j], -1e10, 1e10)
    for kind in ("pos", "vel"):
        for joint in joints:
            act = spec.add_actuator(
                name=f"{kind}_{joint.name}", target=joint.name, trntype=mujoco.mjtTrn.mjTRN_JOINT
            )
            if kind == "pos":
                act.set_to_position(kp=1.0)
            else:
                act.set_to_velocity(kv=1.0)
    for joint in joints:
        spec.add_sensor(
            name=f"u_{joint.name}",
            type=mujoco.mjtSensor.mjSENS_JOINTACTFRC,
            objtype=mujoco.mjtObj.mjOBJ_JOINT,
            objname=joint.name,
        )
    return spec, declared


def set_gains(model: mujoco.MjModel, kp: np.ndarray, kd: np.ndarray) -> None:
    """Write PD gains into the position/velocity actuators made by :func:`tracking_spec`."""
    n = model.njnt
    model.actuator_gainprm[:n, 0] = kp
    model.actuator_biasprm[:n, 1] = -kp
    model.actuator_gainprm[n:, 0] = kd
    model.actuator_biasprm[n:, 2] = -kd

