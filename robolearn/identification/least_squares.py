"""Least squares on the base regressor: :class:`OLS`, :class:`WLS` and their shared machinery.

- :class:`OLS` - ordinary least squares on the base regressor.
- :class:`WLS` - weighted least squares, per-joint noise variance re-estimated
  from the residuals and iterated to a fixed point.

Identifiability on the data: the base regressor built from the data is
checked with an SVD of its column-scaled form; base parameters that lie in
its (numerical) null space - e.g. everything that needs a joint that never
moved - are reported by an :class:`~robolearn.identification.base.IdentifiabilityWarning`
naming them, their estimates are ``nan`` with infinite standard error, and prediction
uses the minimum-norm solution (which is exact on data like the training data).

Verdicts: ``fit`` sets ``plausible_`` together with ``violations_``, the list of
violated conditions (per body: negative mass, inertia not positive definite,
triangle inequality, centre of mass out of bounds; unidentified or non-finite
estimates; non-finite nMSE) - see :mod:`~robolearn.identification.plausibility`.
``plausible_`` is True exactly when that list is empty.

Regressor columns are a :class:`~robolearn.columns.ColumnSet` (``columns``) or,
by default, what the MJCF declares (``armature``, ``viscous``, ``coulomb`` = ``None``; see
:class:`~robolearn.identification.regressor.TorqueRegressor`).
"""

from __future__ import annotations

import warnings

import numpy as np

from robolearn import validate
from robolearn.columns import ColumnSet
from robolearn.errors import ParameterError
from robolearn.estimation.base import EstimatorBase, IdentifiabilityWarning, check_U, split_X
from robolearn.estimation.metrics import nmse
from robolearn.identification.base_params import base_parameters
from robolearn.identification.plausibility import base_violations, listed
from robolearn.identification.regressor import TorqueRegressor

__all__ = ["OLS", "WLS", "RigidBodyEstimator", "data_identifiability"]


def _tall_svd(B: np.ndarray, b: np.ndarray | None = None):
    """SVD ``U diag(s) Vt`` of the R factor of a tall (N n x r) matrix ``B`` (same singular
    values and right vectors as ``B``, at the cost of one QR without Q), and ``Q^T b`` from
    the QR of ``[B, b]``. Rows are zero-padded to at least ``r + 1``."""
    r = B.shape[1]
    M = B if b is None else np.column_stack([B, b])
    return _r_svd(M, r, b is not None)


def _r_svd(M: np.ndarray, r: int, with_b: bool):
    """:func:`_tall_svd` of ``M = [B, b]`` (or ``B``) already stacked."""
    if M.shape[0] < M.shape[1]:  # fewer rows than parameters: pad so that Vt is square
        M = np.vstack([M, np.zeros((M.shape[1] - M.shape[0], M.shape[1]))])
    R: np.ndarray = np.linalg.qr(M, mode="r")  # type: ignore[assignment]  # mode "r": R alone
    U, s, Vt = np.linalg.svd(R[:r, :r])
    return U, s, Vt, (R[:r, r] if with_b else None)


