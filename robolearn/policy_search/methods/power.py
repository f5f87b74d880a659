"""PoWER: policy learning by weighting exploration with the returns (Kober & Peters 2009).

The episodic form with a Gaussian over the parameters: the new mean and per-dimension
variance are the reward-weighted averages of the explorations ``theta_i - mu`` of the
best rollouts seen so far (PoWER's importance sampler: a reuse buffer of the ``elite``
best samples, from any iteration):

    mu    <- mu + sum_i w_i (theta_i - mu) / sum_i w_i,
    var_k <- sum_i w_i (theta_ik - mu_k)^2 / sum_i w_i      (mu: the old mean).

PoWER needs positive weights of the returns; the throw's returns are negative and
span five orders of magnitude, so the weights are the exponential transformation
``w_i = exp(lambda (R_i - max R) / (max R - min R))`` over the buffer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn.policy_search.method import MethodConfig, SearchMethod, param
from robolearn.policy_search.methods.em import exponential_weights
from robolearn.policy_search.registry import register

__all__ = ["PoWER", "PoWERConfig", "power_update"]


@dataclass(frozen=True)
class PoWERConfig(MethodConfig):
    """PoWER: importance-sampled reward-weighted mean and per-dimension variance."""

    elite: int = param(10, "best samples (of any iteration) the update reuses", check="count")
    temperature: float = param(7.0, "lambda of the exponential reward transformation",
                               check="positive")
    learn_sigma: bool = param(True, "also re-estimate the per-dimension variance", check="bool")
    spread_floor: float = param(0.9, "lower bound on every coordinate's spread, a fraction of "
                                "the spread of the previous iteration (0: none)", check="unit",
                                needs="learn_sigma")

    def min_samples(self) -> tuple[int, str]:
        return 2, "method power"

    def label(self) -> str:
        return f"PoWER, {self.elite} best reused, lambda={self.temperature:g}"


def power_update(mu: np.ndarray, thetas: np.ndarray, weights: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """PoWER's mean and per-dimension variance from weighted explorations around ``mu``."""
    w = weights / weights.sum()
    dev = thetas - mu
    return mu + w @ dev, w @ dev**2


@register
class PoWER(SearchMethod):
    """PoWER with a reuse buffer of the ``elite`` best samples (see the module docstring).

    Why the defaults (measured on the course throw): the variance around the *old* mean
    is PoWER's own rule, and it widens the spread along the direction that the elite
    samples lie in, which is what the far-away optimum needs; the spread floor (a
    fraction of the previous spread) stops ten elite samples in ten dimensions from
    collapsing it.
    """

    name = "power"
    rank = 70
    Config = PoWERConfig
    config: PoWERConfig

    def _setup(self) -> None:
        d = self.dist.dim
        self._elite_thetas = np.empty((0, d))
        self._elite_returns = np.empty(0)

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        c, d = self.config, self.dist
        ok = np.isfinite(returns)
        th = np.vstack([self._elite_thetas, thetas[ok]])
        r = np.concatenate([self._elite_returns, returns[ok]])
        if r.size == 0:
            return
        best = np.argsort(-r, kind="stable")[: c.elite]
        self._elite_thetas, self._elite_returns = th[best], r[best]
        w = exponential_weights(self._elite_returns, c.temperature)
        mu, var = power_update(d.mu, self._elite_thetas, w)
        if c.learn_sigma:
            d.sigma = np.maximum(np.sqrt(var), c.spread_floor * d.sigma)
        d.mu = mu
