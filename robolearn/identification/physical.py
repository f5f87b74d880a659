"""Physically consistent least squares: :class:`PhysicalLS`, a semidefinite program.

Every body's pseudo-inertia positive semidefinite, friction and armature non-negative,
optionally regularised toward a prior; solved with cvxpy and an explicitly named solver
(CLARABEL or SCS), see :mod:`~robolearn.identification.consistency`.
"""

from __future__ import annotations

import warnings

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.identification.base import IdentifiabilityWarning, check_U, split_X
from robolearn.identification.consistency import SOLVERS, consistent_variables, solve
from robolearn.identification.least_squares import OLS, WLS, RigidBodyEstimator
from robolearn.identification.plausibility import violations

__all__ = ["PhysicalLS"]


class PhysicalLS(RigidBodyEstimator):
    """Physically consistent least squares (a semidefinite program).

    Minimises ``|W (Y pi - u)|^2 / rows + regularization * |pi - prior|^2`` over
    standard parameters ``pi`` whose pseudo-inertia matrices are all PSD and whose
    armature/friction entries are non-negative. ``W`` is 1 (``weighted=False``) or the
    WLS per-joint weights (``weighted=True``). Without a prior the regularisation
    pulls toward zero, which only selects a solution among those with equal fit:
    with the default tiny weight it changes the fit by a negligible amount.

    Parameters
    ----------
    prior : array-like (n_parameters,) or None
        Standard parameters to regularise toward (e.g. CAD values).
    regularization : float
        Weight of the prior term relative to the mean squared residual.
    solver : {"CLARABEL", "SCS"}
        cvxpy solver, always named explicitly.
    weighted : bool
        Use per-joint noise weights from :class:`WLS`.

    Attributes
    ----------
    As :class:`OLS`, plus ``parameters_`` (standard, n_parameters) and ``solver_status_``;
    ``violations_`` checks ``parameters_`` body by body (the constraints make them consistent
    up to the solver's tolerance) besides identifiability and finite nMSE.
    ``std_errors_`` are the unconstrained (WLS/OLS) asymptotic values at the same data,
    an approximation that ignores active constraints.
    """

    def __init__(self, model="spinbot", *, armature: bool | None = None, viscous: bool | None = None,
                 coulomb: bool | None = None, offsets: bool = False, seed: int = 0,
                 fixed: dict[str, float] | None = None, check_plausibility: bool = True, prior=None,
                 regularization: float = 1e-6, solver: str = "CLARABEL", weighted: bool = False) -> None:
        super().__init__(model, armature=armature, viscous=viscous, coulomb=coulomb, offsets=offsets,
                         seed=seed, fixed=fixed, check_plausibility=check_plausibility)
        self.prior, self.regularization, self.solver, self.weighted = prior, regularization, solver, weighted

    def fit(self, X: np.ndarray, U: np.ndarray) -> PhysicalLS:
        if self.solver not in SOLVERS:
            raise ParameterError("solver", f"unknown {self.solver!r} (choose from {SOLVERS})")
        validate.non_negative("regularization", self.regularization)
        unconstrained = (WLS if self.weighted else OLS)(
            self.model, armature=self.armature, viscous=self.viscous, coulomb=self.coulomb,
            offsets=self.offsets, seed=self.seed, fixed=self.fixed, check_plausibility=False,
        )
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", IdentifiabilityWarning)
            unconstrained.fit(X, U)
        for message in caught:
            warnings.warn(message.message, stacklevel=2)
        self.unconstrained_ = unconstrained
        reg = unconstrained.regressor_
        self.regressor_, self.base_ = reg, unconstrained.base_
        self.fixed_index_ = unconstrained.fixed_index_
        self.fixed_values_ = unconstrained.fixed_values_
        self.free_index_ = unconstrained.free_index_
        self.n_features_in_ = unconstrained.n_features_in_
        n, p = reg.n_joints, reg.n_parameters
        q, dq, ddq = split_X(X, n)
        U = check_U(U, q.shape[0], n)
        Y = reg(q, dq, ddq)
        w = unconstrained.weights_ if self.weighted else np.ones(n)
        A = (Y * w[None, :, None]).reshape(-1, p)
        b = (U * w[None, :]).reshape(-1)
        # |A pi - b|^2 = |R pi - Q^T b|^2 + const: the SDP only sees a p x p block
        Q, R = np.linalg.qr(A)
        rows = A.shape[0]
        prior = np.zeros(p) if self.prior is None else np.asarray(self.prior, dtype=float)
        if prior.shape != (p,) or not np.all(np.isfinite(prior)):
            raise ParameterError("prior", f"expected {p} finite standard parameters")
        import cvxpy as cp

        pi, _ = consistent_variables(reg)
        objective = cp.sum_squares(R @ pi - Q.T @ b) / rows
        if self.regularization > 0:
            objective = objective + self.regularization * cp.sum_squares(pi - prior)
        constraints = []
        if self.fixed_index_.size:
            constraints.append(pi[self.fixed_index_] == self.fixed_values_)
        problem = cp.Problem(cp.Minimize(objective), constraints)
        solve(problem, self.solver)
        self.solver_status_ = problem.status
        self.parameters_ = np.asarray(pi.value, dtype=float)
        self.coef_ = self.base_.project(self.parameters_[self.free_index_])
        self.identified_ = unconstrained.identified_
        self.unidentified_ = unconstrained.unidentified_
        self.covariance_ = unconstrained.covariance_
        self._finish(Y, U)
        self.base_parameters_ = self.coef_.copy()  # defined by the standard solution
        # the verdict on the standard solution itself: named per body, never assumed
        reasons = self._common_violations()
        if not np.all(np.isfinite(self.parameters_)):
            reasons.append(f"solver {self.solver} returned non-finite parameters")
        else:
            reasons += violations(reg, self.parameters_)
        self.violations_ = reasons
        self.plausible_ = not reasons
        return self

    def _predict_Y(self, Y: np.ndarray) -> np.ndarray:
        if hasattr(self, "parameters_"):
            return Y @ self.parameters_
        return super()._predict_Y(Y)

    def parameter_dict(self) -> dict[str, float]:
        return dict(zip(self.regressor_.names, self.parameters_.tolist(), strict=True))


