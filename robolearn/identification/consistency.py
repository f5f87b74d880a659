"""The semidefinite-programming plumbing of physical consistency (cvxpy, imported where used).

Every body's 4 x 4 pseudo-inertia matrix positive semidefinite (Wensing, Kim & Slotine
2017: ``m >= 0``, ``I`` PSD and the triangle inequalities of the principal moments),
friction and armature non-negative: :func:`consistent_variables` builds the standard
parameters as a cvxpy expression of such variables; :func:`solve` runs a problem with an
explicitly named solver. :class:`~robolearn.identification.physical.PhysicalLS` fits with
them and :mod:`~robolearn.identification.plausibility` decides verdicts with them.
"""

from __future__ import annotations

import numpy as np

from robolearn.errors import RobolearnError
from robolearn.identification.regressor import TorqueRegressor

__all__ = ["SOLVERS", "consistent_variables", "pseudo_inertia_parameters", "solve"]

SOLVERS = ("CLARABEL", "SCS")

def pseudo_inertia_parameters(J) -> list:
    """Pinocchio's 10 parameters as linear functions of the pseudo-inertia ``J``.

    ``J = [[Sigma, h], [h^T, m]]`` with ``Sigma = tr(I)/2 * 1 - I``, so
    ``I = tr(Sigma) * 1 - Sigma``.
    """
    S = J[:3, :3]
    return [
        J[3, 3], J[0, 3], J[1, 3], J[2, 3],
        S[1, 1] + S[2, 2], -S[0, 1], S[0, 0] + S[2, 2], -S[0, 2], -S[1, 2], S[0, 0] + S[1, 1],
    ]  # fmt: skip


def consistent_variables(reg: TorqueRegressor):
    """cvxpy parameter vector built from PSD pseudo-inertias and non-negative friction.

    Returns ``(pi, Js)``: the standard parameters as a cvxpy expression and the
    pseudo-inertia variables, one per Pinocchio joint.
    """
    import cvxpy as cp

    n = reg.n_joints
    Js = [cp.Variable((4, 4), PSD=True, name=f"J{k}") for k in range(n)]
    parts = []
    for J in Js:
        parts += pseudo_inertia_parameters(J)
    n_extra = reg.n_parameters - 10 * n - reg.n_offsets
    extra = cp.Variable(n_extra, nonneg=True, name="friction") if n_extra else None
    # torque offsets (the last columns) may have either sign
    offsets = cp.Variable(reg.n_offsets, name="offsets") if reg.n_offsets else None
    pi = cp.hstack(parts + [v for v in (extra, offsets) if v is not None])
    return pi, Js


def _pseudo_inertia_map() -> np.ndarray:
    """(10, 16): Pinocchio's 10 parameters from ``vec(J)`` (column-major), as
    :func:`pseudo_inertia_parameters` writes them."""
    T = np.zeros((10, 16))

    def at(r: int, c: int) -> int:
        return c * 4 + r

    T[0, at(3, 3)] = 1
    T[1, at(0, 3)] = T[2, at(1, 3)] = T[3, at(2, 3)] = 1
    T[4, at(1, 1)] = T[4, at(2, 2)] = 1
    T[5, at(0, 1)] = -1
    T[6, at(0, 0)] = T[6, at(2, 2)] = 1
    T[7, at(0, 2)] = -1
    T[8, at(1, 2)] = -1
    T[9, at(0, 0)] = T[9, at(1, 1)] = 1
    return T


def linear_consistent_variables(reg: TorqueRegressor):
    """As :func:`consistent_variables`, but ``pi`` is one sparse linear map of one stacked
    variable vector: the same feasible set, canonicalised by cvxpy many times faster (it
    compiles ``pi`` once instead of one expression per entry)."""
    import cvxpy as cp
    import scipy.sparse as sp

    n = reg.n_joints
    Js = [cp.Variable((4, 4), PSD=True, name=f"J{k}") for k in range(n)]
    n_extra = reg.n_parameters - 10 * n - reg.n_offsets
    blocks = [cp.vec(J, order="F") for J in Js]
    if n_extra:
        blocks.append(cp.Variable(n_extra, nonneg=True, name="friction"))
    if reg.n_offsets:
        blocks.append(cp.Variable(reg.n_offsets, name="offsets"))
    z = cp.hstack(blocks)
    rest = n_extra + reg.n_offsets
    T = sp.block_diag([sp.csr_matrix(_pseudo_inertia_map())] * n + ([sp.identity(rest)] if rest else []),
                      format="csr")
    return T @ z, Js


def solve(problem, solver: str) -> None:
    """Solve a cvxpy ``problem`` with ``solver``; any failure or a non-optimal status is a
    :class:`~robolearn.errors.RobolearnError` naming the solver."""
    import cvxpy as cp

    try:
        problem.solve(solver=solver)
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as exc:  # solvers may panic (pyo3 PanicException is a BaseException)
        raise RobolearnError(f"solver {solver} failed ({type(exc).__name__}); the data may be "
                             "badly scaled") from None
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise RobolearnError(f"solver {solver}: problem status {problem.status}")


