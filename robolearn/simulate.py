"""Torque data sets from simulated tracking, for any MJCF chain of hinge/slide joints.

The robot follows random point-to-point movements: minimum-jerk segments
between random targets inside a workspace box. A PD controller with gravity
compensation tracks them, realised natively in MuJoCo so that the whole data
set is one :func:`mujoco.rollout` call with precomputed controls:

- one ``position`` actuator (gain ``kp``) and one ``velocity`` actuator (gain
  ``kd``) per joint, whose controls are the reference position and velocity,
  so the applied force is ``kp (q_ref - q) + kd (dq_ref - dq)``;
- ``gravcomp = 1`` on every body with ``actuatorgravcomp`` on every joint, so
  the gravity-compensation force is part of the actuator force.

Each sample records the state before a step, the force applied during it
(``qfrc_actuator``, read by ``jointactuatorfrc`` sensors) and the acceleration
it produced (``qacc`` of ``mj_forward`` at that pre-step state). Noise-free
samples therefore satisfy the rigid-body inverse dynamics to solver precision.
With the (explicit) Euler integrator ``qacc = (dq_next - dq) / dt`` exactly.
RK4's final ``qacc`` belongs to an intermediate stage, so a second, batched,
one-step explicit-Euler rollout from every pre-step state recovers it natively
the same way.

The data are honest about what the rigid-body model can explain:

- the targets stay inside the joint ranges and position-servo ``ctrlrange`` (with
  :data:`RANGE_MARGIN`), the reference speed inside velocity-servo ``ctrlrange``, and
  movements are slowed down until their inverse dynamics fit the declared force
  limits, which also bound the controller (:func:`declared_limits`);
- contacts are disabled unless asked for; samples in which a joint limit, an
  equality constraint or a contact acts are found by re-evaluating each state with
  those constraints off (one more batched rollout, skipped when no constraint row
  can exist) and dropped, or kept with their constraint force on request; the data
  set's ``metadata`` counts them (:func:`record`, :func:`simulate`);
- default gains are lowered where the closed loop would be too stiff for the
  explicit integrator at the rate, and a run that still diverges is a
  :class:`~robolearn.errors.SimulationError`, never a file.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import mujoco.rollout
import numpy as np
from scipy.signal import savgol_filter

from robolearn import validate
from robolearn.dataset import TorqueDataset
from robolearn.errors import ParameterError, SimulationError
from robolearn.mjcf import ModelLike, chain_joints, compile_spec, load_spec, strip_free_bodies
from robolearn.mjwarn import captured_warnings
from robolearn.progress import bar

_INTEGRATORS = {
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
}
_FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


@dataclass(frozen=True)
class Noise:
    """Standard deviations of additive Gaussian measurement noise per channel group."""

    q: float = 0.0
    dq: float = 0.0
    ddq: float = 0.0
    u: float = 0.0

    def __post_init__(self) -> None:
        for name in ("q", "dq", "ddq", "u"):
            validate.non_negative(f"noise {name}", getattr(self, name))

    @property
    def any(self) -> bool:
        return any(getattr(self, n) > 0 for n in ("q", "dq", "ddq", "u"))

    def apply(self, q, dq, ddq, u, rng: np.random.Generator):
        """The four channels with this noise added (unchanged, and no draws, when zero)."""
        if not self.any:
            return q, dq, ddq, u
        return tuple(x + std * rng.standard_normal(x.shape)
                     for x, std in ((q, self.q), (dq, self.dq), (ddq, self.ddq), (u, self.u)))


def _per_joint(name: str, value, n: int, *, minimum: float = 0.0, strict: bool = False):
    arr = np.asarray(value, dtype=float)
    if arr.ndim > 1 or arr.size not in (1, n):
        raise ParameterError(name, f"needs one value or one per joint ({n}), got {arr.tolist()}")
    arr = np.broadcast_to(arr.reshape(-1), (n,)).copy()
    bad = ~np.isfinite(arr) | (arr <= minimum if strict else arr < minimum)
    if bad.any():
        op = ">" if strict else ">="
        raise ParameterError(name, f"must be finite and {op} {minimum}, got {arr.tolist()}")
    return arr


def min_jerk(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 and its first two s-derivatives."""
    s = np.clip(s, 0.0, 1.0)
    p = s**3 * (10 - 15 * s + 6 * s**2)
    dp = 30 * s**2 * (1 - s) ** 2
    ddp = 60 * s * (1 - s) * (1 - 2 * s)
    return p, dp, ddp


