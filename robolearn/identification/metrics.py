"""Error measures of torque predictions: the one definition of nMSE used everywhere."""

from __future__ import annotations

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError

__all__ = ["nmse", "relative_error"]


def nmse(u: np.ndarray, u_hat: np.ndarray) -> np.ndarray:
    """Normalised mean squared error per joint, ``mean((u - u_hat)^2) / var(u)``.

    A joint whose measured force is constant (zero variance) has nMSE 0 when it
    is predicted exactly and ``inf`` otherwise - never ``nan``, so that a verdict
    built on it can test ``isfinite``.
    """
    u = validate.array("u", u, ndim=(1, 2), finite=False, min_size=1)
    u_hat = validate.array("u_hat", u_hat, finite=False)
    if u.ndim == 1:
        u, u_hat = u[:, None], u_hat.reshape(-1, 1)
    if u_hat.shape != u.shape:
        raise ParameterError("u_hat", f"shape {u_hat.shape} differs from u's {u.shape}")
    var = u.var(axis=0)
    mse = ((u - u_hat) ** 2).mean(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(var > 0, mse / np.where(var > 0, var, 1.0), np.where(mse > 0, np.inf, 0.0))


def relative_error(estimate: np.ndarray, truth: np.ndarray) -> float:
    """``|estimate - truth| / |truth|`` (2-norms); ``inf`` if the estimate is not finite."""
    estimate = validate.array("estimate", estimate, finite=False)
    truth = validate.array("truth", truth)
    if estimate.shape != truth.shape:
        raise ParameterError("estimate", f"shape {estimate.shape} differs from truth's {truth.shape}")
    if not np.all(np.isfinite(estimate)):
        return float("inf")
    scale = np.linalg.norm(truth)
    return float(np.linalg.norm(estimate - truth) / (scale if scale > 0 else 1.0))