def data_identifiability(
    A: np.ndarray | None, names: tuple[str, ...], rtol: float = 1e-7, *, svd=None,
    norms: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which columns of a stacked (weighted) base regressor ``A`` the data determine.

    Returns ``(identified, scale, null)``: a boolean mask per column, the column
    norms used for scaling and a basis of the scaled null space (columns). ``svd``:
    ``(s, Vt)`` of the column-scaled ``A`` if already computed; ``norms``: ``A``'s column
    norms if already computed (``A`` may then be None, with ``svd`` given).
    """
    if norms is None:
        if A is None:
            raise ParameterError("A", "needed when its column norms are not given")
        norms = np.linalg.norm(A, axis=0)
    scale = norms
    safe = np.where(scale > 0, scale, 1.0)
    if svd is None:
        _, s, Vt, _ = _tall_svd(A / safe)
    else:
        s, Vt = svd
    null = Vt[s <= rtol * max(s.max(initial=0.0), 1e-300)].T
    identified = np.linalg.norm(null, axis=1) < 1e-6 if null.size else np.ones(scale.shape[0], bool)
    identified &= scale > 0
    return identified, safe, null

class RigidBodyEstimator(EstimatorBase):
    """Shared machinery of the rigid-body estimators (:class:`OLS`, :class:`WLS`,
    :class:`~robolearn.identification.physical.PhysicalLS`): regressor, base parameters,
    data checks, prediction."""

    def __init__(self, model="spinbot", *, columns: ColumnSet | str | None = None,
                 armature: bool | None = None, viscous: bool | None = None,
                 coulomb: bool | None = None, offsets: bool = False, seed: int = 0,
                 fixed: dict[str, float] | None = None, check_plausibility: bool = True) -> None:
        self.model, self.armature, self.viscous, self.coulomb = model, armature, viscous, coulomb
        self.columns, self.offsets, self.seed = columns, offsets, seed
        self.fixed, self.check_plausibility = fixed, check_plausibility

    # -- set-up ---------------------------------------------------------------------------
    def regressor_for(self) -> TorqueRegressor:
        """The regressor this estimator fits with (from its parameters; no data needed)."""
        return TorqueRegressor(
            self.model, columns=self.columns, armature=self.armature, viscous=self.viscous,
            coulomb=self.coulomb, offsets=self.offsets,
        )

    def _setup(self, X, U, rows=None):
        reg = self.regressor_for()
        self.regressor_ = reg
        fixed = dict(self.fixed or {})
        unknown = sorted(set(fixed) - set(reg.names))
        if unknown:
            raise ParameterError("fixed", f"unknown parameters {unknown} (known: {reg.names})")
        self.fixed_index_ = np.array([reg.names.index(k) for k in fixed], dtype=int)
        self.fixed_values_ = np.array([float(v) for v in fixed.values()])
        self.free_index_ = np.setdiff1d(np.arange(reg.n_parameters), self.fixed_index_)
        if fixed:
            from robolearn.identification.base_params import base_parameters_from_matrix
            from robolearn.identification.regressor import random_states

            n_rand = max(200, 20 * reg.n_parameters // reg.n_joints)
            W = reg.stacked(*random_states(reg.robot, n_rand, self.seed))[:, self.free_index_]
            self.base_ = base_parameters_from_matrix(W, [reg.names[i] for i in self.free_index_])
        else:
            self.base_ = base_parameters(reg, seed=self.seed)
        n = reg.n_joints
        q, dq, ddq = split_X(X, n)
        U = check_U(U, q.shape[0], n)
        if q.shape[0] < 2:
            raise ParameterError("X", f"need at least 2 samples, got {q.shape[0]}")
        if rows is None:
            Y = reg(q, dq, ddq)
        else:  # the caller evaluated this regressor already (cross-validation folds)
            Y = np.asarray(rows, dtype=float)
            if Y.shape != (q.shape[0], n, reg.n_parameters):
                raise ParameterError("regressor_rows", f"expected shape {(q.shape[0], n, reg.n_parameters)}, "
                                     f"got {Y.shape}")
        if not np.all(np.isfinite(Y)):
            raise ParameterError("X", "the regressor overflows on these samples (badly scaled data)")
        self.n_features_in_ = 3 * n
        # no fixed parameter: every column is free (skip the copy of a fancy index)
        Yb = self.base_.columns(Y if self.fixed_index_.size == 0 else Y[..., self.free_index_])
        self._cond_factors = None
        return Y, Yb, U - self._fixed_part(Y), U

    def _fixed_part(self, Y: np.ndarray) -> np.ndarray:
        if self.fixed_index_.size == 0:
            return np.zeros(Y.shape[:2])
        return Y[..., self.fixed_index_] @ self.fixed_values_

    def _solve(self, Yb: np.ndarray, U: np.ndarray, weights: np.ndarray) -> None:
        """Weighted least squares on the base regressor; sets coef_, covariance_, etc."""
        _N, _n, r = Yb.shape
        unweighted = bool(np.all(weights == 1.0))
        A = Yb.reshape(-1, r) if unweighted else (Yb * weights[None, :, None]).reshape(-1, r)
        b = (U * weights[None, :]).reshape(-1)
        norms = np.linalg.norm(A, axis=0)
        scale = np.where(norms > 0, norms, 1.0)
        M = np.empty((A.shape[0], r + 1))  # [A / scale, b] in one pass, no temporaries
        np.divide(A, scale, out=M[:, :r])
        M[:, r] = b
        Us, s, Vt, Qtb = _r_svd(M, r, True)
        # the unweighted base regressor's R factor is U diag(s) Vt diag(scale): its condition
        # number needs no second QR of the tall matrix
        self._cond_factors = (s, Vt, scale) if unweighted else None
        self._solve_svd(Us, s, Vt, Qtb, scale, norms)

    def _solve_joint_factors(self, factors: np.ndarray, norms2: np.ndarray, weights: np.ndarray) -> None:
        """:meth:`_solve` from each joint's R factor of ``[Yb_j, U_j]`` (``factors``, (n, r + 1,
        r + 1)) and column norms squared (``norms2``, (n, r)): a weighted fit stacks the
        weighted small factors, whose R factor is the weighted tall matrix's (up to signs),
        so re-weighting never re-factors the tall matrix."""
        r = norms2.shape[1]
        norms = np.sqrt((weights[:, None] ** 2 * norms2).sum(axis=0))
        scale = np.where(norms > 0, norms, 1.0)
        M = (factors * weights[:, None, None]).reshape(-1, r + 1)
        M[:, :r] /= scale
        Us, s, Vt, Qtb = _r_svd(M, r, True)
        self._cond_factors = None
        self._solve_svd(Us, s, Vt, Qtb, scale, norms)

    def _solve_svd(self, Us, s, Vt, Qtb, scale, norms) -> None:
        """The rest of :meth:`_solve` from the SVD of the scaled R factor."""
        ident, _, _ = data_identifiability(None, self.base_.names, svd=(s, Vt), norms=norms)
        self.identified_ = ident
        # minimum-norm least squares (numpy's lstsq with rcond 1e-7) from the same SVD
        smax = s.max(initial=0.0)
        keep = s > 1e-7 * smax
        rhs = Us.T @ Qtb
        theta_s = Vt[keep].T @ (rhs[keep] / s[keep])
        self.coef_ = theta_s / scale
        # covariance: (A^T A)^-1 in the identified subspace (weights already whiten); the
        # eigenvalues of A^T A are s^2, truncated as pinv(A^T A, rcond=1e-7) would
        keep2 = s**2 > 1e-7 * smax**2
        cov_s = (Vt[keep2].T / s[keep2] ** 2) @ Vt[keep2]
        self._cov_scaled = cov_s / np.outer(scale, scale)
        missing = [self.base_.names[k] for k in np.flatnonzero(~ident)]
        self.unidentified_ = missing
        if missing:
            warnings.warn(
                IdentifiabilityWarning(
                    "the data do not excite these base parameters (e.g. a joint that never "
                    f"moves); they are not identified: {', '.join(missing)}"
                ),
                stacklevel=3,
            )

    def _finish(self, Y: np.ndarray, U: np.ndarray, *, Yb: np.ndarray | None = None,
                resid: np.ndarray | None = None) -> None:
        """Residual statistics and reported parameters after coef_ is set (``Yb``, ``resid``:
        the base regressor and the residual when the caller has them)."""
        N, n = U.shape
        if resid is None:
            resid = U - self._predict_Y(Y)
        dof = max(N * n - int(self.identified_.sum()), 1)
        self.sigma2_ = (resid**2).sum(axis=0) / max(N - 1, 1)
        self.rss_ = float((resid**2).sum())
        self.dof_ = dof
        theta = self.coef_.copy()
        theta[~self.identified_] = np.nan
        self.base_parameters_ = theta
        std = np.sqrt(np.clip(np.diag(self.covariance_), 0.0, None))
        std[~self.identified_] = np.inf
        self.std_errors_ = std
        self.nmse_ = nmse(U, U - resid)
        factors = getattr(self, "_cond_factors", None)
        if factors is not None:
            s, Vt, scale = factors
            sv = np.linalg.svd((s[:, None] * Vt) * scale[None, :], compute_uv=False)
            self.condition_number_ = float(sv[0] / sv[-1]) if sv.size and sv[-1] > 0 else float("inf")
        else:
            if Yb is None:
                Yb = self.base_.columns(Y if self.fixed_index_.size == 0 else Y[..., self.free_index_])
            self.condition_number_ = _condition(Yb.reshape(-1, self.base_.n_base))
        self._cond_factors = None

    def _common_violations(self) -> list[str]:
        """Reasons that forbid any verdict: unidentified parameters, non-finite numbers."""
        out = []
        if not np.all(self.identified_):
            names = [self.base_.names[k] for k in np.flatnonzero(~self.identified_)]
            out.append(f"not identifiable from these data: {len(names)} of {self.base_.n_base} base "
                       f"parameters are not determined ({listed(names)})")
        bad = [j for j, v in zip(self.regressor_.robot.joint_names, self.nmse_, strict=True)
               if not np.isfinite(v)]
        if bad:
            out.append(f"training nMSE is not finite for joints {', '.join(bad)}")
        return out

    def _set_verdict(self) -> None:
        """Set ``violations_`` and ``plausible_`` (scikit-learn rule: every fitted attribute in fit)."""
        reasons = self._common_violations()
        if not self.check_plausibility:
            self.violations_ = [*reasons, "plausibility not checked (check_plausibility=False)"]
            self.plausible_ = False
            return
        if not reasons:
            reasons = base_violations(
                self.regressor_, self.base_, self.base_parameters_,
                fixed=dict(zip(self.fixed_index_.tolist(), self.fixed_values_.tolist(), strict=True)),
            )
        self.violations_ = reasons
        self.plausible_ = not reasons

    def _predict_Y(self, Y: np.ndarray) -> np.ndarray:
        free = Y if self.fixed_index_.size == 0 else Y[..., self.free_index_]
        return self.base_.columns(free) @ self.coef_ + self._fixed_part(Y)

    def predict_rows(self, Y: np.ndarray) -> np.ndarray:
        """Joint forces (N, n) predicted from this estimator's regressor evaluated at the
        samples (shape (N, n, p), as ``regressor_(q, dq, ddq)``)."""
        self.check_fitted()
        Y = validate.array("Y", Y, ndim=3)
        if Y.shape[1:] != (self.regressor_.n_joints, self.regressor_.n_parameters):
            raise ParameterError("Y", f"expected shape (N, {self.regressor_.n_joints}, "
                                 f"{self.regressor_.n_parameters}), got {Y.shape}")
        return self._predict_Y(Y)

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Joint forces (N, n) predicted for ``X = [q, dq, ddq]``."""
        self.check_fitted()
        n = self.regressor_.n_joints
        q, dq, ddq = split_X(X, n)
        return self._predict_Y(self.regressor_(q, dq, ddq))

    # -- reporting ------------------------------------------------------------------------
    def base_parameter_dict(self) -> dict[str, float]:
        return dict(zip(self.base_.names, self.base_parameters_.tolist(), strict=True))

    def std_error_dict(self) -> dict[str, float]:
        return dict(zip(self.base_.names, self.std_errors_.tolist(), strict=True))

    def parameter_dict(self) -> dict[str, float]:
        """The estimate as name -> value (base parameters for OLS/WLS)."""
        return self.base_parameter_dict()


