"""The course sheet's Spinbot model: its features and their least squares, :class:`SheetLS`.

Per sample the sheet writes the inverse dynamics as ``u = Phi(q, dq, ddq) theta`` with
``theta = [m1 + m2, m2, g (m1 + m2)]`` and

    Phi = [[ddq1, 0,                          1],
           [0,    2 dq3 dq2 q3 + q3^2 ddq2,   0],
           [0,    ddq3 - q3 dq2^2,            0]].

``robolearn spinbot identify`` and ``robolearn identify --model spinbot --method sheet``
both run :class:`SheetLS`; its plausibility rules are the sheet's own (masses >= 0,
g within 5 % of 9.81).
"""

from __future__ import annotations

import numpy as np

from robolearn import validate
from robolearn.dataset import TorqueDataset
from robolearn.errors import DataFormatError, ParameterError
from robolearn.identification.base import EstimatorBase, check_U, split_X
from robolearn.identification.metrics import nmse
from robolearn.spinbot.model import G

__all__ = [
    "G_NOMINAL",
    "G_TOLERANCE",
    "THETA_NAMES",
    "Z95",
    "SheetLS",
    "feature_matrix",
    "fit_sheet_model",
    "physical_std_errors",
    "std_errors",
]

THETA_NAMES = ("m1+m2", "m2", "g(m1+m2)")
#: The gravity a plausible estimate is compared with: the model's own.
G_NOMINAL = G
G_TOLERANCE = 0.05  # relative deviation of g that makes an estimate implausible
Z95 = 1.959963984540054  # two-sided 95% normal quantile


def feature_matrix(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
    """Per-sample features, shape (N, 3 joints, 3 parameters)."""
    q, dq, ddq = (validate.array(name, a, shape=(None, 3))
                  for name, a in (("q", q), ("dq", dq), ("ddq", ddq)))
    if not q.shape == dq.shape == ddq.shape:
        raise ParameterError("dq", f"q, dq and ddq differ in shape: {q.shape}, {dq.shape}, {ddq.shape}")
    n = q.shape[0]
    phi = np.zeros((n, 3, 3))
    phi[:, 0, 0] = ddq[:, 0]
    phi[:, 0, 2] = 1.0
    phi[:, 1, 1] = 2 * dq[:, 2] * dq[:, 1] * q[:, 2] + q[:, 2] ** 2 * ddq[:, 1]
    phi[:, 2, 1] = ddq[:, 2] - q[:, 2] * dq[:, 1] ** 2
    return phi


def std_errors(covariance: np.ndarray) -> np.ndarray:
    """Square roots of a covariance's diagonal, a round-off negative variance read as 0.

    A covariance is positive semidefinite; a slightly negative diagonal entry is
    round-off (e.g. of ``J C J^T`` for a nearly exact fit), and its standard error is
    0, not ``nan``.
    """
    return np.sqrt(np.clip(np.diag(covariance), 0.0, None))


def physical_std_errors(theta: np.ndarray, covariance: np.ndarray) -> dict[str, float]:
    """Delta-method standard errors of m1, m2 and g implied by ``theta`` and its covariance."""
    t = theta
    with np.errstate(divide="ignore", invalid="ignore"):
        jac = np.array([[1.0, -1.0, 0.0], [0.0, 1.0, 0.0], [-t[2] / t[0] ** 2, 0.0, 1.0 / t[0]]])
        cov = jac @ covariance @ jac.T
    return dict(zip(("m1", "m2", "g"), std_errors(cov).tolist(), strict=True))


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

    def fit(self, X: np.ndarray, U: np.ndarray) -> SheetLS:
        for name in ("g_nominal", "g_tolerance"):
            validate.positive(name, getattr(self, name))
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
        self.n_features_in_ = 9
        residual = (u - phi @ theta).reshape(n, 3)
        dof = max(3 * n - 3, 1)
        joint_var = np.sum(residual**2, axis=0) / dof * 3  # per-joint residual variance
        pinv_normal = np.linalg.pinv(phi.T @ phi)
        meat = phi.T @ (phi * np.tile(joint_var, n)[:, None])
        self.covariance_ = pinv_normal @ meat @ pinv_normal
        self.std_errors_ = std_errors(self.covariance_)
        u_hat = (phi @ theta).reshape(n, 3)
        self.rmse_ = np.sqrt(np.mean((U - u_hat) ** 2, axis=0))
        self.nmse_ = nmse(U, u_hat)
        t = theta
        with np.errstate(divide="ignore", invalid="ignore"):
            self.physical_ = {"m1": float(t[0] - t[1]), "m2": float(t[1]), "g": float(t[2] / t[0])}
        self.physical_std_errors_ = physical_std_errors(t, self.covariance_)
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

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Predicted joint forces (N, 3) for ``X = [q, dq, ddq]``."""
        self.check_fitted()
        q, dq, ddq = split_X(X, 3)
        return feature_matrix(q, dq, ddq) @ self.coef_

    def confidence_intervals(self, z: float = Z95) -> dict[str, tuple[float, float] | None]:
        """Normal-approximation intervals (default 95%) for m1, m2, g.

        ``None`` for every parameter of a rank-deficient fit (its pseudo-inverse covariance
        is no sampling covariance: all-zero or constant data would get zero-width
        intervals), and for a parameter whose standard error is not finite;
        :attr:`ci_unavailable_` says why.
        """
        z = validate.positive("z", z)
        se = self.physical_std_errors_
        if self.rank_ < 3:
            return dict.fromkeys(self.physical_)
        return {k: (v - z * se[k], v + z * se[k]) if np.isfinite(se[k]) and np.isfinite(v) else None
                for k, v in self.physical_.items()}

    @property
    def ci_unavailable_(self) -> str | None:
        """Why :meth:`confidence_intervals` reports no interval (None when it does)."""
        if self.rank_ < 3:
            return (f"the features are rank deficient (rank {self.rank_} < 3): the parameters are "
                    "not identified by these data, so no interval is reported")
        if not all(v is not None for v in self.confidence_intervals().values()):
            return "a standard error is not finite"
        return None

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
            "ci95": {k: None if v is None else list(v)
                     for k, v in self.confidence_intervals().items()},
            "ci95_unavailable": self.ci_unavailable_,
            "rmse": self.rmse_,
            "nmse": self.nmse_,
            "condition_number": self.condition_number_,
            "samples": self.n_samples_,
            "plausible": self.plausible_,
            "warnings": self.violations_,
        }


def fit_sheet_model(ds: TorqueDataset) -> SheetLS:
    """:class:`SheetLS` fitted on a Spinbot data set (3 joints)."""
    validate.instance("ds", ds, TorqueDataset)
    if ds.n_joints != 3:
        raise DataFormatError("<dataset>", f"the Spinbot has 3 joints, the data set has {ds.n_joints}")
    return SheetLS().fit(ds.X, ds.u)
