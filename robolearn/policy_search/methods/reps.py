"""Episodic relative-entropy policy search (REPS): a KL bound, its dual, weighted ML.

Faithful REPS (Peters et al. 2010; Deisenroth et al. 2013, sec. 2.4.2) maximises the
expected return over the sample distribution p subject to KL(p || q) <= epsilon, q the
samples' own (uniform) distribution. The solution weights the samples by
``w_i ~ exp(R_i / eta)``; the temperature eta minimises the convex dual

    g(eta) = eta epsilon + eta log(1/N sum_i exp((R_i - max R) / eta)) + max R,

and the new Gaussian is the weighted maximum-likelihood fit of the samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.policy_search import distribution as dist
from robolearn.policy_search.method import MethodConfig, SearchMethod, param
from robolearn.policy_search.registry import register

__all__ = ["REPS", "REPSConfig", "reps_dual", "reps_temperature", "reps_weights"]

#: Spread choices: the covariance REPS re-estimates.
COVARIANCES = ("full", "diagonal", "fixed")


@dataclass(frozen=True)
class REPSConfig(MethodConfig):
    """Episodic REPS: KL bound on the sample weights, weighted ML of mean and covariance."""

    epsilon: float = param(0.5, "KL bound per iteration (REPS: on the sample weights)",
                           check="positive")
    covariance: str = param("full", "covariance REPS re-estimates: full, diagonal or fixed "
                            "(the mean only)", check="choice", choices=COVARIANCES)
    centre: str = param("old", "mean the covariance is fitted around: new (faithful weighted "
                        "ML) or old (the step direction stays in the spread)", check="choice",
                        choices=("new", "old"))
    spread_floor: float = param(0.6, "lower bound on every coordinate's spread, a fraction of "
                                "the spread of the previous iteration (0: none)", check="unit")

    def min_samples(self) -> tuple[int, str]:
        return 2, "method reps"

    def label(self) -> str:
        return f"REPS, KL<={self.epsilon:g}, {self.covariance} covariance"


def reps_dual(eta: float, returns: np.ndarray, epsilon: float) -> float:
    """The REPS dual g(eta) (see the module docstring), stable for any return scale."""
    r = np.asarray(returns, float)
    hi = r.max()
    z = (r - hi) / eta
    return float(eta * epsilon + eta * (np.log(np.mean(np.exp(z)))) + hi)


def _dual_slope(log_eta: float, adv: np.ndarray, epsilon: float) -> float:
    # d g / d eta = epsilon + log mean exp(A/eta) - sum p A / eta  (A = R - max R <= 0)
    eta = math.exp(log_eta)
    z = adv / eta
    e = np.exp(z)
    p = e / e.sum()
    return float(epsilon + math.log(e.mean()) - p @ z)


def reps_temperature(returns: np.ndarray, epsilon: float) -> float:
    """The eta minimising the dual: KL(weights || uniform) = epsilon (root of g').

    The slope rises from ``epsilon - log(N / k)`` (k: ties at the maximum) at eta -> 0 to
    ``epsilon`` at eta -> inf, so it has one root when ``epsilon < log(N / k)``; otherwise
    every weight sits on the best samples and the returned eta is tiny (1e-300 x scale).
    """
    r = validate.array("returns", returns, min_size=1)
    epsilon = validate.positive("epsilon", epsilon)
    adv = r - r.max()
    scale = float(np.max(-adv))
    if scale == 0.0:
        return math.inf  # all returns equal: uniform weights
    k = int(np.sum(adv == 0.0))
    if epsilon >= math.log(r.size / k):
        return scale * 1e-300
    lo, hi = math.log(scale) - 5.0, math.log(scale) + 5.0
    while _dual_slope(lo, adv, epsilon) > 0:
        lo -= 5.0
    while _dual_slope(hi, adv, epsilon) < 0:
        hi += 5.0
    return math.exp(brentq(_dual_slope, lo, hi, args=(adv, epsilon), xtol=1e-14, rtol=1e-14,
                           maxiter=500))


def reps_weights(returns: np.ndarray, epsilon: float) -> np.ndarray:
    """The REPS sample weights (sum 1) at the dual's temperature; non-finite returns get 0."""
    r = validate.array("returns", returns, min_size=1, finite=False)
    ok = np.isfinite(r)
    if not ok.any():
        raise ParameterError("returns", "no finite return to weight")
    w = np.zeros(r.shape)
    eta = reps_temperature(r[ok], epsilon)
    adv = r[ok] - r[ok].max()
    e = np.exp(adv / eta) if math.isfinite(eta) else np.ones(adv.shape)
    w[ok] = e / e.sum()
    return w


@register
class REPS(SearchMethod):
    """Episodic REPS with a full (or diagonal, or fixed) Gaussian search distribution.

    Each iteration solves the dual for eta (:func:`reps_temperature`), weights the
    samples with w_i ~ exp(R_i / eta) (their KL to the uniform weights is epsilon) and
    fits the new mean by weighted maximum likelihood, ``mu = sum w theta``. The
    covariance is ``sum w (theta - c)(theta - c)^T`` with c the new mean (``centre
    new``, faithful) or the old one (``centre old``). REPS is invariant to the scale and
    offset of the returns (eta scales with them).

    Why the adapted defaults (measured on the course throw, see docs/policy_search.md):
    the good throws lie ~2000 units from mu_0 = 0 with sigma_0 = 10, so the spread must
    grow by ~40x before it shrinks. The faithful fit around the new mean can only
    shrink the spread; the fit around the old mean keeps the step just taken inside the
    spread (as CMA-ES's rank-mu update does) and so widens it along the path, and the
    spread floor (a fraction of the previous spread) stops a 25-sample fit in 10
    dimensions from collapsing it in one iteration.
    """

    name = "reps"
    rank = 50
    Config = REPSConfig
    config: REPSConfig

    def _distribution(self, mu0, sigma0, seed) -> dist.FullGaussian:
        return dist.FullGaussian(mu0, sigma0, seed)

    def weights(self, returns: np.ndarray) -> np.ndarray:
        """The REPS weights of a batch of returns (sum 1)."""
        return reps_weights(returns, self.config.epsilon)

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        c, d = self.config, self.dist
        if not np.isfinite(returns).any():
            return
        w = self.weights(returns)
        mu_old, cov_old = d.mu, d.cov
        mu = w @ thetas
        if c.covariance != "fixed":
            dev = thetas - (mu if c.centre == "new" else mu_old)
            cov = (dev * w[:, None]).T @ dev
            if c.covariance == "diagonal":
                cov = np.diag(np.diag(cov))
            cov = 0.5 * (cov + cov.T)
            if c.spread_floor > 0:
                cov = _floor_spread(cov, c.spread_floor * np.sqrt(np.diag(cov_old)))
            d.cov = cov
        d.mu = mu


def _floor_spread(cov: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """``cov`` rescaled so that no eigen-direction's spread is below the smallest floor and
    no coordinate's below its floor (a positive-definite result)."""
    vals, vecs = np.linalg.eigh(cov)
    vals = np.maximum(vals, float(np.min(floor)) ** 2)
    cov = (vecs * vals) @ vecs.T
    s = np.sqrt(np.diag(cov))
    k = np.maximum(floor / s, 1.0)
    return cov * np.outer(k, k)
