"""Diagonal Gaussian search distribution pi(theta | omega) = N(mu, diag(sigma^2)).

The upper-level policy of episodic policy search. Sampling uses a seeded
:class:`numpy.random.Generator`; the log-likelihood gradients are given for the
mean and for three parameterisations of the spread (variance ``v = sigma^2``,
standard deviation ``sigma`` and ``log sigma``), together with the closed-form
Fisher information of each, which the natural gradient needs.

All gradient functions are pure and vectorised: ``thetas`` has shape ``(N, D)``
and the result one row per sample.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError

__all__ = [
    "PARAMETERISATIONS",
    "DiagonalGaussian",
    "FullGaussian",
    "Parameterisation",
    "cov_factor",
    "entropy_full",
    "fisher_diagonal",
    "grad_log_full_covariance",
    "grad_log_mu",
    "grad_log_spread",
    "kl_diagonal",
    "kl_full",
    "log_likelihood",
]

Parameterisation = Literal["variance", "std", "log_std"]
PARAMETERISATIONS: tuple[str, ...] = ("variance", "std", "log_std")

_LOG_2PI = float(np.log(2.0 * np.pi))


def _check_param(param: str) -> None:
    if not isinstance(param, str) or param not in PARAMETERISATIONS:
        raise ParameterError(
            "param", f"unknown parameterisation {param!r}; choose one of {PARAMETERISATIONS}"
        )


def log_likelihood(thetas: np.ndarray, mu: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """log N(theta | mu, diag(sigma^2)) for every row of ``thetas`` (shape ``(N,)``)."""
    z = (np.atleast_2d(thetas) - mu) / sigma
    return -0.5 * np.sum(z * z + _LOG_2PI, axis=1) - np.sum(np.log(sigma))


def grad_log_mu(thetas: np.ndarray, mu: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """d log pi / d mu = Sigma^-1 (theta - mu), one row per sample."""
    return (np.atleast_2d(thetas) - mu) / (sigma * sigma)


def grad_log_spread(
    thetas: np.ndarray, mu: np.ndarray, sigma: np.ndarray, param: Parameterisation = "log_std"
) -> np.ndarray:
    """Gradient of log pi with respect to the spread parameters, one row per sample.

    ``variance`` (v = sigma^2, the diagonal of Sigma):
        d/dv = 1/2 (-1/v + (theta - mu)^2 / v^2), the diagonal of
        1/2 (-Sigma^-1 + Sigma^-1 (theta - mu)(theta - mu)^T Sigma^-1);

    ``std``: d/dsigma = -1/sigma + (theta - mu)^2 / sigma^3;
    ``log_std``: d/dlog sigma = -1 + (theta - mu)^2 / sigma^2.
    """
    _check_param(param)
    d2 = (np.atleast_2d(thetas) - mu) ** 2
    if param == "variance":
        v = sigma * sigma
        return 0.5 * (-1.0 / v + d2 / (v * v))
    if param == "std":
        return -1.0 / sigma + d2 / sigma**3
    return -1.0 + d2 / (sigma * sigma)


def grad_log_full_covariance(theta: np.ndarray, mu: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """d log N(theta | mu, Sigma) / d Sigma for a full covariance (one sample).

    Returns the matrix 1/2 (-Sigma^-1 + Sigma^-1 d d^T Sigma^-1), d = theta - mu,
    i.e. the gradient treating the entries of Sigma as independent (the symmetric
    form used in the course).
    """
    inv = np.linalg.inv(cov)
    a = inv @ (np.asarray(theta, float) - mu)
    return 0.5 * (-inv + np.outer(a, a))


def fisher_diagonal(sigma: np.ndarray, param: Parameterisation = "log_std") -> np.ndarray:
    """Closed-form Fisher information of (mu, spread) for a diagonal Gaussian.

    The Fisher matrix is diagonal for a diagonal Gaussian; returned is its diagonal,
    length ``2 D``: first ``1/sigma^2`` (the mean block, Sigma^-1), then the spread
    block: ``1/(2 v^2)`` for the variance, ``2/sigma^2`` for the std and ``2`` for log sigma.
    """
    _check_param(param)
    sigma = np.asarray(sigma, float)
    mean_block = 1.0 / (sigma * sigma)
    if param == "variance":
        spread = 0.5 / sigma**4
    elif param == "std":
        spread = 2.0 / (sigma * sigma)
    else:
        spread = np.full_like(sigma, 2.0)
    return np.concatenate([mean_block, spread])


def kl_diagonal(
    mu0: np.ndarray, sigma0: np.ndarray, mu1: np.ndarray, sigma1: np.ndarray
) -> float:
    """KL(N(mu0, diag sigma0^2) || N(mu1, diag sigma1^2)) in closed form."""
    r = (sigma0 / sigma1) ** 2
    return float(0.5 * np.sum(r + (mu1 - mu0) ** 2 / sigma1**2 - 1.0 - np.log(r)))


class DiagonalGaussian:
    """N(mu, diag(sigma^2)) with its own seeded generator.

    Parameters
    ----------
    mu : array_like, shape (D,)
        Mean.
    sigma : float or array_like, shape (D,)
        Standard deviation per dimension (broadcast from a scalar), > 0.
    seed : int or numpy.random.Generator
        Source of the samples.
    """

    def __init__(self, mu, sigma, seed: int | np.random.Generator = 0) -> None:
        mu = np.array(validate.array("mu", mu, finite=False), dtype=float).reshape(-1)
        if mu.size == 0 or not np.all(np.isfinite(mu)):
            raise ParameterError("mu", "must be a non-empty finite vector")
        sigma = validate.array("sigma", sigma, finite=False)
        if sigma.size not in (1, mu.size) or (sigma.size > 1 and sigma.ndim > 1):
            raise ParameterError("sigma", f"needs one value or one per dimension ({mu.size}), got "
                                 f"shape {sigma.shape}")
        sigma = np.broadcast_to(sigma.reshape(-1), mu.shape).copy()
        if not np.all(np.isfinite(sigma)) or np.any(sigma <= 0):
            raise ParameterError("sigma", "must be finite and > 0 in every dimension")
        self.mu = mu
        self.sigma = sigma
        self.rng = np.random.default_rng(
            seed if isinstance(seed, np.random.Generator) else validate.seed("seed", seed))

    @property
    def dim(self) -> int:
        return self.mu.size

    @property
    def cov(self) -> np.ndarray:
        """The covariance matrix Sigma = diag(sigma^2)."""
        return np.diag(self.sigma**2)

    def sample(self, n: int) -> np.ndarray:
        """Draw ``n`` parameter vectors, shape ``(n, D)``."""
        n = validate.positive_int("n", n)
        validate.check_memory("n", 2 * n * self.dim * 8, f"{n} samples")
        eps = self.rng.standard_normal((n, self.dim))
        return self.mu + self.sigma * eps

    def _thetas(self, thetas) -> np.ndarray:
        """``thetas`` checked: finite, shape ``(D,)`` or ``(N, D)``."""
        arr = validate.array("thetas", thetas, ndim=(1, 2))
        if arr.shape[-1] != self.dim:
            raise ParameterError("thetas", f"must have shape (N, {self.dim}) or ({self.dim},), "
                                 f"got {arr.shape}")
        return arr

    def log_likelihood(self, thetas: np.ndarray) -> np.ndarray:
        return log_likelihood(self._thetas(thetas), self.mu, self.sigma)

    def grad_log_mu(self, thetas: np.ndarray) -> np.ndarray:
        return grad_log_mu(self._thetas(thetas), self.mu, self.sigma)

    def grad_log_spread(
        self, thetas: np.ndarray, param: Parameterisation = "log_std"
    ) -> np.ndarray:
        _check_param(param)
        return grad_log_spread(self._thetas(thetas), self.mu, self.sigma, param)

    def fisher(self, param: Parameterisation = "log_std") -> np.ndarray:
        return fisher_diagonal(self.sigma, param)


def kl_full(mu0: np.ndarray, cov0: np.ndarray, mu1: np.ndarray, cov1: np.ndarray) -> float:
    """KL(N(mu0, cov0) || N(mu1, cov1)) in closed form (full covariances)."""
    dim = mu0.size
    l1 = np.linalg.cholesky(cov1)
    a = np.linalg.solve(l1, np.linalg.cholesky(cov0))
    d = np.linalg.solve(l1, mu1 - mu0)
    logdet = 2.0 * (np.sum(np.log(np.diag(l1))) - np.sum(np.log(np.diag(np.linalg.cholesky(cov0)))))
    return float(0.5 * (np.sum(a * a) + d @ d - dim + logdet))


def entropy_full(cov: np.ndarray) -> float:
    """Differential entropy of N(., cov): D/2 log(2 pi e) + 1/2 log det cov."""
    dim = cov.shape[0]
    return float(0.5 * dim * (1.0 + _LOG_2PI) + np.sum(np.log(np.diag(np.linalg.cholesky(cov)))))


class FullGaussian:
    """N(mu, Sigma) with a full covariance and its own seeded generator.

    Samples are ``mu + z L^T`` with ``L`` the Cholesky factor of Sigma and ``z`` standard
    normal draws of the generator; :attr:`sigma` is ``sqrt(diag Sigma)``.
    """

    def __init__(self, mu, sigma, seed: int | np.random.Generator = 0) -> None:
        diag = DiagonalGaussian(mu, sigma, seed)
        self.mu = diag.mu
        self.cov = np.diag(diag.sigma**2)
        self.rng = diag.rng

    @property
    def dim(self) -> int:
        return self.mu.size

    @property
    def sigma(self) -> np.ndarray:
        return np.sqrt(np.diag(self.cov))

    def sample(self, n: int) -> np.ndarray:
        n = validate.positive_int("n", n)
        validate.check_memory("n", 2 * n * self.dim * 8, f"{n} samples")
        z = self.rng.standard_normal((n, self.dim))
        return self.mu + z @ cov_factor(self.cov).T


def cov_factor(cov: np.ndarray) -> np.ndarray:
    """A factor L with L L^T = cov: Cholesky, or for a singular (collapsed) covariance the
    symmetric square root with negative round-off eigenvalues set to 0."""
    try:
        return np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        vals, vecs = np.linalg.eigh(0.5 * (cov + cov.T))
        return vecs * np.sqrt(np.maximum(vals, 0.0))
