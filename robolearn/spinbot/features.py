"""The sheet's linear-in-parameters Spinbot model and its least-squares fit.

Per sample the inverse dynamics are ``u = Phi(q, dq, ddq) theta`` with
``theta = [m1 + m2, m2, g (m1 + m2)]`` and

    Phi = [[ddq1, 0,                          1],
           [0,    2 dq3 dq2 q3 + q3^2 ddq2,   0],
           [0,    ddq3 - q3 dq2^2,            0]].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robolearn.dataset import TorqueDataset
from robolearn.errors import DataFormatError

THETA_NAMES = ("m1+m2", "m2", "g(m1+m2)")
G_NOMINAL = 9.81
G_TOLERANCE = 0.05  # relative deviation of g that makes an estimate implausible
Z95 = 1.959963984540054  # two-sided 95% normal quantile


def feature_matrix(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
    """Per-sample features, shape (N, 3 joints, 3 parameters)."""
    n = q.shape[0]
    phi = np.zeros((n, 3, 3))
    phi[:, 0, 0] = ddq[:, 0]
    phi[:, 0, 2] = 1.0
    phi[:, 1, 1] = 2 * dq[:, 2] * dq[:, 1] * q[:, 2] + q[:, 2] ** 2 * ddq[:, 1]
    phi[:, 2, 1] = ddq[:, 2] - q[:, 2] * dq[:, 1] ** 2
    return phi


def stacked_features(ds: TorqueDataset) -> tuple[np.ndarray, np.ndarray]:
    """The 3N x 3 matrix Phi (rows sample-major: u1, u2, u3 of sample 0, ...) and u (3N,)."""
    if ds.n_joints != 3:
        raise DataFormatError("<dataset>", f"the Spinbot has 3 joints, the data set has {ds.n_joints}")
    return feature_matrix(ds.q, ds.dq, ds.ddq).reshape(-1, 3), ds.u.reshape(-1)


@dataclass
class SheetFit:
    """Result of :func:`fit_sheet_model`. All arrays are plain numpy."""

    theta: np.ndarray
    covariance: np.ndarray
    n_samples: int
    condition_number: float
    rmse: np.ndarray
    nmse: np.ndarray
    warnings: list[str] = field(default_factory=list)

    @property
    def std_errors(self) -> np.ndarray:
        return np.sqrt(np.diag(self.covariance))

    @property
    def physical(self) -> dict[str, float]:
        """m1, m2 and g implied by theta."""
        t = self.theta
        return {"m1": t[0] - t[1], "m2": t[1], "g": t[2] / t[0]}

    def physical_std_errors(self) -> dict[str, float]:
        """Delta-method standard errors of m1, m2, g."""
        t = self.theta
        jac = np.array([
            [1.0, -1.0, 0.0],
            [0.0, 1.0, 0.0],
            [-t[2] / t[0] ** 2, 0.0, 1.0 / t[0]],
        ])
        cov = jac @ self.covariance @ jac.T
        return dict(zip(("m1", "m2", "g"), np.sqrt(np.diag(cov)), strict=True))

    def confidence_intervals(self, z: float = Z95) -> dict[str, tuple[float, float]]:
        """Normal-approximation intervals (default 95%) for m1, m2, g."""
        se = self.physical_std_errors()
        return {k: (v - z * se[k], v + z * se[k]) for k, v in self.physical.items()}

    @property
    def plausible(self) -> bool:
        return not self.warnings

    def predict(self, ds: TorqueDataset) -> np.ndarray:
        """Predicted torques (N, 3) for the samples of ``ds``."""
        return feature_matrix(ds.q, ds.dq, ds.ddq) @ self.theta

    def to_dict(self) -> dict:
        phys = self.physical
        return {
            "theta": self.theta,
            "theta_names": list(THETA_NAMES),
            "m1": phys["m1"],
            "m2": phys["m2"],
            "g": phys["g"],
            "std_errors": dict(zip(THETA_NAMES, self.std_errors, strict=True)),
            "physical_std_errors": self.physical_std_errors(),
            "ci95": {k: list(v) for k, v in self.confidence_intervals().items()},
            "rmse": self.rmse,
            "nmse": self.nmse,
            "condition_number": self.condition_number,
            "samples": self.n_samples,
            "plausible": self.plausible,
            "warnings": self.warnings,
        }


def nmse(u: np.ndarray, u_hat: np.ndarray) -> np.ndarray:
    """Per-joint normalised MSE: mean squared error over the variance of the measurement."""
    var = np.var(u, axis=0)
    mse = np.mean((u - u_hat) ** 2, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(var > 0, mse / np.where(var > 0, var, 1.0), np.inf * (mse > 0))


def fit_sheet_model(ds: TorqueDataset) -> SheetFit:
    """Least-squares fit of theta = [m1+m2, m2, g(m1+m2)] (SVD-based ``lstsq``).

    The covariance is the sandwich (heteroscedasticity-consistent) estimate
    ``(Phi^T Phi)^-1 Phi^T Omega Phi (Phi^T Phi)^-1`` with ``Omega`` holding each
    joint's residual variance, since the three joints' noise differs in scale
    and unit.
    """
    phi, u = stacked_features(ds)
    n = ds.n_samples
    if n < 2:
        raise DataFormatError("<dataset>", f"need at least 2 samples to fit 3 parameters, got {n}")
    theta, _, rank, sv = np.linalg.lstsq(phi, u, rcond=None)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    residual = (u - phi @ theta).reshape(n, 3)
    dof = max(3 * n - 3, 1)
    joint_var = np.sum(residual**2, axis=0) / dof * 3  # per-joint residual variance
    pinv_normal = np.linalg.pinv(phi.T @ phi)
    weights = np.tile(joint_var, n)
    meat = phi.T @ (phi * weights[:, None])
    cov = pinv_normal @ meat @ pinv_normal
    u_hat = (phi @ theta).reshape(n, 3)
    fit = SheetFit(
        theta=theta,
        covariance=cov,
        n_samples=n,
        condition_number=cond,
        rmse=np.sqrt(np.mean((ds.u - u_hat) ** 2, axis=0)),
        nmse=nmse(ds.u, u_hat),
    )
    if rank < 3:
        fit.warnings.append(
            f"features are rank deficient (rank {rank} < 3): some parameters are not identifiable"
        )
    phys = fit.physical
    if phys["m1"] < 0:
        fit.warnings.append(f"m1 = {phys['m1']:.4g} kg is negative (physically implausible)")
    if phys["m2"] < 0:
        fit.warnings.append(f"m2 = {phys['m2']:.4g} kg is negative (physically implausible)")
    if not abs(phys["g"] - G_NOMINAL) <= G_TOLERANCE * G_NOMINAL:
        fit.warnings.append(
            f"g = {phys['g']:.4g} m/s^2 is more than {G_TOLERANCE:.0%} away from {G_NOMINAL}"
        )
    return fit
