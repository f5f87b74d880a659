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
from robolearn.estimation.base import IdentifiabilityWarning, check_U, split_X
from robolearn.identification.consistency import SOLVERS, linear_consistent_variables, solve
from robolearn.identification.least_squares import OLS, WLS, RigidBodyEstimator
from robolearn.identification.plausibility import violations

#: Prior weights tried by ``regularization="validate"`` (relative to the mean squared torque).
ALPHAS = (0.0, 1e-4, 1e-3, 1e-2, 1e-1, 1.0)
#: The chosen weight is the largest whose held-out nMSE is within this fraction of the best.
ALPHA_RTOL = 0.02

__all__ = ["ALPHAS", "ALPHA_RTOL", "PhysicalLS"]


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
    prior : array-like (n_parameters,), ``"file"`` or None
        Standard parameters to regularise toward (e.g. CAD values); ``"file"``: the model
        file's own inertial parameters as a
        :class:`~robolearn.identification.prior.FilePrior` (scaled per link, no pull on
        friction, armature or offsets), with its mass and centre-of-mass bounds, and the
        verdict by its stated rule (``plausibility_``).
    regularization : float or ``"validate"``
        Weight of the prior term relative to the mean squared residual (with ``prior="file"``:
        relative to the mean squared torque, the prior term being a mean over the inertial
        parameters). ``"validate"`` (``prior="file"`` only): the largest weight of
        :data:`ALPHAS` whose mean held-out nMSE is within :data:`ALPHA_RTOL` of the best,
        over the folds of ``fold_lengths``.
    fold_lengths : list of int or None
        Samples per file of the stacked training data: each file is held out in turn to
        choose the weight; None or one file: contiguous thirds.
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
    an approximation that ignores active constraints. With ``prior="file"`` also
    ``regularization_`` (the weight used), ``validation_scores_`` (weight -> mean held-out
    nMSE, when chosen by validation) and ``plausibility_`` (:meth:`FilePrior.plausibility`).
    """

    def __init__(self, model="spinbot", *, columns=None, armature: bool | None = None,
                 viscous: bool | None = None, coulomb: bool | None = None, offsets: bool = False,
                 seed: int = 0,
                 fixed: dict[str, float] | None = None, check_plausibility: bool = True, prior=None,
                 regularization: float | str = 1e-6, solver: str = "CLARABEL", weighted: bool = False,
                 fold_lengths: list[int] | None = None) -> None:
        super().__init__(model, columns=columns, armature=armature, viscous=viscous, coulomb=coulomb,
                         offsets=offsets,
                         seed=seed, fixed=fixed, check_plausibility=check_plausibility)
        self.prior, self.regularization, self.solver, self.weighted = prior, regularization, solver, weighted
        self.fold_lengths = fold_lengths

    def fit(self, X: np.ndarray, U: np.ndarray) -> PhysicalLS:
        if self.solver not in SOLVERS:
            raise ParameterError("solver", f"unknown {self.solver!r} (choose from {SOLVERS})")
        file_prior = isinstance(self.prior, str)
        if file_prior and self.prior != "file":
            raise ParameterError("prior", f"an array, 'file' or None, got {self.prior!r}")
        if isinstance(self.regularization, str):
            if self.regularization != "validate" or not file_prior:
                raise ParameterError("regularization", "a number, or 'validate' with prior='file'")
        else:
            validate.non_negative("regularization", self.regularization)
        unconstrained = (WLS if self.weighted else OLS)(
            self.model, columns=self.columns, armature=self.armature, viscous=self.viscous,
            coulomb=self.coulomb, offsets=self.offsets, seed=self.seed, fixed=self.fixed,
            check_plausibility=False,
        )
        # the regressor once, shared with the unconstrained fit
        reg = unconstrained.regressor_for()
        n, p = reg.n_joints, reg.n_parameters
        q, dq, ddq = split_X(X, n)
        U = check_U(U, q.shape[0], n)
        Y = reg(q, dq, ddq)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", IdentifiabilityWarning)
            unconstrained.fit(X, U, regressor_rows=Y)
        for message in caught:
            warnings.warn(message.message, stacklevel=2)
        self.unconstrained_ = unconstrained
        reg = unconstrained.regressor_
        self.regressor_, self.base_ = reg, unconstrained.base_
        self.fixed_index_ = unconstrained.fixed_index_
        self.fixed_values_ = unconstrained.fixed_values_
        self.free_index_ = unconstrained.free_index_
        self.n_features_in_ = unconstrained.n_features_in_
        w = unconstrained.weights_ if self.weighted else np.ones(n)
        A = (Y * w[None, :, None]).reshape(-1, p)
        b = (U * w[None, :]).reshape(-1)
        if file_prior:
            self._fit_file_prior(Y, U, A, b)
            return self
        # |A pi - b|^2 = |R pi - Q^T b|^2 + const: the SDP only sees a p x p block (R and Q^T b
        # from the R factor of [A, b]; Q itself is never formed)
        M = np.column_stack([A, b])
        if M.shape[0] < M.shape[1]:
            M = np.vstack([M, np.zeros((M.shape[1] - M.shape[0], M.shape[1]))])
        Rb: np.ndarray = np.asarray(np.linalg.qr(M, mode="r"))
        R, Qtb = Rb[:p, :p], Rb[:p, p]
        rows = A.shape[0]
        prior = np.zeros(p) if self.prior is None else np.asarray(self.prior, dtype=float)
        if prior.shape != (p,) or not np.all(np.isfinite(prior)):
            raise ParameterError("prior", f"expected {p} finite standard parameters")
        import cvxpy as cp

        pi, _ = linear_consistent_variables(reg)  # one sparse map: a fast compile
        objective = cp.sum_squares(R @ pi - Qtb) / rows
        weight = float(self.regularization)  # a number here ("validate" needs prior="file")
        if weight > 0:
            objective = objective + weight * cp.sum_squares(pi - prior)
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

    def _fit_file_prior(self, Y: np.ndarray, U: np.ndarray, A: np.ndarray, b: np.ndarray) -> None:
        """The fit toward the model file (:class:`FilePrior`), its weight chosen by validation."""
        import cvxpy as cp

        from robolearn.identification.prior import FilePrior

        reg = self.regressor_
        n, p = reg.n_joints, reg.n_parameters
        fp = FilePrior(reg)
        G, g = A.T @ A, A.T @ b
        status = []

        def fit(Gt, gt, rows, energy, weight) -> np.ndarray:
            # |A pi - b|^2 / (rows mean b^2) from the normal equations: G = V w V^T (a fresh
            # problem per weight and fold: cvxpy's parameters would compile a p x p tensor)
            w, V = np.linalg.eigh(Gt / (rows * energy))
            keep = w > 1e-12 * max(w.max(), 1e-300)
            Rv = np.sqrt(w[keep])[:, None] * V[:, keep].T
            cv = (V[:, keep].T @ (gt / (rows * energy))) / np.sqrt(w[keep])
            pi, Js = linear_consistent_variables(reg)
            objective = cp.sum_squares(Rv @ pi - cv)
            if weight > 0:
                objective = objective + weight * fp.penalty(pi)
            constraints = fp.constraints(Js)
            if self.fixed_index_.size:
                constraints.append(pi[self.fixed_index_] == self.fixed_values_)
            problem = cp.Problem(cp.Minimize(objective), constraints)
            solve(problem, self.solver)
            status.append(problem.status)
            return np.asarray(pi.value, dtype=float)

        energy = float(np.mean(b**2)) or 1.0
        if self.regularization == "validate":
            from robolearn.identification.metrics import nmse
            from robolearn.identification.validation import file_folds

            lengths = list(self.fold_lengths or [U.shape[0]])
            if sum(lengths) != U.shape[0]:
                raise ParameterError("fold_lengths", f"sum to {sum(lengths)}, the data have "
                                     f"{U.shape[0]} samples")
            folds = file_folds(lengths)
            Ab = A.reshape(U.shape[0], n, p)
            scores = {}
            for weight in ALPHAS:
                errs = []
                for test in folds:
                    At, bt = Ab[test].reshape(-1, p), b.reshape(U.shape[0], n)[test].reshape(-1)
                    rows = A.shape[0] - At.shape[0]
                    theta = fit(G - At.T @ At, g - At.T @ bt, rows, energy, weight)
                    errs.append(float(np.mean(nmse(U[test], Y[test] @ theta))))
                scores[weight] = float(np.mean(errs))
            best = min(scores.values())
            chosen = max(a for a, v in scores.items() if v <= best * (1 + ALPHA_RTOL))
            self.validation_scores_ = scores
        else:
            chosen = float(self.regularization)
        self.regularization_ = chosen
        self.parameters_ = fit(G, g, A.shape[0], energy, chosen)
        self.solver_status_ = status[-1]
        unconstrained = self.unconstrained_
        self.coef_ = self.base_.project(self.parameters_[self.free_index_])
        self.identified_ = unconstrained.identified_
        self.unidentified_ = unconstrained.unidentified_
        self.covariance_ = unconstrained.covariance_
        self._finish(Y, U)
        self.base_parameters_ = self.coef_.copy()
        self.plausibility_ = fp.plausibility(self.parameters_)
        reasons = self._common_violations()
        if not np.all(np.isfinite(self.parameters_)):
            reasons.append(f"solver {self.solver} returned non-finite parameters")
        else:
            reasons += self.plausibility_["violations"]
            reasons += [f"body {row['link']}: " + ", ".join(
                w for w, ok in (("mass outside the bound", row["mass_ok"]),
                                ("centre of mass outside its box", row["com_ok"])) if not ok)
                for row in self.plausibility_["links"] if not (row["mass_ok"] and row["com_ok"])]
            if not self.plausibility_["total_mass_ok"]:
                reasons.append(f"total mass {self.plausibility_['total_mass']:.4g} kg outside the margin")
        self.violations_ = reasons
        self.plausible_ = not reasons

    def _predict_Y(self, Y: np.ndarray) -> np.ndarray:
        if hasattr(self, "parameters_"):
            return Y @ self.parameters_
        return super()._predict_Y(Y)

    def parameter_dict(self) -> dict[str, float]:
        return dict(zip(self.regressor_.names, self.parameters_.tolist(), strict=True))


