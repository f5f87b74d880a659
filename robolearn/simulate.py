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
"""

from __future__ import annotations

import copy
import os
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import mujoco.rollout
import numpy as np
from scipy.signal import savgol_filter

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
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ParameterError(f"noise {name}", f"must be a finite number >= 0, got {value}")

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
    seg = np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, n_seg - 1)
    duration = (bounds[seg + 1] - bounds[seg])[:, None]
    s = ((t - bounds[seg]) / duration[:, 0])[:, None]
    p, dp, ddp = min_jerk(s)
    delta = targets[seg + 1] - targets[seg]
    return targets[seg] + delta * p, delta * dp / duration, delta * ddp / duration**2


WORKSPACE_NUMERIC = "workspace"


def default_workspace(model: mujoco.MjModel) -> np.ndarray:
    """The model's own target box, else the central 60% of each limited joint's range.

    A model declares its box as ``<custom><numeric name="workspace" data="lo1 hi1
    lo2 hi2 ..."/></custom>``; unlimited joints without one get ``[-1, 1]``.
    """
    for i in range(model.nnumeric):
        if model.numeric(i).name == WORKSPACE_NUMERIC:
            data = np.asarray(model.numeric(i).data, dtype=float)
            if data.size == 2 * model.njnt:
                return data.reshape(model.njnt, 2).copy()
    ws = np.tile([-1.0, 1.0], (model.njnt, 1))
    for j in range(model.njnt):
        if model.jnt_limited[j]:
            lo, hi = model.jnt_range[j]
            mid, half = 0.5 * (lo + hi), 0.3 * (hi - lo)
            ws[j] = [mid - half, mid + half]
    return ws


def tracking_spec(
    model: ModelLike,
    *,
    rate: float = 500.0,
    integrator: str = "RK4",
    viscous=0.0,
    coulomb=0.0,
    gravity: float | None = None,
) -> mujoco.MjSpec:
    """A copy of ``model`` rigged for PD tracking with gravity compensation.

    Existing actuators and sensors are replaced, free bodies are removed (see
    :func:`robolearn.mjcf.strip_free_bodies`), the time step becomes
    ``1 / rate``; ``viscous`` and ``coulomb`` set joint damping and
    frictionloss. Actuator gains are set later (:func:`simulate`), per model.
    """
    if integrator not in _INTEGRATORS:
        raise ParameterError("integrator", f"unknown {integrator!r} (choose {sorted(_INTEGRATORS)})")
    if not np.isfinite(rate) or rate <= 0:
        raise ParameterError("rate", f"must be a positive number of Hz, got {rate}")
    spec = load_spec(model)
    strip_free_bodies(spec)
    joints = chain_joints(spec)
    n = len(joints)
    viscous = _per_joint("viscous", viscous, n)
    coulomb = _per_joint("coulomb", coulomb, n)
    for item in list(spec.actuators) + list(spec.sensors):
        spec.delete(item)
    spec.option.timestep = 1.0 / rate
    spec.option.integrator = _INTEGRATORS[integrator]
    if integrator == "Euler":
        # Damping is integrated explicitly, so that (dq_next - dq) / dt is exactly qacc.
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
    if gravity is not None:
        spec.option.gravity = [0.0, 0.0, -float(gravity)]
    for body in spec.bodies[1:]:
        body.gravcomp = 1.0
    for j, joint in enumerate(joints):
        joint.actgravcomp = True
        joint.damping = [viscous[j], 0.0, 0.0]  # linear term only (no polynomial terms)
        joint.frictionloss = coulomb[j]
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
    return spec


def set_gains(model: mujoco.MjModel, kp: np.ndarray, kd: np.ndarray) -> None:
    """Write PD gains into the position/velocity actuators made by :func:`tracking_spec`."""
    n = model.njnt
    model.actuator_gainprm[:n, 0] = kp
    model.actuator_biasprm[:n, 1] = -kp
    model.actuator_gainprm[n:, 0] = kd
    model.actuator_biasprm[n:, 2] = -kd


def default_gains(model: mujoco.MjModel, q0: np.ndarray, bandwidth_hz: float = 4.0):
    """Critically damped gains for a closed-loop bandwidth, from the mass matrix at ``q0``."""
    data = mujoco.MjData(model)
    data.qpos[:] = q0
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    inertia = np.maximum(np.diag(full) + model.dof_armature, 1e-6)
    omega = 2 * np.pi * bandwidth_hz
    return inertia * omega**2, 2.0 * inertia * omega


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
) -> TorqueDataset:
    """Generate a torque data set by tracking random point-to-point movements.

    Parameters
    ----------
    model
        Shipped model name (``"spinbot"``), MJCF path, or :class:`mujoco.MjSpec`.
    n_samples
        Number of samples (one per control period).
    rate
        Control and sample rate in Hz (the physics time step is ``1 / rate``).
    seed
        Seed or generator for the targets, segment durations and noise.
    workspace
        Per-joint ``[low, high]`` target bounds, shape (n, 2); default
        :func:`default_workspace`.
    kp, kd
        PD gains per joint (scalars broadcast); default :func:`default_gains`.
    noise
        Measurement noise added to the recorded channels (not to the physics).
    viscous, coulomb
        Joint friction: viscous damping coefficient and Coulomb friction force
        (MuJoCo ``damping`` and ``frictionloss``), per joint or scalar.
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

    Returns
    -------
    TorqueDataset
        With ``rate`` set and the model's joint names.

    Raises
    ------
    ParameterError
        On invalid arguments.
    SimulationError
        If the physics produces non-finite values.
    """
    if isinstance(n_samples, bool) or not isinstance(n_samples, int | np.integer) or n_samples < 2:
        raise ParameterError("samples", f"must be an integer >= 2, got {n_samples!r}")
    noise = noise or Noise()
    if estimate_derivatives:
        if savgol_window % 2 == 0 or savgol_window <= savgol_order or savgol_window > n_samples:
            raise ParameterError(
                "savgol_window",
                f"must be odd, > order {savgol_order} and <= samples ({n_samples}); "
                f"got {savgol_window}",
            )
    lo, hi = segment_duration
    if not (0 < lo <= hi) or not np.isfinite(hi):
        raise ParameterError("segment_duration", f"need 0 < shortest <= longest, got {segment_duration}")
    rng = np.random.default_rng(seed)
    spec = tracking_spec(
        model, rate=rate, integrator=integrator, viscous=viscous, coulomb=coulomb, gravity=gravity
    )
    mj_model = compile_spec(spec)
    n = mj_model.njnt
    ws = default_workspace(mj_model) if workspace is None else np.asarray(workspace, dtype=float)
    if ws.shape != (n, 2) or not np.all(np.isfinite(ws)) or np.any(ws[:, 0] > ws[:, 1]):
        raise ParameterError("workspace", f"must be {n} finite [low, high] pairs, got {ws.tolist()}")
    q_ref, dq_ref, _ = point_to_point_reference(n_samples, rate, ws, rng, segment_duration)
    if kp is None or kd is None:
        kp0, kd0 = default_gains(mj_model, q_ref[0])
        kp = kp0 if kp is None else kp
        kd = kd0 if kd is None else kd
    set_gains(mj_model, _per_joint("kp", kp, n, strict=True), _per_joint("kd", kd, n))

    q, dq, ddq, u = track(mj_model, q_ref, dq_ref)
    q, dq, ddq, u = noise.apply(q, dq, ddq, u, rng)
    if estimate_derivatives:
        dt = 1.0 / rate
        dq = savgol_filter(q, savgol_window, savgol_order, deriv=1, delta=dt, axis=0)
        ddq = savgol_filter(q, savgol_window, savgol_order, deriv=2, delta=dt, axis=0)

    return as_dataset(mj_model, q, dq, ddq, u)


def as_dataset(model: mujoco.MjModel, q, dq, ddq, u) -> TorqueDataset:
    """A :class:`TorqueDataset` with the model's joint names, units and sample rate."""
    n = model.njnt
    names = tuple(model.joint(j).name or f"q{j + 1}" for j in range(n))
    units = tuple("m" if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE else "rad"
                  for j in range(n))
    rate = 1.0 / model.opt.timestep
    return TorqueDataset(q, dq, ddq, u, rate=float(rate), joint_names=names, units=units)


