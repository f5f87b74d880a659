"""Recording a tracking run: one native rollout, the accelerations, constrained and saturated samples."""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import mujoco.rollout
import numpy as np

from robolearn import validate
from robolearn.dataset import TorqueDataset
from robolearn.errors import ParameterError, SimulationError
from robolearn.mjwarn import captured_warnings
from robolearn.progress import bar
from robolearn.simulate.config import joint_samples, takes_model

if TYPE_CHECKING:
    from robolearn.mjconstraints import ConstraintForces

__all__ = [
    "CONSTRAINT_TOL", "FULL", "Recording", "as_dataset", "constraint_forces", "record",
    "state_offset",
]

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


#: A constraint acts in a sample when its generalised force exceeds this, relative to
#: 1 + the largest actuator force of the run (an inactive row's force is exactly zero).
CONSTRAINT_TOL = 1e-10


@dataclass(frozen=True)
class Recording:
    """Samples of one tracking run, before any is dropped.

    Attributes
    ----------
    q, dq, ddq, u : ndarray, shape (N, n)
        Pre-step states, the accelerations the applied forces produced (``qacc`` of
        ``mj_forward`` there, whatever the integrator), the forces.
    constrained : ndarray of bool, shape (N,)
        Samples in which a joint limit, a contact, or an equality constraint that does
        not act in every sample acts.
    saturated : ndarray of bool, shape (N,)
        Samples in which a joint's actuator force sits at the file's force limit.
    sticking : ndarray of bool, shape (N,)
        Samples in which some joint's dry friction is not ``-frictionloss sign(dq)``
        (sticking, or in transition; :mod:`robolearn.mjconstraints`).
    coupling : ndarray, shape (N, n)
        Generalised force of the equality constraints when they act in every sample (a
        coupling such as a gripper's finger equality, part of the mechanism); zero else.
    constraint : ndarray, shape (N, n)
        Generalised force of the other constraints (limits, contacts, intermittent
        equalities); zero where none acts.
    friction : ndarray, shape (N, n)
        The joints' dry-friction force.
    """

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    u: np.ndarray
    constrained: np.ndarray
    saturated: np.ndarray
    sticking: np.ndarray
    coupling: np.ndarray
    constraint: np.ndarray
    friction: np.ndarray

    @property
    def coupled(self) -> bool:
        """Whether an equality coupling acts in every sample."""
        return bool(np.any(self.coupling != 0))


@takes_model
def constraint_forces(model: mujoco.MjModel, rec: Recording) -> np.ndarray:
    """The recorded constraint force of ``rec`` (limits, contacts, intermittent equalities).

    ``u + force`` (with the coupling, see :class:`Recording`) is what the rigid-body
    model explains in the constrained samples; dry friction is not part of it.
    """
    return validate.instance("rec", rec, Recording).constraint.copy()


@takes_model
def as_dataset(model: mujoco.MjModel, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, u: np.ndarray,
               metadata: dict | None = None,
               rate: float | None = None) -> TorqueDataset:
    """A :class:`TorqueDataset` with the model's joint names, units and the sample ``rate``
    (default: one sample per physics step)."""
    n = model.njnt
    if metadata is not None:
        validate.instance("metadata", metadata, dict)
    names = tuple(model.joint(j).name or f"q{j + 1}" for j in range(n))
    units = tuple("m" if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE else "rad"
                  for j in range(n))
    rate = 1.0 / model.opt.timestep if rate is None else validate.positive("rate", rate)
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
    step = model.opt.timestep
    hint = (f"the PD tracking is unstable for this model with a {step:g} s physics step (try "
            "lower gains, or an implicit integrator)")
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
    """Whether an equality, a tendon limit, a contact or dry friction could act in this rig."""
    contact = not (model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONTACT)) and model.ngeom > 1
    tendon = model.ntendon > 0 and bool(np.any(model.tendon_limited))
    friction = bool(np.any(model.dof_frictionloss > 0)) or bool(np.any(model.tendon_frictionloss > 0))
    return bool(contact or model.neq > 0 or tendon or friction)


def _on_subset(forces, index: np.ndarray, n_samples: int, qacc: np.ndarray):
    """``forces`` of the samples ``index`` spread over all ``n_samples`` (no constraint elsewhere,
    the accelerations ``qacc`` there)."""
    from robolearn.mjconstraints import ConstraintForces

    def spread(x, fill):
        out = np.full((n_samples, x.shape[1]), fill, dtype=x.dtype)
        out[index] = x
        return out

    full_qacc = qacc.copy()
    full_qacc[index] = forces.qacc
    return ConstraintForces(full_qacc, spread(forces.friction, 0.0), spread(forces.equality, 0.0),
                            spread(forces.other, 0.0), spread(forces.sliding, True))


