"""The tracking rig: a copy of the model with PD servos, gravity compensation and force sensors."""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from robolearn import validate
from robolearn.errors import ArgumentTypeError, ParameterError
from robolearn.mjcf import ModelLike, chain_joints, load_spec, strip_free_bodies
from robolearn.simulate.config import joint_samples, per_joint, takes_model

__all__ = [
    "INTEGRATORS", "INTEGRATOR_NAMES", "build_rig", "declared_limits", "physics_step",
    "rig_controls", "set_gains", "steps_per_sample", "tracking_spec",
]

#: The integrators a run may use; ``"model"`` (the default) keeps the file's own.
INTEGRATORS = {
    "model": None,
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}
INTEGRATOR_NAMES = {int(v): k for k, v in INTEGRATORS.items() if v is not None}


def physics_step(timestep: float, rate: float) -> tuple[float, int]:
    """The physics time step and steps per sample for a file's ``timestep`` and a sample ``rate``.

    The file's step is kept when it divides the sample period ``1 / rate`` (to 1e-9);
    otherwise the largest step below it that does (``period / ceil(period / timestep)``),
    so that the sample rate is free of the physics step and the physics never coarser
    than the file's.
    """
    timestep = validate.positive("timestep", timestep)
    period = 1.0 / validate.positive("rate", rate)
    steps = max(1, int(np.ceil(period / timestep - 1e-9)))
    return period / steps, steps


@takes_model
def steps_per_sample(model: mujoco.MjModel, rate: float | None) -> int:
    """Physics steps per sample of a rigged model at ``rate`` (1 without a rate)."""
    if rate is None:
        return 1
    rate = validate.positive("rate", rate)
    step_fraction = rate * model.opt.timestep  # 0 for a subnormal rate
    ratio = 1.0 / step_fraction if step_fraction > 0 else math.inf
    if not math.isfinite(ratio):  # a rate of ~1e-308 Hz: no whole number of steps exists
        raise ParameterError("rate", f"{rate:g} Hz is too low for physics steps of "
                             f"{model.opt.timestep:g} s")
    steps = round(ratio)
    if steps < 1 or abs(steps * model.opt.timestep * rate - 1.0) > 1e-9:
        raise ParameterError("rate", f"{rate:g} Hz is not a whole number of physics steps of "
                             f"{model.opt.timestep:g} s")
    return steps


def _limited(spec: mujoco.MjSpec, flag, rng) -> bool:
    """MuJoCo's rule: ``limited="true"``, or ``"auto"`` with autolimits and a range given."""
    if flag == mujoco.mjtLimited.mjLIMITED_TRUE:
        return True
    auto = flag == mujoco.mjtLimited.mjLIMITED_AUTO and bool(spec.compiler.autolimits)
    return auto and float(rng[0]) < float(rng[1])


def _intersect(limits: np.ndarray, j: int, lo: float, hi: float) -> None:
    limits[j] = [max(limits[j, 0], lo), min(limits[j, 1], hi)]


def declared_limits(spec: mujoco.MjSpec, joints: Sequence) -> dict[str, np.ndarray]:
    """Per-joint ``[low, high]`` limits the file declares, ``+-inf`` where none.

    ``"position"``: the joint ``range`` and the ``ctrlrange`` of position servos on
    the joint (divided by the gear); ``"velocity"``: the ``ctrlrange`` of velocity
    servos; ``"torque"``: the joint's ``actuatorfrcrange``, each actuator's
    ``forcerange`` times its gear, and for direct-force actuators (``motor``:
    fixed gain, no bias) ``ctrlrange`` times gain times gear. ``limited="auto"``
    counts as MuJoCo counts it (autolimits and a range given).
    """
    validate.instance("spec", spec, mujoco.MjSpec)
    if isinstance(joints, str | bytes) or not isinstance(joints, Sequence):
        raise ArgumentTypeError("joints", f"must be a sequence of the spec's joints, got "
                                f"{type(joints).__name__}")
    for joint in joints:
        validate.instance("joints", joint, mujoco.MjsJoint, "sequence of mujoco.MjsJoint")
    n = len(joints)
    out = {kind: np.tile([-np.inf, np.inf], (n, 1)) for kind in ("position", "velocity", "torque")}
    index = {joint.name: j for j, joint in enumerate(joints) if joint.name}
    for j, joint in enumerate(joints):
        if _limited(spec, joint.limited, joint.range):
            _intersect(out["position"], j, *joint.range)
        if _limited(spec, joint.actfrclimited, joint.actfrcrange):
            _intersect(out["torque"], j, *joint.actfrcrange)
    for act in spec.actuators:
        target = index.get(act.target)
        if act.trntype != mujoco.mjtTrn.mjTRN_JOINT or target is None:
            continue
        j = target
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
    """A copy of ``model`` rigged for PD tracking with gravity compensation; see :func:`build_rig`
    (the same keyword options)."""
    return build_rig(model, **options)[0]


