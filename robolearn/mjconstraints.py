"""MuJoCo's constraint forces at given states, row by row: dry friction and the rest.

MuJoCo models a joint's ``frictionloss`` as a soft constraint: one row of type
``mjCNSTR_FRICTION_DOF`` per DoF, whose force the solver bounds by ``frictionloss``.
While the joint slides the row is saturated (state ``LINEARNEG`` / ``LINEARPOS``) and
its force is ``-frictionloss`` times the direction of motion; near zero velocity, or
when a large acceleration turns the solver's constraint velocity against the joint
velocity, it is not (state ``QUADRATIC``, a force below ``frictionloss``, or a
saturated force along the motion). Only a DoF whose row is saturated *against* its
velocity obeys the Coulomb model ``-Fc sign(dq)`` of the identification regressor
exactly. :func:`constraint_forces` evaluates each state with ``mj_forward`` and splits
``qfrc_constraint`` into that dry friction, the equality constraints (couplings such as
a gripper's finger equality) and everything else (joint and tendon limits, contacts,
tendon friction), and says which DoFs slide.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["SATURATION_TOL", "ConstraintForces", "constraint_forces", "friction_rows"]

_FRICTION_DOF = int(mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF)
_EQUALITY = int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)
_SATURATED = (int(mujoco.mjtConstraintState.mjCNSTRSTATE_LINEARNEG),
              int(mujoco.mjtConstraintState.mjCNSTRSTATE_LINEARPOS))
#: A saturated friction row's force is ``frictionloss`` to this relative precision.
SATURATION_TOL = 1e-9


@dataclass(frozen=True)
class ConstraintForces:
    """Per-sample constraint forces (generalised, shape (N, nv)) of :func:`constraint_forces`.

    Attributes
    ----------
    qacc : ndarray
        The acceleration the state's forces produce, ``qacc_smooth + M^-1
        qfrc_constraint`` of ``mj_forward``: MuJoCo's ``qacc`` (which does not depend on
        the integrator) to within the constraint solver's tolerance, and consistent
        with the reported constraint forces to round-off.
    friction : ndarray
        Force of the DoF friction rows (zero where a DoF has no ``frictionloss``).
    equality : ndarray
        Force of the equality rows (``J^T f`` over rows of type ``mjCNSTR_EQUALITY``).
    other : ndarray
        ``qfrc_constraint - friction - equality``: limits, contacts, tendon friction.
    sliding : ndarray of bool
        ``friction == -frictionloss * sign(qvel)`` exactly (the row saturated against
        the velocity); True for DoFs without a friction row.
    """

    qacc: np.ndarray
    friction: np.ndarray
    equality: np.ndarray
    other: np.ndarray
    sliding: np.ndarray

    @property
    def sticking(self) -> np.ndarray:
        """Samples (N,) in which some DoF's dry friction is not ``-Fc sign(dq)``."""
        return ~np.all(self.sliding, axis=1)


def friction_rows(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """Dry-friction force per DoF and whether it slides, from ``data`` after ``mj_forward``.

    Returns ``(force, sliding)``, each shape (nv,); see :class:`ConstraintForces`.
    """
    force = np.zeros(model.nv)
    sliding = np.ones(model.nv, bool)
    n = data.nefc
    if n == 0:
        return force, sliding
    rows = np.flatnonzero(np.asarray(data.efc_type[:n]) == _FRICTION_DOF)
    for i in rows:
        dof = int(data.efc_id[i])
        f, limit = float(data.efc_force[i]), float(data.efc_frictionloss[i])
        v = float(data.qvel[dof])
        force[dof] = f
        saturated = (int(data.efc_state[i]) in _SATURATED
                     and abs(abs(f) - limit) <= SATURATION_TOL * max(limit, 1.0))
        sliding[dof] = saturated and v != 0.0 and np.sign(f) == -np.sign(v)
    return force, sliding


def constraint_forces(model: mujoco.MjModel, states: np.ndarray, ctrl: np.ndarray | None = None,
                      spec: int = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)) -> ConstraintForces:
    """Evaluate each state (rows of ``states``, layout ``spec``) with ``mj_forward``.

    ``ctrl`` (N, nu) sets the controls of each sample (default: those in the state, or
    zero). Returns the accelerations and the split constraint forces.
    """
    states = np.atleast_2d(np.asarray(states, dtype=float))
    N, nv = states.shape[0], model.nv
    data = mujoco.MjData(model)
    qacc = np.empty((N, nv))
    friction = np.zeros((N, nv))
    equality = np.zeros((N, nv))
    other = np.empty((N, nv))
    sliding = np.ones((N, nv), bool)
    step = np.empty((1, nv))
    for k in range(N):
        mujoco.mj_setState(model, data, states[k], spec)
        if ctrl is not None:
            data.ctrl[:] = ctrl[k]
        mujoco.mj_forward(model, data)
        mujoco.mj_solveM(model, data, step, data.qfrc_constraint.reshape(1, -1))
        qacc[k] = data.qacc_smooth + step[0]
        friction[k], sliding[k] = friction_rows(model, data)
        equality[k] = _equality_force(model, data)
        other[k] = data.qfrc_constraint - friction[k] - equality[k]
    return ConstraintForces(qacc, friction, equality, other, sliding)


def _equality_force(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """``J^T f`` of the equality rows of ``data`` (zero without any)."""
    n = data.nefc
    rows = np.flatnonzero(np.asarray(data.efc_type[:n]) == _EQUALITY) if n else np.zeros(0, int)
    if not len(rows):
        return np.zeros(model.nv)
    J = np.zeros((n, model.nv))
    if mujoco.mj_isSparse(model):
        mujoco.mju_sparse2dense(J, data.efc_J, data.efc_J_rownnz, data.efc_J_rowadr, data.efc_J_colind)
    else:
        J[:] = np.asarray(data.efc_J).reshape(-1, model.nv)[:n]
    return J[rows].T @ np.asarray(data.efc_force[:n])[rows]