def _condition(A: np.ndarray) -> float:
    s = np.linalg.svd(np.linalg.qr(A, mode="r") if A.shape[0] > A.shape[1] else A, compute_uv=False)
    return float(s[0] / s[-1]) if s.size and s[-1] > 0 else float("inf")


class OLS(RigidBodyEstimator):
    """Ordinary least squares on the base regressor.

    Parameters
    ----------
    model
        Shipped name, MJCF path, spec or :class:`~robolearn.identification.robot.RigidBodyModel`.
    columns
        The per-joint regressor columns (a :class:`~robolearn.columns.ColumnSet`
        or its spec string); ``None``: the four switches below decide.
    armature, viscous, coulomb
        Per-joint rotor inertia / viscous / Coulomb friction parameters; ``None`` (default):
        exactly those the MJCF declares (see :class:`TorqueRegressor`).
    offsets
        A constant joint-torque offset per joint (``u0_<joint>``; default False).
    seed
        Seed of the random states used to find the base parameters.
    fixed
        Standard parameters held at given values (name -> value), e.g. the
        sheet's point-mass structure (every moment and inertia of the Spinbot's
        bodies zero, only the masses free); their columns move to the right-hand side.
    check_plausibility
        Decide ``plausible_`` with a small semidefinite program (cvxpy); ``False`` skips it
        (``plausible_`` is then False with the reason "not checked"), e.g. inside studies.

    Attributes
    ----------
    base_ : BaseParameters
    base_parameters_, std_errors_ : ndarray (n_base,)
    covariance_ : ndarray (n_base, n_base)
    sigma2_ : ndarray (n,)  residual variance per joint
    nmse_ : ndarray (n,)  training nMSE per joint
    condition_number_ : float  of the (unweighted) base regressor
    unidentified_ : list of str  base parameters the data do not determine
    plausible_ : bool  some physically consistent standard vector has these base parameters
    violations_ : list of str  why not (empty exactly when ``plausible_``)
    """

    def fit(self, X: np.ndarray, U: np.ndarray, *, regressor_rows=None) -> OLS:
        """Fit on ``X = [q, dq, ddq]`` and ``U``; ``regressor_rows``: this estimator's regressor
        already evaluated at ``X`` (shape (N, n, p)), e.g. one evaluation shared by the folds
        of a cross-validation."""
        Y, Yb, U_free, U = self._setup(X, U, regressor_rows)
        self._solve(Yb, U_free, np.ones(U.shape[1]))
        N, n = U.shape
        resid = U - self._predict_Y(Y)
        s2 = float((resid**2).sum()) / max(N * n - int(self.identified_.sum()), 1)
        self.covariance_ = s2 * self._cov_scaled
        self._finish(Y, U, Yb=Yb, resid=resid)
        self._set_verdict()
        return self