@takes_model
def record(
    model: mujoco.MjModel, q_ref: np.ndarray, dq_ref: np.ndarray, *, start_moving: bool = False,
    rate: float | None = None,
) -> Recording:
    """Track a reference with a rig of :func:`tracking_spec` (gains already set); all samples.

    The robot starts at ``q_ref[0]``, at rest or (``start_moving``) with velocity
    ``dq_ref[0]``. The reference has one entry per physics step; one sample is taken
    every ``1 / rate`` (default: every physics step; :func:`steps_per_sample`): the
    state at its start, the actuator force there and the
    acceleration ``qacc`` of ``mj_forward`` there - what inverse dynamics at that state
    explains, whatever the integrator does with it afterwards. Where a constraint row
    can exist, each sample is evaluated row by row
    (:func:`robolearn.mjconstraints.constraint_forces`) and classified (see
    :class:`Recording`); ``saturated`` when an actuator force sits at the joint's
    force limit.

    Raises
    ------
    SimulationError
        When the physics diverges (MuJoCo warnings, non-finite values, or states
        ten spans or a hundred peak velocities away from the reference).
    """
    from robolearn.mjconstraints import constraint_forces as rows
    from robolearn.simulate.rig import rig_controls, steps_per_sample

    n = model.njnt
    q_ref = joint_samples("q_ref", q_ref, model.nq)
    dq_ref = joint_samples("dq_ref", dq_ref, model.nv)
    steps = steps_per_sample.__wrapped__(model, rate)  # the model is checked (takes_model)
    if len(q_ref) % steps:
        raise ParameterError("q_ref", f"the reference has {len(q_ref)} steps, not a multiple of "
                             f"{steps} per sample")
    data = mujoco.MjData(model)
    data.qpos[:] = q_ref[0]
    if start_moving:
        data.qvel[:] = dq_ref[0]
    mujoco.mj_forward(model, data)
    x0 = np.empty(mujoco.mj_stateSize(model, FULL))
    mujoco.mj_getState(model, data, x0, FULL)
    held = rig_controls.__wrapped__(model, q_ref, dq_ref)  # one control per physics step
    ctrl = held[::steps]
    with captured_warnings() as messages:
        states, sensors = _rollout_in_chunks(model, data, x0, held)
        pre = np.vstack([x0[None], states[steps - 1:-1:steps]])  # the state each sample starts at
        u = sensors[::steps].copy()  # force-stage sensors belong to the step's initial state
        qpos_at = state_offset(model, mujoco.mjtState.mjSTATE_QPOS)
        qvel_at = state_offset(model, mujoco.mjtState.mjSTATE_QVEL)
        q = pre[:, qpos_at:qpos_at + n].copy()
        dq = pre[:, qvel_at:qvel_at + n].copy()
        forces: ConstraintForces | None
        if _other_constraints_possible(model):  # a row may exist in any sample
            forces = rows(model, pre, ctrl, spec=int(FULL))
            ddq = forces.qacc.copy()
        else:  # only joint limits: rows exist only near a range end; evaluate those samples alone
            ddq = _one_step_qacc(model, pre, ctrl)
            near = np.flatnonzero(_near_joint_limits(model, q))
            forces = _on_subset(rows(model, pre[near], ctrl[near], spec=int(FULL)), near, len(q),
                                ddq) if near.size else None
            if forces is not None:
                ddq = forces.qacc.copy()
    q_ref, dq_ref = q_ref[::steps], dq_ref[::steps]
    _check_divergence(model, q_ref, dq_ref, q, dq, ddq, u, messages)
    zero = np.zeros_like(u)
    if forces is None:  # no constraint row can exist in any sample
        none = np.zeros(len(q), bool)
        constrained, sticking, coupling, constraint, friction = none, none, zero, zero, zero
    else:
        tol = CONSTRAINT_TOL * (1.0 + np.abs(u).max())
        acts = np.any(np.abs(forces.equality) > tol, axis=1)
        coupled = model.neq > 0 and bool(acts.all())
        constrained = np.any(np.abs(forces.other) > tol, axis=1) | (acts & (not coupled))
        coupling = forces.equality if coupled else zero
        constraint = forces.other + (zero if coupled else forces.equality)
        sticking, friction = forces.sticking, forces.friction
    limited = model.jnt_actfrclimited.astype(bool)
    lo, hi = model.jnt_actfrcrange[:, 0], model.jnt_actfrcrange[:, 1]
    tol = 1e-9 * (1.0 + np.abs(model.jnt_actfrcrange).max(axis=1))
    saturated = np.any(limited & ((u <= lo + tol) | (u >= hi - tol)), axis=1)
    return Recording(q, dq, ddq, u, constrained, saturated, sticking, coupling, constraint, friction)
