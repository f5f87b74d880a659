"""Inverse-dynamics estimators in scikit-learn style.

All take ``X = [q, dq, ddq]`` (shape (N, 3n), :attr:`robolearn.dataset.TorqueDataset.X`)
and ``U`` (shape (N, n)); hyper-parameters go to ``__init__``, ``fit`` returns
``self``, fitted attributes end in ``_``, ``predict(X)`` returns (N, n) and
``score`` is scikit-learn's R^2 (``1 - nMSE`` averaged over joints).

- :class:`OLS` - ordinary least squares on the base regressor.
- :class:`WLS` - weighted least squares, per-joint noise variance re-estimated
  from the residuals and iterated to a fixed point.
- :class:`PhysicalLS` - every body's 4 x 4 pseudo-inertia matrix positive
  semidefinite (Wensing, Kim & Slotine 2017: ``m >= 0``, ``I`` PSD and the
  triangle inequalities of the principal moments), friction and armature
  non-negative, optionally regularised toward a prior; a semidefinite program
  solved with cvxpy and an explicitly named solver (CLARABEL or SCS).
- :class:`HybridGP` - a rigid-body estimator plus one Gaussian-process residual
  per joint (scikit-learn), the "RBD model as mean function" variant of
  Nguyen-Tuong & Peters, "Using model knowledge for learning inverse dynamics"
  (ICRA 2010). Hyper-parameters come from an exact GP on a random subset
  (default 300 samples); prediction is the sparse subset-of-regressors / DTC
  mean over all training data with 500 inducing inputs, so 10k training
  samples fit in seconds.
- :class:`SheetLS` - the course sheet's least squares on the Spinbot's three features
  (``theta = [m1 + m2, m2, g (m1 + m2)]``), with its own plausibility rules (masses >= 0,
  g within 5 % of 9.81).

Identifiability on the data: the base regressor built from the data is
checked with an SVD of its column-scaled form; base parameters that lie in
its (numerical) null space - e.g. everything that needs a joint that never
moved - are reported by an :class:`IdentifiabilityWarning` naming them, their
estimates are ``nan`` with infinite standard error, and prediction uses the
minimum-norm solution (which is exact on data like the training data).

Verdicts: ``fit`` sets ``plausible_`` together with ``violations_``, the list of
violated conditions (per body: negative mass, inertia not positive definite,
triangle inequality, centre of mass out of bounds; unidentified or non-finite
estimates; non-finite nMSE) - see :mod:`~robolearn.identification.plausibility`.
``plausible_`` is True exactly when that list is empty.

Regressor columns default to what the MJCF declares (``armature``, ``viscous``,
``coulomb`` = ``None``; see :class:`~robolearn.identification.regressor.TorqueRegressor`).
cvxpy and scikit-learn are imported where used, not with this module.
"""

from __future__ import annotations

import inspect
import warnings

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError, RobolearnError
from robolearn.identification.base_parameters import BaseParameters, base_parameters
from robolearn.identification.metrics import nmse
from robolearn.identification.plausibility import base_violations, listed, violations
from robolearn.identification.regressor import TorqueRegressor
from robolearn.progress import progress

SOLVERS = ("CLARABEL", "SCS")

#: Largest magnitude accepted in q, dq, ddq and u: beyond it the data are badly scaled (wrong
#: units or an exploded simulation) and the least squares would overflow or lose all precision.
MAX_ABS = 1e8

__all__ = [
    "ESTIMATORS",
    "MAX_ABS",
    "OLS",
    "SOLVERS",
    "WLS",
    "EstimatorBase",
    "HybridGP",
    "IdentifiabilityWarning",
    "PhysicalLS",
    "SheetLS",
    "check_U",
    "consistent_variables",
    "data_identifiability",
    "nmse",
    "physically_consistent",
    "split_X",
]


class IdentifiabilityWarning(UserWarning):
    """The data do not excite some base parameters (e.g. a joint that never moved)."""