def point_to_point_reference(
    n_samples: int,
    rate: float,
    workspace: np.ndarray,
    rng: np.random.Generator,
    segment_duration: tuple[float, float] = (0.4, 1.2),
    max_velocity: np.ndarray | None = None,
    max_torque: np.ndarray | None = None,
    torque: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random minimum-jerk movements between targets drawn uniformly in ``workspace``.

    Parameters
    ----------
    n_samples, rate
        Number of reference samples and their rate (Hz).
    workspace
        Array (n, 2) of per-joint ``[low, high]`` bounds for the targets.
    rng
        Source of the targets and segment durations.
    segment_duration
        ``(shortest, longest)`` segment duration in seconds, drawn uniformly.
    max_velocity
        Per-joint speed limit (``inf`` for none): a segment that would exceed it
        is slowed down (a minimum-jerk move peaks at ``1.875 * distance / duration``).
    max_torque, torque
        Per-joint force limit and a function ``torque(q, dq, ddq) -> (k, n)`` of the
        forces a reference needs (e.g. inverse dynamics): segments that need more
        than :data:`TORQUE_HEADROOM` of a limit are slowed down, for up to
        :data:`TORQUE_ROUNDS` rounds (a move that gravity alone makes infeasible
        stays; the simulator counts saturated samples).

    Returns
    -------
    q, dq, ddq : ndarray, shape (n_samples, n)
        The reference and its derivatives; it starts at rest at the first target.
    """
    lo, hi = workspace[:, 0], workspace[:, 1]
    t = np.arange(n_samples) / rate
    total = t[-1] + 1.0 / rate
    bounds = [0.0]
    while bounds[-1] < total:
        bounds.append(bounds[-1] + rng.uniform(*segment_duration))
    n_seg = len(bounds) - 1
    targets = lo + (hi - lo) * rng.random((n_seg + 1, len(lo)))
    bounds = np.asarray(bounds)
    if max_velocity is not None and np.any(np.isfinite(max_velocity)):
        vmax = np.asarray(max_velocity, dtype=float)
        vmax = np.where(vmax > 0, vmax, np.inf)
        needed = 1.875 * np.max(np.abs(np.diff(targets, axis=0)) / vmax, axis=1)
        bounds = np.concatenate([[0.0], np.cumsum(np.maximum(np.diff(bounds), needed))])
    ref = _min_jerk_segments(t, bounds, targets)
    if torque is None or max_torque is None or not np.any(np.isfinite(max_torque)):
        return ref
    limit = np.where(np.asarray(max_torque, float) > 0, np.asarray(max_torque, float), np.inf)
    step = max(1, min(n_samples // 20_000, int(rate * segment_duration[0] / 10)))
    probe = np.arange(0, n_samples, step)
    for _ in range(TORQUE_ROUNDS):
        seg = np.clip(np.searchsorted(bounds, t[probe], side="right") - 1, 0, n_seg - 1)
        need = np.max(np.abs(torque(*(x[probe] for x in ref))) / limit, axis=1) / TORQUE_HEADROOM
        ratio = np.ones(n_seg)
        np.maximum.at(ratio, seg, need)
        if ratio.max() <= 1.0:
            break
        bounds = np.concatenate([[0.0], np.cumsum(np.diff(bounds) * np.minimum(ratio, 4.0))])
        ref = _min_jerk_segments(t, bounds, targets)
    return ref


#: Share of a declared force limit a reference may need (the rest is left for feedback).
TORQUE_HEADROOM = 0.8
#: Rounds of slowing down segments whose reference needs more than the force limits.
TORQUE_ROUNDS = 6


def _min_jerk_segments(t: np.ndarray, bounds: np.ndarray, targets: np.ndarray):
    """Minimum-jerk moves from ``targets[k]`` to ``targets[k + 1]`` over ``bounds[k]..bounds[k + 1]``."""
    n_seg = len(bounds) - 1
    seg = np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, n_seg - 1)
    duration = (bounds[seg + 1] - bounds[seg])[:, None]
    s = ((t - bounds[seg]) / duration[:, 0])[:, None]
    p, dp, ddp = min_jerk(s)
    delta = targets[seg + 1] - targets[seg]
    return targets[seg] + delta * p, delta * dp / duration, delta * ddp / duration**2


def inverse_dynamics(model: mujoco.MjModel, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
    """``qfrc_inverse`` of :func:`mujoco.mj_inverse` at each sample (a loop; used on a subsample)."""
    data = mujoco.MjData(model)
    out = np.empty_like(q)
    for i in range(len(q)):
        data.qpos[:], data.qvel[:], data.qacc[:] = q[i], dq[i], ddq[i]
        mujoco.mj_inverse(model, data)
        out[i] = data.qfrc_inverse
    return out


WORKSPACE_NUMERIC = "workspace"

#: Fraction of a limited joint's span kept free at each end of a target box, so
#: that tracking (which overshoots a little under coupling) stays off the limits.
RANGE_MARGIN = 0.05


def _position_limits(model: mujoco.MjModel, position_limits: np.ndarray | None) -> np.ndarray:
    limits = np.tile([-np.inf, np.inf], (model.njnt, 1))
    for j in range(model.njnt):
        if model.jnt_limited[j]:
            limits[j] = model.jnt_range[j]
    if position_limits is not None:
        pl = np.asarray(position_limits, dtype=float)
        limits = np.column_stack([np.maximum(limits[:, 0], pl[:, 0]), np.minimum(limits[:, 1], pl[:, 1])])
    return limits


def default_workspace(model: mujoco.MjModel, position_limits: np.ndarray | None = None) -> np.ndarray:
    """The model's own target box, else the central 60% of each limited joint's range.

    A model declares its box as ``<custom><numeric name="workspace" data="lo1 hi1
    lo2 hi2 ..."/></custom>``; unlimited joints without one get ``[-1, 1]``.
    ``position_limits`` (array (n, 2), e.g. the ``ctrlrange`` of the file's
    position servos, see :func:`declared_limits`) narrow the joint ranges.
    """
    for i in range(model.nnumeric):
        if model.numeric(i).name == WORKSPACE_NUMERIC:
            data = np.asarray(model.numeric(i).data, dtype=float)
            if data.size == 2 * model.njnt:
                return data.reshape(model.njnt, 2).copy()
    ws = np.tile([-1.0, 1.0], (model.njnt, 1))
    for j, (lo, hi) in enumerate(_position_limits(model, position_limits)):
        if np.isfinite(lo) and np.isfinite(hi):
            mid, half = 0.5 * (lo + hi), 0.3 * (hi - lo)
            ws[j] = [mid - half, mid + half]
    return ws


def check_workspace(
    model: mujoco.MjModel, workspace: np.ndarray, position_limits: np.ndarray | None = None
) -> np.ndarray:
    """``workspace`` as an (n, 2) array inside every limited joint's range (with margin)."""
    n = model.njnt
    ws = np.asarray(workspace, dtype=float)
    if ws.shape != (n, 2) or not np.all(np.isfinite(ws)) or np.any(ws[:, 0] > ws[:, 1]):
        raise ParameterError("workspace", f"must be {n} finite [low, high] pairs, got {ws.tolist()}")
    for j, (lo, hi) in enumerate(_position_limits(model, position_limits)):
        if not (np.isfinite(lo) and np.isfinite(hi)):
            continue
        pad = RANGE_MARGIN * (hi - lo)
        if ws[j, 0] < lo + pad or ws[j, 1] > hi - pad:
            raise ParameterError(
                "workspace", f"joint {model.joint(j).name or j}: targets {ws[j].tolist()} leave its range "
                f"[{lo:g}, {hi:g}] less a {RANGE_MARGIN:.0%} margin ([{lo + pad:g}, {hi - pad:g}])"
            )
    return ws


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


def tracking_spec(
    model: ModelLike,
    *,
    rate: float = 500.0,
    integrator: str = "RK4",
    viscous=0.0,
    coulomb=0.0,
    gravity: float | None = None,
    contact: bool = False,
) -> mujoco.MjSpec:
    """A copy of ``model`` rigged for PD tracking with gravity compensation; see :func:`rig`."""
    return rig(model, rate=rate, integrator=integrator, viscous=viscous, coulomb=coulomb,
               gravity=gravity, contact=contact)[0]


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
    viscous = _per_joint("viscous", viscous, n)
    coulomb = _per_joint("coulomb", coulomb, n)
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


#: Largest ``dt * lambda`` of the closed loop's modes the default gains allow
#: (lambda: generalised eigenvalues of the gains against the mass matrix). Explicit
#: Euler and RK4 are stable well beyond it for a critically damped mode.
STABLE_STEP = 1.0


def _mass_matrix(model: mujoco.MjModel, data: mujoco.MjData, q: np.ndarray) -> np.ndarray:
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return full


def _stiffest_step(model, kp, kd, masses, *, damping: bool = False) -> float:
    """Largest ``dt * lambda`` of the closed loop's modes over the mass matrices ``masses``.

    With ``damping`` the joints' own damping is added to ``kd`` and only the damping
    modes count.
    """
    from scipy.linalg import eigh

    dt = model.opt.timestep
    extra = np.asarray(model.dof_damping, float) if damping else 0.0
    worst = 0.0
    for m in masses:
        worst = max(worst, dt * eigh(np.diag(kd + extra), m, eigvals_only=True)[-1])
        if not damping:
            lam_p = eigh(np.diag(kp), m, eigvals_only=True)[-1]
            worst = max(worst, dt * np.sqrt(max(lam_p, 0.0)))
    return worst


#: Largest ``dt * lambda`` of the joints' own damping that explicit integration
#: (RK4, or Euler with explicit damping) takes: RK4's real stability bound is 2.79.
DAMPING_STEP = 2.5


def default_gains(
    model: mujoco.MjModel, q0: np.ndarray, bandwidth_hz: float = 4.0, configurations=None
):
    """Critically damped per-joint gains for a closed-loop bandwidth, stable at the model's rate.

    Each joint's inertia is ``M_jj + armature_j`` at ``q0`` (floored at 1e-6). If
    a closed-loop mode at ``q0`` or at ``configurations`` (array (k, n), e.g.
    samples of the reference) would then have ``dt * lambda > STABLE_STEP``
    (lambda: generalised eigenvalues of the gains plus the joints' damping
    against the mass matrix), as light distal links of a long chain or a low
    sample rate cause, the inertia becomes the joint's *apparent* inertia
    ``1 / (M^-1)_jj`` (what it feels with the others free) and the bandwidth is
    lowered until every mode satisfies the bound: explicit integration would
    otherwise explode.

    Raises
    ------
    ParameterError
        ``rate``: when the file's joint damping alone is too stiff for explicit
        integration at this rate (the message gives the rate that works).
    """
    data = mujoco.MjData(model)
    qs = [np.asarray(q0, float)] + ([] if configurations is None else list(np.asarray(configurations)))
    masses = [_mass_matrix(model, data, q) for q in qs]
    full = masses[0]
    zero = np.zeros(model.nv)
    own = _stiffest_step(model, zero, zero, masses, damping=True)
    rate = 1.0 / model.opt.timestep
    if own > DAMPING_STEP:
        raise ParameterError(
            "rate", f"the model's joint damping is too stiff for explicit integration at {rate:g} Hz "
            f"(dt * damping / inertia = {own:.3g}); use a rate >= {rate * own / DAMPING_STEP:.0f} Hz"
        )
    def stable(kp, kd) -> bool:
        return (_stiffest_step(model, kp, kd, masses) <= STABLE_STEP
                and _stiffest_step(model, kp, kd, masses, damping=True) <= DAMPING_STEP)

    omega = 2 * np.pi * bandwidth_hz
    inertia = np.maximum(np.diag(full) + model.dof_armature, 1e-6)
    kp, kd = inertia * omega**2, 2.0 * inertia * omega
    if stable(kp, kd):
        return kp, kd
    # The lightest each joint ever feels along the reference: with these gains every mode
    # of dt * M^-1 Kd stays below n * 2 omega dt wherever the mass matrix was probed.
    apparent = np.min([1.0 / np.diag(np.linalg.inv(m)) for m in masses], axis=0)
    inertia = np.maximum(apparent, 1e-6)
    kp, kd = inertia * omega**2, 2.0 * inertia * omega
    if stable(kp, kd):
        return kp, kd
    lo, hi = 0.0, 1.0
    for _ in range(40):  # bisection on the bandwidth scale
        mid = 0.5 * (lo + hi)
        if stable(kp * mid**2, kd * mid):
            lo = mid
        else:
            hi = mid
    return kp * lo**2, kd * lo


def _threads() -> int:
    return max(1, min(4, os.cpu_count() or 1))


def _state_offset(model: mujoco.MjModel, bit: mujoco.mjtState) -> int:
    """Offset of one state component inside a FULLPHYSICS state vector."""
    below = int(_FULL) & (int(bit) - 1)
    return mujoco.mj_stateSize(model, below)


#: Samples per rollout call. Fixed (not tied to the progress display) so that the
#: numbers never depend on whether a bar is shown.
CHUNK = 25_000


def _rollout_in_chunks(model, data, x0: np.ndarray, ctrl: np.ndarray):
    """One long rollout, in fixed chunks that continue from the last state (with a bar)."""
    n = ctrl.shape[0]
    states = np.empty((n, x0.size))
    sensors = np.empty((n, model.nsensordata))
    start_state = x0
    with bar(n, "simulating") as pbar:
        for start in range(0, n, CHUNK):
            stop = min(start + CHUNK, n)
            st, se = mujoco.rollout.rollout(model, data, start_state[None], ctrl[None, start:stop])
            states[start:stop], sensors[start:stop] = st[0], se[0]
            start_state = st[0, -1]
            pbar.update(stop - start)
    return states, sensors


def check_seed(seed) -> int | np.random.Generator:
    """A seed must be a non-negative integer or a :class:`numpy.random.Generator`."""
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ParameterError("seed", f"must be an integer >= 0 or a numpy Generator, got {seed!r}")
    return int(seed)


#: Constraints whose forces the rigid-body model does not explain: joint limits,
#: equality constraints and contacts (frictionloss, also a MuJoCo constraint, is the
#: joint's declared Coulomb friction and stays).
_CONSTRAINT_BITS = (int(mujoco.mjtDisableBit.mjDSBL_LIMIT) | int(mujoco.mjtDisableBit.mjDSBL_EQUALITY)
                    | int(mujoco.mjtDisableBit.mjDSBL_CONTACT))
#: A sample counts as constrained when the constraints change its acceleration by more
#: than this, relative to 1 + |ddq| (bit-identical without any active constraint).
CONSTRAINT_TOL = 1e-10
CONSTRAINT_MODES = ("drop", "keep")
#: Fewest samples per movement segment: below it the reference jumps between samples
#: and no sampled controller can follow it.
MIN_SEGMENT_SAMPLES = 2


@dataclass(frozen=True)
class Recording:
    """Samples of one tracking run, before any is dropped.

    Attributes
    ----------
    q, dq, ddq, u : ndarray, shape (N, n)
        Pre-step states, the accelerations the applied forces produced, the forces.
    constrained : ndarray of bool, shape (N,)
        Samples in which a joint limit, an equality constraint or a contact acts.
    saturated : ndarray of bool, shape (N,)
        Samples in which a joint's actuator force sits at the file's force limit.
    """

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    u: np.ndarray
    constrained: np.ndarray
    saturated: np.ndarray
    ddq_free: np.ndarray


def simulate(
    model: ModelLike,
    n_samples: int,
    *,
    rate: float = 500.0,
    seed: int | np.random.Generator = 0,
    workspace: Sequence[Sequence[float]] | np.ndarray | None = None,
    kp=None,
    kd=None,
    noise: Noise | None = None,
    viscous=0.0,
    coulomb=0.0,
    gravity: float | None = None,
    estimate_derivatives: bool = False,
    savgol_window: int = 21,
    savgol_order: int = 3,
    segment_duration: tuple[float, float] = (0.4, 1.2),
    integrator: str = "RK4",
    contact: bool = False,
    constraints: str = "drop",
) -> TorqueDataset:
    """Generate a torque data set by tracking random point-to-point movements.

    Parameters
    ----------
    model
        Shipped model name (``"spinbot"``), MJCF path, or :class:`mujoco.MjSpec`.
    n_samples
        Number of samples simulated (one per control period); samples dropped
        for constraints (see ``constraints``) are not replaced.
    rate
        Control and sample rate in Hz (the physics time step is ``1 / rate``).
    seed
        Seed (an integer >= 0) or generator for the targets, segment durations and noise.
    workspace
        Per-joint ``[low, high]`` target bounds, shape (n, 2); default
        :func:`default_workspace`. It must keep a :data:`RANGE_MARGIN` from the
        ends of every limited joint's range.
    kp, kd
        PD gains per joint (scalars broadcast); default :func:`default_gains`
        (lowered, where needed, to stay stable at ``rate``).
    noise
        Measurement noise added to the recorded channels (not to the physics).
    viscous, coulomb
        Joint friction *added* to the file's ``damping`` and ``frictionloss``
        (viscous coefficient and Coulomb force), per joint or scalar.
    gravity
        Magnitude of gravity along -z; default: the model's own.
    estimate_derivatives
        Replace ``dq`` and ``ddq`` by Savitzky-Golay derivatives of the (noisy)
        recorded ``q``, as one would on a real robot with only encoders.
    savgol_window, savgol_order
        Window length (odd, samples) and polynomial order of that filter.
    segment_duration
        Range of movement durations in seconds.
    integrator
        ``"RK4"`` (default) or ``"Euler"``.
    contact
        Keep the model's contacts (default: disabled, as identification data
        should be free of them).
    constraints
        What to do with samples in which a joint limit, an equality constraint
        or a contact acts, whose torques the rigid-body model cannot explain:
        ``"drop"`` them (default) or ``"keep"`` them (opt-in; the data set is
        then flagged ``constraint_contaminated`` in its metadata). Both count them.

    Returns
    -------
    TorqueDataset
        With ``rate`` set, the model's joint names and units, and ``metadata``
        (see :class:`robolearn.dataset.TorqueDataset`).

    Raises
    ------
    ParameterError
        On invalid arguments.
    SimulationError
        If the physics diverges (MuJoCo warnings, non-finite values, states far
        beyond the reference) or every sample is constrained.
    """
    n_samples = validate.integer("samples", n_samples, minimum=2)
    seed = check_seed(seed)
    if constraints not in CONSTRAINT_MODES:
        raise ParameterError("constraints", f"must be one of {CONSTRAINT_MODES}, got {constraints!r}")
    noise = noise or Noise()
    # Checked even when no derivatives are estimated: a bad window is a mistake either way.
    if (isinstance(savgol_window, bool) or not isinstance(savgol_window, int | np.integer)
            or savgol_window % 2 == 0 or savgol_window <= savgol_order
            or (estimate_derivatives and savgol_window > n_samples)):
        raise ParameterError(
            "savgol_window",
            f"must be an odd integer > order {savgol_order}"
            + (f" and <= samples ({n_samples})" if estimate_derivatives else "")
            + f"; got {savgol_window!r}",
        )
    lo, hi = segment_duration
    if not (0 < lo <= hi) or not np.isfinite(hi):
        raise ParameterError("segment_duration", f"need 0 < shortest <= longest, got {segment_duration}")
    if np.isfinite(rate) and rate > 0 and rate * lo < MIN_SEGMENT_SAMPLES:
        raise ParameterError(
            "rate", f"{rate:g} Hz samples the shortest movement ({lo:g} s) {rate * lo:.2g} times; "
            f"tracking needs at least {MIN_SEGMENT_SAMPLES} (a rate >= {MIN_SEGMENT_SAMPLES / lo:g} Hz, or "
            "longer movements)"
        )
    rng = np.random.default_rng(seed)
    spec, declared = rig(
        model, rate=rate, integrator=integrator, viscous=viscous, coulomb=coulomb, gravity=gravity,
        contact=contact,
    )
    mj_model = compile_spec(spec, _model_label(model))
    n = mj_model.njnt
    _check_memory(mj_model, int(n_samples))
    position = declared["position"]
    ws = check_workspace(mj_model, default_workspace(mj_model, position) if workspace is None else workspace,
                         position)
    q_ref, dq_ref, _ = point_to_point_reference(
        n_samples, rate, ws, rng, segment_duration, max_velocity=np.abs(declared["velocity"]).min(axis=1),
        max_torque=np.abs(declared["torque"]).min(axis=1),
        torque=lambda q, dq, ddq: inverse_dynamics(mj_model, q, dq, ddq),
    )
    if kp is None or kd is None:
        probe = q_ref[np.linspace(0, n_samples - 1, min(n_samples, 16)).astype(int)]
        kp0, kd0 = default_gains(mj_model, q_ref[0], configurations=probe)
        kp = kp0 if kp is None else kp
        kd = kd0 if kd is None else kd
    set_gains(mj_model, _per_joint("kp", kp, n, strict=True), _per_joint("kd", kd, n))

    rec = record(mj_model, q_ref, dq_ref)
    q, dq, ddq, u = noise.apply(rec.q, rec.dq, rec.ddq, rec.u, rng)
    if estimate_derivatives:
        dt = 1.0 / rate
        dq = savgol_filter(q, savgol_window, savgol_order, deriv=1, delta=dt, axis=0)
        ddq = savgol_filter(q, savgol_window, savgol_order, deriv=2, delta=dt, axis=0)
    meta = {
        "source": "simulation",
        "model": _model_label(model),
        "integrator": integrator,
        "seed": seed if isinstance(seed, int) else None,
        "contact": "enabled" if contact else "disabled",
        "constraints": "dropped" if constraints == "drop" else "kept",
        "simulated_samples": int(n_samples),
        "constraint_samples": int(rec.constrained.sum()),
        "dropped_samples": int(rec.constrained.sum()) if constraints == "drop" else 0,
        "constraint_contaminated": bool(constraints == "keep" and rec.constrained.any()),
        "torque_saturated_samples": int(rec.saturated.sum()),
        "viscous_added": _per_joint("viscous", viscous, n).tolist(),
        "coulomb_added": _per_joint("coulomb", coulomb, n).tolist(),
    }
    keep = ~rec.constrained if constraints == "drop" else np.ones(n_samples, bool)
    force = constraint_forces(mj_model, rec) if constraints == "keep" else None
    if keep.sum() < 2:
        raise SimulationError(
            f"{_model_label(model)}: {int(rec.constrained.sum())} of {n_samples} samples have an active "
            "joint-limit, equality or contact constraint, leaving fewer than 2; the torques of those "
            "samples are not rigid-body dynamics (remove the constraint from the model, or keep them "
            "with constraints='keep' / --keep-constrained, flagged in the metadata)"
        )
    ds = as_dataset(mj_model, q[keep], dq[keep], ddq[keep], u[keep], metadata=meta)
    return ds if force is None else ds.replace(constraint_force=force)


def constraint_forces(model: mujoco.MjModel, rec: Recording) -> np.ndarray:
    """Generalised constraint force ``M (ddq - ddq_free)`` per sample (zero where none acts).

    ``u + force`` is what the rigid-body model explains: the joint-limit, equality
    and contact forces of the constrained samples, frictionloss excluded.
    """
    force = np.zeros_like(rec.u)
    data = mujoco.MjData(model)
    out = np.empty(model.nv)
    for i in np.flatnonzero(rec.constrained):  # only constrained samples, an opt-in path
        data.qpos[:] = rec.q[i]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_crb(model, data)
        mujoco.mj_mulM(model, data, out, rec.ddq[i] - rec.ddq_free[i])
        force[i] = out
    return force


def _physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def _check_memory(model: mujoco.MjModel, n_samples: int) -> None:
    """Refuse, before allocating, a run whose arrays would not fit in this machine's memory."""
    state = mujoco.mj_stateSize(model, _FULL)
    # states, pre-step states and two one-step rollouts, controls, sensors, 8 channel arrays
    per_sample = 8 * (4 * state + 2 * model.nu + model.nsensordata + 8 * model.njnt)
    need = per_sample * n_samples
    total = _physical_memory()
    if total is not None and need > 0.8 * total:
        raise ParameterError(
            "samples", f"{n_samples} samples need about {need / 2**30:.1f} GiB, more than 80% of this "
            f"machine's {total / 2**30:.1f} GiB; simulate fewer (or in several runs with other seeds)"
        )


def _model_label(model: ModelLike) -> str:
    if isinstance(model, mujoco.MjSpec):
        return model.modelname or "<spec>"
    return str(model)


def as_dataset(model: mujoco.MjModel, q, dq, ddq, u, metadata=None) -> TorqueDataset:
    """A :class:`TorqueDataset` with the model's joint names, units and sample rate."""
    n = model.njnt
    names = tuple(model.joint(j).name or f"q{j + 1}" for j in range(n))
    units = tuple("m" if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE else "rad"
                  for j in range(n))
    rate = 1.0 / model.opt.timestep
    return TorqueDataset(q, dq, ddq, u, rate=float(rate), joint_names=names, units=units,
                         metadata=metadata or {}, source="<simulation>")


def _one_step_qacc(model: mujoco.MjModel, pre: np.ndarray, ctrl: np.ndarray, disable: int = 0):
    """``qacc`` of ``mj_forward`` at every state, natively and in parallel.

    One explicit Euler step (implicit damping off) from each state gives
    ``dq + dt * qacc`` exactly; ``disable`` adds disable flags (e.g. constraints).
    """
    n = model.njnt
    euler = copy.copy(model)
    euler.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    euler.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP) | disable
    threads = _threads()
    one_step, _ = mujoco.rollout.rollout(
        euler, [mujoco.MjData(euler) for _ in range(threads)], pre, ctrl[:, None, :],
        chunk_size=max(1, min(1000, len(pre) // threads)),
    )
    qvel_at = _state_offset(model, mujoco.mjtState.mjSTATE_QVEL)
    return (one_step[:, 0, qvel_at:qvel_at + n] - pre[:, qvel_at:qvel_at + n]) / model.opt.timestep


def _check_divergence(model, q_ref, dq_ref, q, dq, ddq, u, messages) -> None:
    """Refuse a run that exploded: MuJoCo warnings, non-finite values, states far off the reference."""
    rate = 1.0 / model.opt.timestep
    hint = (f"the PD tracking is unstable for this model at {rate:g} Hz (try a higher rate, or "
            "lower gains)")
    if messages:
        raise SimulationError(f"simulation diverged: MuJoCo warns: {messages[0].strip()}; {hint}")
    for name, arr in (("q", q), ("dq", dq), ("ddq", ddq), ("u", u)):
        if not np.all(np.isfinite(arr)):
            first = int(np.argmax(~np.all(np.isfinite(arr), axis=1)))
            raise SimulationError(f"simulation diverged: non-finite {name} at sample {first}; {hint}")
    span = np.ptp(q_ref, axis=0) + 1.0
    bounds = (("position", q - q_ref, 10.0 * span),
              ("velocity", dq - dq_ref, 100.0 * (np.max(np.abs(dq_ref), axis=0) + span)))
    for what, err, bound in bounds:
        over = np.abs(err) > bound
        if over.any():
            i, j = np.argwhere(over)[0]
            joint = model.joint(int(j)).name or f"q{j + 1}"
            raise SimulationError(
                f"simulation diverged: joint {joint} {what} is {abs(err[i, j]):.3g} from its reference "
                f"at sample {i} (bound {bound[j]:.3g}); {hint}"
            )


def _near_joint_limits(model: mujoco.MjModel, q: np.ndarray) -> np.ndarray:
    """Samples in which some limited joint is within its ``margin`` of a range end
    (where MuJoCo adds a limit constraint row)."""
    limited = model.jnt_limited.astype(bool)
    if not limited.any():
        return np.zeros(len(q), bool)
    lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]
    dist = np.minimum(q - lo, hi - q)
    return np.any(limited & (dist < model.jnt_margin + 1e-9), axis=1)


def _other_constraints_possible(model: mujoco.MjModel) -> bool:
    """Whether an equality, a tendon limit or a contact could act in this rig."""
    contact = not (model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONTACT)) and model.ngeom > 1
    tendon = model.ntendon > 0 and bool(np.any(model.tendon_limited))
    return bool(contact or model.neq > 0 or tendon)