def track(
    model: mujoco.MjModel, q_ref: np.ndarray, dq_ref: np.ndarray, *, start_moving: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Track a reference with a rig of :func:`tracking_spec` (gains already set).

    The robot starts at ``q_ref[0]``, at rest or (``start_moving``) with velocity
    ``dq_ref[0]``; one sample per physics step. Returns ``q, dq, ddq, u``, each
    (N, n): the pre-step states, the accelerations the applied forces produced
    and those forces. MuJoCo's warnings are collected and reported in the
    :class:`SimulationError` raised when the physics diverges.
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
            # qacc at every pre-step state, natively and in parallel: one explicit Euler
            # step from each state gives dq + dt * qacc exactly.
            euler = copy.copy(model)
            euler.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
            euler.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
            threads = _threads()
            one_step, _ = mujoco.rollout.rollout(
                euler, [mujoco.MjData(euler) for _ in range(threads)], pre, ctrl[:, None, :],
                chunk_size=max(1, min(1000, len(pre) // threads)),
            )
            ddq = (one_step[:, 0, qvel_at:qvel_at + n] - dq) * rate
    for name, arr in (("q", q), ("dq", dq), ("ddq", ddq), ("u", u)):
        if not np.all(np.isfinite(arr)):
            first = int(np.argmax(~np.all(np.isfinite(arr), axis=1)))
            detail = f" (MuJoCo: {messages[0]})" if messages else ""
            raise SimulationError(f"simulation diverged: non-finite {name} at sample {first}{detail}")
    return q, dq, ddq, u
