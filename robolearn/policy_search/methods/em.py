"""EM-style policy search: reward-weighted maximum likelihood."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn import validate
from robolearn.policy_search.method import MethodConfig, SearchMethod, param
from robolearn.policy_search.registry import register

__all__ = ["EMConfig", "RewardWeightedML", "exponential_weights"]


@dataclass(frozen=True)
class EMConfig(MethodConfig):
    """Reward-weighted maximum likelihood (EM) with the exponential transformation."""

    temperature: float = param(7.0, "lambda of the exponential reward transformation",
                               check="positive")
    learn_sigma: bool = param(False, "also re-estimate sigma (collapses it on the throw task)",
                              check="bool")
    sigma_min: float = param(0.1, "lower bound on a learned sigma", check="non_negative",
                             needs="learn_sigma")

    def min_samples(self) -> tuple[int, str]:
        return 2, "method em"

    def label(self) -> str:
        return f"EM / reward-weighted ML, lambda={self.temperature:g}"


def exponential_weights(returns: np.ndarray, temperature: float) -> np.ndarray:
    """w_i = exp(lambda (R_i - max R) / (max R - min R)), normalised to sum 1.

    Non-finite returns get weight 0 (all non-finite: uniform weights).
    """
    r = validate.array("returns", returns, min_size=1, finite=False)
    ok = np.isfinite(r)
    if not ok.any():
        return np.full(r.shape, 1.0 / r.size)
    hi, lo = r[ok].max(), r[ok].min()
    span = hi - lo
    z = (r - hi) / span if span > 0 else np.zeros_like(r)
    w = np.where(ok, np.exp(temperature * np.where(ok, z, 0.0)), 0.0)
    return w / w.sum()


@register
class RewardWeightedML(SearchMethod):
    """EM-style policy search: reward-weighted maximum likelihood.

    Returns are turned into weights by the exponential transformation of the course
    (WS18/19), w_i = exp(lambda (R_i - max R) / (max R - min R)), lambda = 7, and the
    new distribution is the weighted maximum-likelihood fit:
    mu = sum w theta / sum w, sigma^2 = sum w (theta - mu)^2 / sum w (per dimension,
    around the new mean), with sigma >= sigma_min. Non-finite returns get weight 0.

    With ``learn_sigma=False`` (the default) only the mean is re-estimated: with 25
    episodes in 10 dimensions the weighted variance collapses within a few iterations
    (measured on the course task: sigma at the 0.1 floor after 10 iterations and the
    return stuck near -1.95e5), while the mean-only update keeps exploring.
    """

    name = "em"
    rank = 30
    Config = EMConfig
    config: EMConfig

    def weights(self, returns: np.ndarray) -> np.ndarray:
        """Normalised exponential weights of the returns (sum 1)."""
        return exponential_weights(returns, self.config.temperature)

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        w = self.weights(returns)
        mu = w @ thetas
        if self.config.learn_sigma:
            var = w @ (thetas - mu) ** 2
            self.dist.sigma = np.maximum(np.sqrt(var), self.config.sigma_min)
        self.dist.mu = mu