def build_rig(
    model: ModelLike,
    *,
    rate: float = 500.0,
    integrator: str = "model",
    viscous=0.0,
    coulomb=0.0,
    gravity: float | None = None,
    contact: bool = False,
) -> tuple[mujoco.MjSpec, dict[str, np.ndarray]]:
    """A copy of ``model`` rigged for PD tracking with gravity compensation.

    Existing actuators and sensors are replaced, free bodies are removed (see
    :func:`robolearn.mjcf.strip_free_bodies`). The physics is the file's: its
    integrator (unless ``integrator`` names another of :data:`INTEGRATORS`) and its
    time step where that divides the sample period ``1 / rate``, else the largest
    step below it that does (:func:`physics_step`); damping and armature as declared
    (MuJoCo integrates damping implicitly under ``Euler``, ``implicit`` and
    ``implicitfast``). ``viscous`` and ``coulomb`` are *added* to the joint
    ``damping`` and ``frictionloss`` the file declares (so the simulated
    friction is the file's plus these). The force limits of the file's
    actuators become each joint's ``actuatorfrcrange``, so the tracking
    controller (gravity compensation included) never exceeds them. Where a joint
    has dry friction (``frictionloss``), a third actuator per joint feeds
    ``frictionloss sign(dq_ref)`` forward (:func:`rig_controls`), so that light
    distal joints follow the reference instead of sticking. Contacts
    are disabled unless ``contact`` (identification data should not contain
    forces the rigid-body model cannot explain). Actuator gains are set later
    (:func:`simulate`), per model. Returns the spec and the file's
    :func:`declared_limits`.
    """
    if not isinstance(integrator, str) or integrator not in INTEGRATORS:
        raise ParameterError("integrator", f"unknown {integrator!r} (choose {', '.join(INTEGRATORS)})")
    rate = validate.positive("rate", rate)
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
    spec.option.timestep = physics_step(float(spec.option.timestep), rate)[0]
    if INTEGRATORS[integrator] is not None:
        spec.option.integrator = INTEGRATORS[integrator]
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
    kinds = ("pos", "vel") + (("ff",) if any(float(j.frictionloss) > 0 for j in joints) else ())
    for kind in kinds:
        for joint in joints:
            act = spec.add_actuator(
                name=f"{kind}_{joint.name}", target=joint.name, trntype=mujoco.mjtTrn.mjTRN_JOINT
            )
            if kind == "pos":
                act.set_to_position(kp=1.0)
            elif kind == "vel":
                act.set_to_velocity(kv=1.0)
            else:  # dry-friction feedforward Fc sign(dq_ref), as a real joint controller has
                act.set_to_motor()
    for joint in joints:
        spec.add_sensor(
            name=f"u_{joint.name}",
            type=mujoco.mjtSensor.mjSENS_JOINTACTFRC,
            objtype=mujoco.mjtObj.mjOBJ_JOINT,
            objname=joint.name,
        )
    return spec, declared


@takes_model
def rig_controls(model: mujoco.MjModel, q_ref: np.ndarray, dq_ref: np.ndarray) -> np.ndarray:
    """The controls of a rigged model per sample: the reference position and velocity, and
    the dry-friction feedforward ``frictionloss sign(dq_ref)`` where the rig has it."""
    n = model.njnt
    q_ref = joint_samples("q_ref", q_ref, model.nq)
    dq_ref = joint_samples("dq_ref", dq_ref, model.nv)
    if len(dq_ref) != len(q_ref):
        raise ParameterError("dq_ref", f"has {len(dq_ref)} samples, q_ref {len(q_ref)}")
    parts = [q_ref, dq_ref]
    if model.nu == 3 * n:
        parts.append(np.asarray(model.dof_frictionloss[:n], float) * np.sign(dq_ref))
    return np.ascontiguousarray(np.concatenate(parts, axis=1))


@takes_model
def set_gains(model: mujoco.MjModel, kp: np.ndarray, kd: np.ndarray) -> None:
    """Write PD gains into the position/velocity actuators made by :func:`tracking_spec`."""
    n = model.njnt
    if model.nu < 2 * n:
        raise ParameterError("model", f"is not rigged by tracking_spec ({model.nu} actuators for "
                             f"{n} joints)")
    kp, kd = per_joint("kp", kp, n), per_joint("kd", kd, n)
    model.actuator_gainprm[:n, 0] = kp
    model.actuator_biasprm[:n, 1] = -kp
    model.actuator_gainprm[n:2 * n, 0] = kd
    model.actuator_biasprm[n:2 * n, 2] = -kd