def _as_real(name: str, a) -> np.ndarray:
    """``a`` as a float array; complex or non-numeric input is an error, never truncated."""
    if np.iscomplexobj(a):
        raise ParameterError(name, "complex values are not joint data (a real array is needed)")
    try:
        return np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, "must be a real numeric array") from None


def _check_scale(name: str, a: np.ndarray) -> None:
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ParameterError(name, f"contains non-finite values (first at sample {bad[0]})")
    big = float(np.abs(a).max(initial=0.0))
    if big > MAX_ABS:
        raise ParameterError(
            name, f"values up to {big:.3g} are badly scaled for identification (limit {MAX_ABS:.0e}): "
            "check the units, or whether the simulation that produced them diverged",
        )


def split_X(X: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``X = [q, dq, ddq]`` (N, 3n) into its three (N, n) blocks, validated."""
    X = _as_real("X", X)
    if X.ndim != 2 or X.shape[1] != 3 * n:
        raise ParameterError(
            "X", f"expected shape (N, {3 * n}) = [q, dq, ddq] of {n} joints, got {X.shape}"
        )
    _check_scale("X", X)
    return X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]


def check_U(U: np.ndarray, N: int, n: int) -> np.ndarray:
    U = _as_real("U", U)
    if U.ndim == 1 and n == 1:
        U = U[:, None]
    if U.shape != (N, n):
        raise ParameterError("U", f"expected shape ({N}, {n}), got {U.shape}")
    _check_scale("U", U)
    return U


def _tall_svd(B: np.ndarray, b: np.ndarray | None = None):
    """SVD ``U diag(s) Vt`` of the R factor of a tall (N n x r) matrix ``B`` (same singular
    values and right vectors as ``B``, at the cost of one QR without Q), and ``Q^T b`` from
    the QR of ``[B, b]``. Rows are zero-padded to at least ``r + 1``."""
    r = B.shape[1]
    M = B if b is None else np.column_stack([B, b])
    if M.shape[0] < M.shape[1]:  # fewer rows than parameters: pad so that Vt is square
        M = np.vstack([M, np.zeros((M.shape[1] - M.shape[0], M.shape[1]))])
    R = np.linalg.qr(M, mode="r")
    U, s, Vt = np.linalg.svd(R[:r, :r])
    return U, s, Vt, (None if b is None else R[:r, r])


def data_identifiability(
    A: np.ndarray, names: tuple[str, ...], rtol: float = 1e-7, *, svd=None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which columns of a stacked (weighted) base regressor ``A`` the data determine.

    Returns ``(identified, scale, null)``: a boolean mask per column, the column
    norms used for scaling and a basis of the scaled null space (columns). ``svd``:
    ``(s, Vt)`` of the column-scaled ``A`` if already computed.
    """
    scale = np.linalg.norm(A, axis=0)
    safe = np.where(scale > 0, scale, 1.0)
    if svd is None:
        _, s, Vt, _ = _tall_svd(A / safe)
    else:
        s, Vt = svd
    null = Vt[s <= rtol * max(s.max(initial=0.0), 1e-300)].T
    identified = np.linalg.norm(null, axis=1) < 1e-6 if null.size else np.ones(A.shape[1], bool)
    identified &= scale > 0
    return identified, safe, null


class EstimatorBase:
    """scikit-learn's estimator protocol without importing scikit-learn: ``get_params``,
    ``set_params`` (so :func:`sklearn.base.clone` works), a readable ``repr`` and ``score``
    (R^2 averaged over joints, as ``RegressorMixin.score`` with uniform averaging)."""

    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [p for p in sig.parameters if p != "self"]

    def get_params(self, deep: bool = True) -> dict:
        return {name: getattr(self, name) for name in self._param_names()}

    def set_params(self, **params):
        valid = self._param_names()
        for key, value in params.items():
            if key not in valid:
                raise ParameterError(key, f"unknown parameter of {type(self).__name__} (known: {valid})")
            setattr(self, key, value)
        return self

    def __repr__(self) -> str:
        defaults = {k: v.default for k, v in inspect.signature(type(self).__init__).parameters.items()}
        shown = [f"{k}={v!r}" for k, v in self.get_params().items()
                 if not (isinstance(defaults.get(k), str | int | float | bool | type(None))
                         and defaults.get(k) == v)]
        return f"{type(self).__name__}({', '.join(shown)})"

    def score(self, X, U) -> float:
        """Mean over joints of ``1 - nMSE`` (the coefficient of determination R^2)."""
        U = np.asarray(U, dtype=float)
        return float(np.mean(1.0 - nmse(U, self.predict(X))))


class _RigidBody(EstimatorBase):
    """Shared machinery: regressor, base parameters, data checks, prediction."""

    def __init__(
        self,
        model="spinbot",
        *,
        armature: bool | None = None,
        viscous: bool | None = None,
        coulomb: bool | None = None,
        seed: int = 0,
        fixed: dict[str, float] | None = None,
        check_plausibility: bool = True,
    ) -> None:
        self.model = model
        self.armature = armature
        self.viscous = viscous
        self.coulomb = coulomb
        self.seed = seed
        self.fixed = fixed
        self.check_plausibility = check_plausibility

    # -- set-up ---------------------------------------------------------------------------
    def _setup(self, X, U):
        reg = TorqueRegressor(
            self.model, armature=self.armature, viscous=self.viscous, coulomb=self.coulomb
        )
        self.regressor_ = reg
        fixed = dict(self.fixed or {})
        unknown = sorted(set(fixed) - set(reg.names))
        if unknown:
            raise ParameterError("fixed", f"unknown parameters {unknown} (known: {reg.names})")
        self.fixed_index_ = np.array([reg.names.index(k) for k in fixed], dtype=int)
        self.fixed_values_ = np.array([float(v) for v in fixed.values()])
        self.free_index_ = np.setdiff1d(np.arange(reg.n_parameters), self.fixed_index_)
        if fixed:
            from robolearn.identification.base_parameters import base_parameters_from_matrix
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
        Y = reg(q, dq, ddq)
        if not np.all(np.isfinite(Y)):
            raise ParameterError("X", "the regressor overflows on these samples (badly scaled data)")
        self.n_features_in_ = 3 * n
        Yb = self.base_.columns(Y[..., self.free_index_])
        return Y, Yb, U - self._fixed_part(Y), U

    def _fixed_part(self, Y: np.ndarray) -> np.ndarray:
        if self.fixed_index_.size == 0:
            return np.zeros(Y.shape[:2])
        return Y[..., self.fixed_index_] @ self.fixed_values_

    def _solve(self, Yb: np.ndarray, U: np.ndarray, weights: np.ndarray) -> None:
        """Weighted least squares on the base regressor; sets coef_, covariance_, etc."""
        _N, _n, r = Yb.shape
        A = (Yb * weights[None, :, None]).reshape(-1, r)
        b = (U * weights[None, :]).reshape(-1)
        scale = np.linalg.norm(A, axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        Us, s, Vt, Qtb = _tall_svd(A / scale, b)
        ident, _, _ = data_identifiability(A, self.base_.names, svd=(s, Vt))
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

    def _finish(self, Y: np.ndarray, U: np.ndarray) -> None:
        """Residual statistics and reported parameters after coef_ is set."""
        N, n = U.shape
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
        Yb = self.base_.columns(Y[..., self.free_index_])
        self.condition_number_ = _condition(Yb.reshape(-1, self.base_.n_base))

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
        return self.base_.columns(Y[..., self.free_index_]) @ self.coef_ + self._fixed_part(Y)

    def predict(self, X) -> np.ndarray:
        """Joint forces (N, n) predicted for ``X = [q, dq, ddq]``."""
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


class OLS(_RigidBody):
    """Ordinary least squares on the base regressor.

    Parameters
    ----------
    model
        Shipped name, MJCF path, spec or :class:`~robolearn.identification.robot.RigidBodyModel`.
    armature, viscous, coulomb
        Per-joint rotor inertia / viscous / Coulomb friction parameters; ``None`` (default):
        exactly those the MJCF declares (see :class:`TorqueRegressor`).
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

    def fit(self, X, U) -> OLS:
        Y, Yb, U_free, U = self._setup(X, U)
        self._solve(Yb, U_free, np.ones(U.shape[1]))
        N, n = U.shape
        resid = U - self._predict_Y(Y)
        s2 = float((resid**2).sum()) / max(N * n - int(self.identified_.sum()), 1)
        self.covariance_ = s2 * self._cov_scaled
        self._finish(Y, U)
        self._set_verdict()
        return self


class WLS(_RigidBody):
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

    def __init__(
        self,
        model="spinbot",
        *,
        armature: bool | None = None,
        viscous: bool | None = None,
        coulomb: bool | None = None,
        seed: int = 0,
        fixed: dict[str, float] | None = None,
        check_plausibility: bool = True,
        max_iter: int = 20,
        tol: float = 1e-6,
    ) -> None:
        super().__init__(
            model, armature=armature, viscous=viscous, coulomb=coulomb, seed=seed, fixed=fixed,
            check_plausibility=check_plausibility,
        )
        self.max_iter = max_iter
        self.tol = tol

    def fit(self, X, U) -> WLS:
        Y, Yb, U_free, U = self._setup(X, U)
        N, n = U.shape
        acting = np.array([(np.abs(Yb[:, j]).max(axis=0) > 0).sum() for j in range(n)])
        w = np.ones(n)
        sigma2 = None
        for it in range(1, int(self.max_iter) + 1):
            with warnings.catch_warnings():
                if it > 1:
                    warnings.simplefilter("ignore", IdentifiabilityWarning)
                self._solve(Yb, U_free, w)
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
            self._solve(Yb, U_free, w)  # with the final weights
        self.n_iter_ = it
        self.weights_ = w
        self.covariance_ = self._cov_scaled
        self._finish(Y, U)
        self._set_verdict()
        return self


def _pseudo_inertia_parameters(J) -> list:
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
        parts += _pseudo_inertia_parameters(J)
    n_extra = reg.n_parameters - 10 * n
    extra = cp.Variable(n_extra, nonneg=True, name="friction") if n_extra else None
    pi = cp.hstack(parts + ([extra] if extra is not None else []))
    return pi, Js


def _solve(problem, solver: str) -> None:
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


def physically_consistent(
    reg: TorqueRegressor,
    base: BaseParameters,
    theta: np.ndarray,
    *,
    rtol: float = 1e-6,
    solver: str = "CLARABEL",
    fixed: dict[int, float] | None = None,
) -> bool:
    """Whether some physically consistent standard vector projects onto ``theta``.

    Solves ``min |K pi - theta|`` over consistent ``pi`` and compares the distance with
    ``rtol * max(1, |theta|)``; non-finite ``theta`` or a solver failure give False
    (:func:`~robolearn.identification.plausibility.base_violations` says why).
    ``fixed`` maps standard-parameter indices to held values; ``base`` then
    describes the remaining (free) parameters in index order.
    """
    return not base_violations(reg, base, theta, fixed=fixed, solver=solver, rtol=rtol)


class PhysicalLS(_RigidBody):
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

    def __init__(
        self,
        model="spinbot",
        *,
        armature: bool | None = None,
        viscous: bool | None = None,
        coulomb: bool | None = None,
        seed: int = 0,
        fixed: dict[str, float] | None = None,
        check_plausibility: bool = True,
        prior=None,
        regularization: float = 1e-6,
        solver: str = "CLARABEL",
        weighted: bool = False,
    ) -> None:
        super().__init__(
            model, armature=armature, viscous=viscous, coulomb=coulomb, seed=seed, fixed=fixed,
            check_plausibility=check_plausibility,
        )
        self.prior = prior
        self.regularization = regularization
        self.solver = solver
        self.weighted = weighted

    def fit(self, X, U) -> PhysicalLS:
        if self.solver not in SOLVERS:
            raise ParameterError("solver", f"unknown {self.solver!r} (choose from {SOLVERS})")
        validate.non_negative("regularization", self.regularization)
        unconstrained = (WLS if self.weighted else OLS)(
            self.model, armature=self.armature, viscous=self.viscous, coulomb=self.coulomb,
            seed=self.seed, fixed=self.fixed, check_plausibility=False,
        )
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", IdentifiabilityWarning)
            unconstrained.fit(X, U)
        for w in caught:
            warnings.warn(w.message, stacklevel=2)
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
        _solve(problem, self.solver)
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


_RBD = {"ols": OLS, "wls": WLS, "physical": PhysicalLS}


#: L-BFGS-B iterations of the GP marginal-likelihood fit: bounds the fit time (uncapped fits
#: took 7-55 s on 10k pend2d/Spinbot samples; capped ones 5-15 s with held-out nMSE within
#: ~5% of the uncapped fits in our runs).
GP_MAX_ITER = 60


def _lbfgs_capped(obj_func, initial_theta, bounds):
    import scipy.optimize

    res = scipy.optimize.minimize(obj_func, initial_theta, method="L-BFGS-B", jac=True,
                                  bounds=bounds, options={"maxiter": GP_MAX_ITER})
    return res.x, res.fun


class HybridGP(EstimatorBase):
    """Rigid-body model plus a per-joint Gaussian-process residual.

    The residual ``u - u_rbd`` of each joint is modelled by a GP with an ARD
    squared-exponential kernel on the standardised inputs ``[q, dq, ddq]``
    (Nguyen-Tuong & Peters 2010, "RBD as mean function"). To stay usable on
    10k+ training samples it is a *sparse approximation*:

    1. kernel hyper-parameters by scikit-learn's exact GP marginal likelihood on a
       random subset of ``n_subset`` samples (``O(n_subset^3)``);
    2. with those hyper-parameters, the subset-of-regressors / DTC predictive mean
       on *all* training samples with ``n_inducing`` inducing inputs drawn from the
       training inputs: ``mu(x) = k_m(x) (s^2 K_mm + K_mN K_Nm)^-1 K_mN r``
       (Quinonero-Candela & Rasmussen 2005), ``O(N n_inducing^2)``.

    ``n_inducing=0`` keeps the exact GP of step 1 (subset of data only).

    Parameters
    ----------
    model, armature, viscous, coulomb, seed
        As for :class:`OLS` (``seed`` also draws the GP subsets).
    rbd : {"ols", "wls", "physical"}
        The parametric part, fitted on all training data.
    n_subset : int
        Samples for the hyper-parameter fit of each joint's GP.
    n_inducing : int
        Inducing inputs of the sparse predictor (0: exact GP on the subset).
    n_restarts : int
        Extra random restarts of the GP marginal-likelihood optimiser.

    Attributes
    ----------
    rbd_ : fitted parametric estimator
    gps_ : list of GaussianProcessRegressor, one per joint (hyper-parameters)
    inducing_ : ndarray (n_inducing, 3n) standardised inducing inputs (if sparse)
    weights_ : list of ndarray (n_inducing,) sparse predictor weights per joint
    x_mean_, x_scale_ : input standardisation
    """

    def __init__(
        self,
        model="spinbot",
        *,
        armature: bool | None = None,
        viscous: bool | None = None,
        coulomb: bool | None = None,
        seed: int = 0,
        rbd: str = "ols",
        n_subset: int = 300,
        n_inducing: int = 500,
        n_restarts: int = 0,
    ) -> None:
        self.model = model
        self.armature = armature
        self.viscous = viscous
        self.coulomb = coulomb
        self.seed = seed
        self.rbd = rbd
        self.n_subset = n_subset
        self.n_inducing = n_inducing
        self.n_restarts = n_restarts

    def fit(self, X, U) -> HybridGP:
        if self.rbd not in _RBD:
            raise ParameterError("rbd", f"unknown {self.rbd!r} (choose from {sorted(_RBD)})")
        validate.integer("n_subset", self.n_subset, minimum=2)
        validate.integer("n_inducing", self.n_inducing, minimum=0)
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        rbd = _RBD[self.rbd](
            self.model, armature=self.armature, viscous=self.viscous, coulomb=self.coulomb,
            seed=self.seed,
        ).fit(X, U)
        self.rbd_ = rbd
        X = np.asarray(X, dtype=float)
        U = check_U(U, X.shape[0], rbd.regressor_.n_joints)
        resid = U - rbd.predict(X)
        rng = np.random.default_rng(self.seed)
        N = X.shape[0]
        idx = rng.choice(N, size=min(int(self.n_subset), N), replace=False)
        self.x_mean_ = X.mean(axis=0)
        scale = X.std(axis=0)
        self.x_scale_ = np.where(scale > 0, scale, 1.0)
        Z_all = (X - self.x_mean_) / self.x_scale_
        Z = Z_all[idx]
        d = X.shape[1]
        m = min(int(self.n_inducing), N)
        self.inducing_ = Z_all[rng.choice(N, size=m, replace=False)] if m else None
        self.gps_, self.weights_, self._offsets = [], [], []
        for j in progress(range(U.shape[1]), desc="GP residual per joint"):
            kernel = ConstantKernel(1.0, (1e-4, 1e4)) * RBF(
                np.ones(d), (1e-2, 1e3)
            ) + WhiteKernel(1e-2, (1e-8, 1e1))
            gp = GaussianProcessRegressor(
                kernel, normalize_y=True, n_restarts_optimizer=int(self.n_restarts),
                random_state=int(rng.integers(2**31 - 1)), optimizer=_lbfgs_capped,
            )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # bound-hitting hyper-parameters are fine here
                gp.fit(Z, resid[idx, j])
            self.gps_.append(gp)
            if m:
                self.weights_.append(self._sparse_weights(gp, Z_all, resid[:, j]))
        self.n_features_in_ = X.shape[1]
        self.nmse_ = nmse(U, self.predict(X))
        return self

    def _sparse_weights(self, gp, Z: np.ndarray, r: np.ndarray):
        """DTC weights ``(s^2 K_mm + K_mN K_Nm)^-1 K_mN r`` in the GP's normalised units."""
        signal, noise = gp.kernel_.k1, gp.kernel_.k2.noise_level
        mean, std = float(r.mean()), float(r.std()) or 1.0
        y = (r - mean) / std
        Kmm = signal(self.inducing_)
        A = noise * Kmm
        b = np.zeros(Kmm.shape[0])
        for start in range(0, Z.shape[0], 4096):  # K_mN K_Nm in blocks (memory)
            Kmn = signal(self.inducing_, Z[start : start + 4096])
            A += Kmn @ Kmn.T
            b += Kmn @ y[start : start + 4096]
        self._offsets.append((mean, std))
        # A is PSD but can be ill-conditioned (tiny learned noise, close inducing inputs):
        # a symmetric eigen-solve that drops the numerically null directions
        import scipy.linalg

        w, V = scipy.linalg.eigh(A)
        keep = w > 1e-12 * w.max()
        return V[:, keep] @ ((V[:, keep].T @ b) / w[keep])

    def predict(self, X) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        out = self.rbd_.predict(X)
        Z = (X - self.x_mean_) / self.x_scale_
        for j, gp in enumerate(self.gps_):
            if self.inducing_ is None:
                out[:, j] += gp.predict(Z)
            else:
                mean, std = self._offsets[j]
                out[:, j] += mean + std * (gp.kernel_.k1(Z, self.inducing_) @ self.weights_[j])
        return out


# -- the course sheet's least squares on the Spinbot ---------------------------------------
# Per sample the sheet writes the inverse dynamics as ``u = Phi(q, dq, ddq) theta`` with
# ``theta = [m1 + m2, m2, g (m1 + m2)]`` (features in
# :func:`robolearn.spinbot.features.feature_matrix`); ``robolearn spinbot identify`` and
# ``robolearn identify --model spinbot --method sheet`` both run :class:`SheetLS`.

THETA_NAMES = ("m1+m2", "m2", "g(m1+m2)")
G_NOMINAL = 9.81
G_TOLERANCE = 0.05  # relative deviation of g that makes an estimate implausible
Z95 = 1.959963984540054  # two-sided 95% normal quantile


class SheetLS(EstimatorBase):
    """Least squares for the sheet's ``theta = [m1+m2, m2, g(m1+m2)]`` (SVD-based ``lstsq``).

    The covariance is the sandwich (heteroscedasticity-consistent) estimate
    ``(Phi^T Phi)^-1 Phi^T Omega Phi (Phi^T Phi)^-1`` with ``Omega`` holding each
    joint's residual variance, since the three joints' noise differs in scale and unit.

    Parameters
    ----------
    g_nominal, g_tolerance
        An estimate whose ``g`` deviates from ``g_nominal`` by more than ``g_tolerance``
        (relative) is implausible.

    Attributes
    ----------
    coef_ : ndarray (3,)  theta
    covariance_ : ndarray (3, 3)
    std_errors_ : ndarray (3,)
    rank_ : int  of the stacked features
    condition_number_ : float
    n_samples_ : int
    rmse_, nmse_ : ndarray (3,)  training errors per joint
    physical_ : dict  m1, m2 (kg) and g (m/s^2) implied by theta
    physical_std_errors_ : dict  delta-method standard errors of m1, m2, g
    violations_ : list of str  why the estimate is implausible (empty if plausible)
    plausible_ : bool
    """

    def __init__(self, g_nominal: float = G_NOMINAL, g_tolerance: float = G_TOLERANCE) -> None:
        self.g_nominal = g_nominal
        self.g_tolerance = g_tolerance

    def fit(self, X, U) -> SheetLS:
        from robolearn.spinbot.features import feature_matrix

        for name in ("g_nominal", "g_tolerance"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or v <= 0:
                raise ParameterError(name, f"must be a positive number, got {v!r}")
        q, dq, ddq = split_X(X, 3)
        n = q.shape[0]
        U = check_U(U, n, 3)
        if n < 2:
            raise ParameterError("X", f"need at least 2 samples to fit 3 parameters, got {n}")
        phi = feature_matrix(q, dq, ddq).reshape(-1, 3)
        u = U.reshape(-1)
        theta, _, rank, sv = np.linalg.lstsq(phi, u, rcond=None)
        self.coef_ = theta
        self.rank_ = int(rank)
        self.condition_number_ = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
        self.n_samples_ = n
        residual = (u - phi @ theta).reshape(n, 3)
        dof = max(3 * n - 3, 1)
        joint_var = np.sum(residual**2, axis=0) / dof * 3  # per-joint residual variance
        pinv_normal = np.linalg.pinv(phi.T @ phi)
        meat = phi.T @ (phi * np.tile(joint_var, n)[:, None])
        self.covariance_ = pinv_normal @ meat @ pinv_normal
        self.std_errors_ = np.sqrt(np.diag(self.covariance_))
        u_hat = (phi @ theta).reshape(n, 3)
        self.rmse_ = np.sqrt(np.mean((U - u_hat) ** 2, axis=0))
        self.nmse_ = nmse(U, u_hat)
        t = theta
        with np.errstate(divide="ignore", invalid="ignore"):
            self.physical_ = {"m1": float(t[0] - t[1]), "m2": float(t[1]), "g": float(t[2] / t[0])}
            jac = np.array([[1.0, -1.0, 0.0], [0.0, 1.0, 0.0], [-t[2] / t[0] ** 2, 0.0, 1.0 / t[0]]])
            cov = jac @ self.covariance_ @ jac.T
        self.physical_std_errors_ = dict(
            zip(("m1", "m2", "g"), np.sqrt(np.clip(np.diag(cov), 0, None)).tolist(), strict=True)
        )
        self.violations_ = self._violations()
        self.plausible_ = not self.violations_
        return self

    def _violations(self) -> list[str]:
        out = []
        if self.rank_ < 3:
            out.append(f"features are rank deficient (rank {self.rank_} < 3): some parameters are "
                       "not identifiable")
        phys = self.physical_
        if not all(np.isfinite(v) for v in phys.values()):
            out.append("non-finite estimate (m1 + m2 = 0?)")
            return out
        if phys["m1"] < 0:
            out.append(f"m1 = {phys['m1']:.4g} kg is negative (physically implausible)")
        if phys["m2"] < 0:
            out.append(f"m2 = {phys['m2']:.4g} kg is negative (physically implausible)")
        if not abs(phys["g"] - self.g_nominal) <= self.g_tolerance * self.g_nominal:
            out.append(f"g = {phys['g']:.4g} m/s^2 is more than {self.g_tolerance:.0%} away from "
                       f"{self.g_nominal}")
        bad = [f"u{j + 1}" for j in range(3) if not np.isfinite(self.nmse_[j])]
        if bad:
            out.append(f"training nMSE is not finite for {', '.join(bad)}")
        return out

    def predict(self, X) -> np.ndarray:
        """Predicted joint forces (N, 3) for ``X = [q, dq, ddq]``."""
        from robolearn.spinbot.features import feature_matrix

        q, dq, ddq = split_X(X, 3)
        return feature_matrix(q, dq, ddq) @ self.coef_

    def confidence_intervals(self, z: float = Z95) -> dict[str, tuple[float, float]]:
        """Normal-approximation intervals (default 95%) for m1, m2, g."""
        se = self.physical_std_errors_
        return {k: (v - z * se[k], v + z * se[k]) for k, v in self.physical_.items()}

    # the same reporting interface as the rigid-body estimators
    def parameter_dict(self) -> dict[str, float]:
        return dict(self.physical_)

    def base_parameter_dict(self) -> dict[str, float]:
        return dict(zip(THETA_NAMES, self.coef_.tolist(), strict=True))

    def std_error_dict(self) -> dict[str, float]:
        return dict(zip(THETA_NAMES, self.std_errors_.tolist(), strict=True))

    def to_dict(self) -> dict:
        """Every fitted number, JSON-ready (the ``robolearn spinbot identify --json`` object)."""
        phys = self.physical_
        return {
            "theta": self.coef_,
            "theta_names": list(THETA_NAMES),
            "m1": phys["m1"],
            "m2": phys["m2"],
            "g": phys["g"],
            "std_errors": self.std_error_dict(),
            "physical_std_errors": self.physical_std_errors_,
            "ci95": {k: list(v) for k, v in self.confidence_intervals().items()},
            "rmse": self.rmse_,
            "nmse": self.nmse_,
            "condition_number": self.condition_number_,
            "samples": self.n_samples_,
            "plausible": self.plausible_,
            "warnings": self.violations_,
        }


ESTIMATORS = {"ols": OLS, "wls": WLS, "physical": PhysicalLS, "hybrid": HybridGP, "sheet": SheetLS}
