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
from robolearn.identification.metrics import nmse  # noqa: F401 - the one nMSE, re-exported
from robolearn.identification.sheet import G_NOMINAL, G_TOLERANCE, THETA_NAMES, Z95, SheetLS  # noqa: F401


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
    """The result of :func:`fit_sheet_model`: a plain-data view of a fitted
    :class:`~robolearn.identification.sheet.SheetLS` (the one implementation)."""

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


def fit_sheet_model(ds: TorqueDataset) -> SheetFit:
    """Least-squares fit of theta = [m1+m2, m2, g(m1+m2)]: :class:`SheetLS` on a data set."""
    if ds.n_joints != 3:
        raise DataFormatError("<dataset>", f"the Spinbot has 3 joints, the data set has {ds.n_joints}")
    est = SheetLS().fit(ds.X, ds.u)
    return SheetFit(
        theta=est.coef_,
        covariance=est.covariance_,
        n_samples=est.n_samples_,
        condition_number=est.condition_number_,
        rmse=est.rmse_,
        nmse=est.nmse_,
        warnings=list(est.violations_),
    )
