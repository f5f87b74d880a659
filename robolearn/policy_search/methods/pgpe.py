"""PGPE: policy gradients with parameter-based exploration (Sehnke et al. 2010).

Symmetric sampling: every perturbation ``e ~ N(0, diag sigma^2)`` is evaluated at
``mu + e`` and ``mu - e``. With r+ and r- the two returns and b a baseline, the
symmetric likelihood-ratio estimates are

    g_mu    = 1/P sum_p e_p (r+_p - r-_p) / (2 sigma^2),
    g_sigma = 1/P sum_p ((r+_p + r-_p)/2 - b) (e_p^2 - sigma^2) / sigma^3,

(:func:`symmetric_gradient`). The mean's is unbiased for any objective that is linear
in theta, and the difference removes the return's offset without a baseline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.policy_search.method import MethodConfig, SearchMethod, param
from robolearn.policy_search.registry import register

__all__ = ["PGPE", "PGPEConfig", "symmetric_gradient"]


@dataclass(frozen=True)
class PGPEConfig(MethodConfig):
    """PGPE: symmetric sampling, reward-normalised gradient of mean and sigma."""

    alpha: float = param(0.4, "step of the mean (normalise std: in units of sigma)",
                         check="positive")
    alpha_sigma: float = param(0.3, "step of sigma (normalise std or none: of log sigma, on "
                               "standardised returns)", check="non_negative")
    normalise: str = param("none", "return normalisation of the mean's step: max (Sehnke's, by "
                           "2 max R - r+ - r-), std (by the batch's spread: steps in units of "
                           "sigma) or none (the raw returns, the course's gradient step)",
                           check="choice", choices=("max", "std", "none"))
    sigma_min: float = param(0.1, "lower bound on sigma", check="non_negative")

    def min_samples(self) -> tuple[int, str]:
        return 2, "method pgpe (a symmetric pair)"

    def label(self) -> str:
        how = {"none": "raw returns", "std": "standardised returns", "max": "Sehnke's normalisation"}
        return f"PGPE, alpha={self.alpha:g}, {how[self.normalise]}"


def symmetric_gradient(eps: np.ndarray, r_plus: np.ndarray, r_minus: np.ndarray,
                       sigma: np.ndarray, baseline: float) -> tuple[np.ndarray, np.ndarray]:
    """(g_mu, g_sigma) of the symmetric PGPE estimator (module docstring), unnormalised."""
    eps = validate.array("eps", eps, ndim=2)
    if r_plus.shape != (eps.shape[0],) or r_minus.shape != r_plus.shape:
        raise ParameterError("r_plus", f"needs one return per perturbation ({eps.shape[0]})")
    g_mu = ((r_plus - r_minus) / 2.0) @ eps / (eps.shape[0] * sigma**2)
    g_sigma = ((r_plus + r_minus) / 2.0 - baseline) @ (eps**2 - sigma**2) / (eps.shape[0] * sigma**3)
    return g_mu, g_sigma


@register
class PGPE(SearchMethod):
    """PGPE with symmetric pairs (see the module docstring).

    N episodes are N // 2 pairs ``mu +- e``; an odd N adds ``mu`` itself, whose return
    is the sigma baseline (otherwise the batch mean). ``normalise max`` is Sehnke's
    rule, ``Delta mu = alpha sum e (r+ - r-) / (2 m - r+ - r-)`` and ``Delta sigma =
    alpha_sigma sum ((r+ + r-)/2 - b)/(m - b) (e^2 - sigma^2)/sigma`` with m the best
    return so far. ``normalise std`` (the default) divides the returns by their spread in
    the batch and steps along the natural gradient: ``mu += alpha sigma^2 g_mu`` and
    ``log sigma += alpha_sigma sigma g_sigma / 2``, so steps are in units of sigma
    whatever the return scale (the throw's returns fall from -2e5 to -10).
    """

    name = "pgpe"
    rank = 80
    Config = PGPEConfig
    config: PGPEConfig

    def _setup(self) -> None:
        self.best = -np.inf  # the best return so far (Sehnke's normalisation)

    def ask(self) -> np.ndarray:
        d = self.dist
        pairs = self.samples // 2
        eps = d.rng.standard_normal((pairs, d.dim)) * d.sigma
        rows = [d.mu + eps, d.mu - eps]
        if self.samples % 2:
            rows.append(d.mu[None, :])
        return np.vstack(rows)

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        c, d = self.config, self.dist
        pairs = self.samples // 2
        eps = (thetas[:pairs] - thetas[pairs:2 * pairs]) / 2.0  # what was asked, exactly rebuilt
        rp, rm = returns[:pairs], returns[pairs:2 * pairs]
        if not (np.isfinite(rp).all() and np.isfinite(rm).all()):
            return
        base = float(returns[-1]) if self.samples % 2 else float(np.mean(returns))
        if not np.isfinite(base):
            base = float(np.mean(np.concatenate([rp, rm])))
        self.best = max(self.best, float(np.max(returns[np.isfinite(returns)])))
        sig = d.sigma
        if c.normalise == "max":
            m = self.best
            den_mu = np.where(2 * m - rp - rm > 0, 2 * m - rp - rm, np.inf)
            d_mu = c.alpha * np.sum(eps * ((rp - rm) / den_mu)[:, None], axis=0)
            den_s = m - base if m - base > 0 else np.inf
            d_sig = c.alpha_sigma * np.sum((((rp + rm) / 2 - base) / den_s)[:, None]
                                           * (eps**2 - sig**2) / sig, axis=0)
            d.sigma = np.maximum(sig + d_sig, c.sigma_min)
        else:
            spread = np.std(returns[np.isfinite(returns)])
            if not spread > 0:
                return
            g_mu, g_sig = symmetric_gradient(eps, rp / spread, rm / spread, sig, base / spread)
            d_mu = c.alpha * sig**2 * g_mu
            if c.normalise == "none":
                d_mu = c.alpha * g_mu * spread
            d.sigma = np.maximum(sig * np.exp(c.alpha_sigma * sig * g_sig / 2.0), c.sigma_min)
        d.mu = d.mu + d_mu