def record(
    model: mujoco.MjModel, q_ref: np.ndarray, dq_ref: np.ndarray, *, start_moving: bool = False
) -> Recording:
    """Track a reference with a rig of :func:`tracking_spec` (gains already set); all samples.

    The robot starts at ``q_ref[0]``, at rest or (``start_moving``) with velocity
    ``dq_ref[0]``; one sample per physics step. Each sample is classified:
    ``constrained`` when joint limits, equality constraints or contacts change
    its acceleration (compared with the same state with those constraints off),
    ``saturated`` when an actuator force sits at the joint's force limit.

    Raises
    ------
    SimulationError
        When the physics diverges (MuJoCo warnings, non-finite values, or states
        ten spans or a hundred peak velocities away from the reference).
    """
    n = model.njnt
    rate = 1.0 / model.opt.timestep
    data = mujoco.MjData(model)
    data.qpos[:] = q_ref[0]
    if start_moving:
        data.qvel[:] = dq_ref[0]
    mujoco.mj_forward(model, data)
    x0 = np.empty(mujoco.mj_stateSize(model, _FULL))
    mujoco.mj_getState(model, data, x0, _FULL)
    ctrl = np.ascontiguousarray(np.concatenate([q_ref, dq_ref], axis=1))
    with captured_warnings() as messages:
        states, u = _rollout_in_chunks(model, data, x0, ctrl)
        pre = np.vstack([x0[None], states[:-1]])  # the state each sample's force acted on
        qpos_at = _state_offset(model, mujoco.mjtState.mjSTATE_QPOS)
        qvel_at = _state_offset(model, mujoco.mjtState.mjSTATE_QVEL)
        q = pre[:, qpos_at:qpos_at + n].copy()
        dq = pre[:, qvel_at:qvel_at + n].copy()
        if model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER:
            # Explicit Euler (implicit damping off, see tracking_spec): dq_next = dq + dt qacc.
            ddq = (states[:, qvel_at:qvel_at + n] - dq) * rate
        else:
            ddq = _one_step_qacc(model, pre, ctrl)
    _check_divergence(model, q_ref, dq_ref, q, dq, ddq, u, messages)
    if _other_constraints_possible(model) or _near_joint_limits(model, q).any():
        with captured_warnings():
            ddq_free = _one_step_qacc(model, pre, ctrl, _CONSTRAINT_BITS)
        constrained = np.any(np.abs(ddq - ddq_free) > CONSTRAINT_TOL * (1.0 + np.abs(ddq)), axis=1)
    else:  # no constraint row can exist in any sample: nothing to compare
        ddq_free, constrained = ddq, np.zeros(len(q), bool)
    limited = model.jnt_actfrclimited.astype(bool)
    lo, hi = model.jnt_actfrcrange[:, 0], model.jnt_actfrcrange[:, 1]
    tol = 1e-9 * (1.0 + np.abs(model.jnt_actfrcrange).max(axis=1))
    saturated = np.any(limited & ((u <= lo + tol) | (u >= hi - tol)), axis=1)
    return Recording(q, dq, ddq, u, constrained, saturated, ddq_free)

