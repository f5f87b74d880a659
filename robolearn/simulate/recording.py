"""Recording a tracking run: one native rollout, the accelerations, constrained and saturated samples."""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass

import mujoco
import mujoco.rollout
import numpy as np

from robolearn.dataset import TorqueDataset
from robolearn.errors import SimulationError
from robolearn.mjwarn import captured_warnings
from robolearn.progress import bar

#: The state a run starts from and records: MuJoCo's full physics state.
FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


def _threads() -> int:
    return max(1, min(4, os.cpu_count() or 1))


def state_offset(model: mujoco.MjModel, bit: mujoco.mjtState) -> int:
    """Offset of one state component inside a FULLPHYSICS state vector."""
    below = int(FULL) & (int(bit) - 1)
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


#: Constraints whose forces the rigid-body model does not explain: joint limits,
#: equality constraints and contacts (frictionloss, also a MuJoCo constraint, is the
#: joint's declared Coulomb friction and stays).
_CONSTRAINT_BITS = (int(mujoco.mjtDisableBit.mjDSBL_LIMIT) | int(mujoco.mjtDisableBit.mjDSBL_EQUALITY)
                    | int(mujoco.mjtDisableBit.mjDSBL_CONTACT))
#: A sample counts as constrained when the constraints change its acceleration by more
#: than this, relative to 1 + |ddq| (bit-identical without any active constraint).
CONSTRAINT_TOL = 1e-10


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
    qvel_at = state_offset(model, mujoco.mjtState.mjSTATE_QVEL)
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
    x0 = np.empty(mujoco.mj_stateSize(model, FULL))
    mujoco.mj_getState(model, data, x0, FULL)
    ctrl = np.ascontiguousarray(np.concatenate([q_ref, dq_ref], axis=1))
    with captured_warnings() as messages:
        states, u = _rollout_in_chunks(model, data, x0, ctrl)
        pre = np.vstack([x0[None], states[:-1]])  # the state each sample's force acted on
        qpos_at = state_offset(model, mujoco.mjtState.mjSTATE_QPOS)
        qvel_at = state_offset(model, mujoco.mjtState.mjSTATE_QVEL)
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