class WLS(RigidBodyEstimator):
    """Weighted least squares with per-joint noise variances, iterated.

    Starting from OLS, each joint's residual variance
    ``sigma_j^2 = |r_j|^2 / (N - p_j)`` (``p_j`` base parameters acting on joint ``j``)
    sets the weight ``1 / sigma_j``; the fit is repeated until the variances change by
    less than ``tol`` (relative) or ``max_iter`` is reached. The covariance is
    ``(Y^T Sigma^-1 Y)^-1``.

    Attributes
    ----------
    As :class:`OLS`, plus ``weights_`` (1 / sigma per joint) and ``n_iter_``.
    """

    def __init__(self, model="spinbot", *, columns: ColumnSet | str | None = None,
                 armature: bool | None = None, viscous: bool | None = None,
                 coulomb: bool | None = None, offsets: bool = False, seed: int = 0,
                 fixed: dict[str, float] | None = None, check_plausibility: bool = True,
                 max_iter: int = 20, tol: float = 1e-6) -> None:
        super().__init__(model, columns=columns, armature=armature, viscous=viscous, coulomb=coulomb,
                         offsets=offsets, seed=seed, fixed=fixed, check_plausibility=check_plausibility)
        self.max_iter, self.tol = max_iter, tol

    def fit(self, X: np.ndarray, U: np.ndarray, *, regressor_rows=None) -> WLS:
        """As :meth:`OLS.fit`."""
        Y, Yb, U_free, U = self._setup(X, U, regressor_rows)
        N, n = U.shape
        acting = np.array([(np.abs(Yb[:, j]).max(axis=0) > 0).sum() for j in range(n)])
        w = np.ones(n)
        sigma2 = None
        # each joint's R factor once: every re-weighted solve stacks these small factors
        r = Yb.shape[2]
        factors = np.zeros((n, r + 1, r + 1))
        for j in range(n):
            Mj = np.column_stack([Yb[:, j, :], U_free[:, j]])
            if Mj.shape[0] < r + 1:
                Mj = np.vstack([Mj, np.zeros((r + 1 - Mj.shape[0], r + 1))])
            factors[j] = np.linalg.qr(Mj, mode="r")[: r + 1]
        norms2 = np.einsum("njk,njk->jk", Yb, Yb)
        for it in range(1, int(self.max_iter) + 1):
            with warnings.catch_warnings():
                if it > 1:
                    warnings.simplefilter("ignore", IdentifiabilityWarning)
                if it == 1:
                    self._solve(Yb, U_free, w)
                else:
                    self._solve_joint_factors(factors, norms2, w)
            if it == 1:
                unweighted = self._cond_factors  # the condition number is the unweighted one's
            resid = U - self._predict_Y(Y)
            new = (resid**2).sum(axis=0) / np.maximum(N - acting, 1)
            new = np.maximum(new, 1e-300)
            converged = sigma2 is not None and np.all(np.abs(new - sigma2) <= self.tol * sigma2)
            sigma2 = new
            w = 1.0 / np.sqrt(sigma2)
            if converged:
                break
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdentifiabilityWarning)
            self._solve_joint_factors(factors, norms2, w)  # with the final weights
        self.n_iter_ = it
        self.weights_ = w
        self.covariance_ = self._cov_scaled
        self._cond_factors = unweighted
        self._finish(Y, U, Yb=Yb)
        self._set_verdict()
        return self

