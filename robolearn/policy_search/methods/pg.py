"""Likelihood-ratio policy gradient, the course's exercise."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn.policy_search.gradients import BASELINES, likelihood_ratio_gradient
from robolearn.policy_search.method import MethodConfig, SearchMethod, param
from robolearn.policy_search.registry import register

__all__ = ["PGConfig", "PolicyGradient"]


@dataclass(frozen=True)
class PGConfig(MethodConfig):
    """Likelihood-ratio policy gradient (the course's exercise)."""

    alpha: float = param(0.1, "learning rate of the mean: mu <- mu + alpha grad / N",
                         check="positive")
    baseline: str = param("mean", "baseline subtracted from the returns", check="choice",
                          choices=BASELINES)
    learn_sigma: bool = param(False, "also learn sigma (in log sigma, on standardised returns)",
                              check="bool")
    sigma_min: float = param(0.1, "lower bound on a learned sigma", check="non_negative",
                             needs="learn_sigma")
    alpha_sigma: float = param(0.1, "step size on log sigma (standardised returns)",
                               check="positive", needs="learn_sigma")
    leave_one_out: bool = param(False, "leave-one-out baselines (exactly unbiased estimates)",
                                check="bool")

    def min_samples(self) -> tuple[int, str]:
        return (2, f"a {self.baseline} baseline") if self.baseline != "none" else (1, "")

    def label(self) -> str:
        lab = f"PG, {self.baseline} baseline, alpha={self.alpha:g}"
        if self.learn_sigma:
            lab += f", learned sigma (min {self.sigma_min:g})"
        return lab


@register
class PolicyGradient(SearchMethod):
    """Likelihood-ratio policy gradient, the course's exercise.

    ``mu <- mu + alpha * g_mu`` with g_mu = 1/N sum_i Sigma^-1 (theta_i - mu)(R_i - b).

    With ``learn_sigma`` the spread is learned in ``log sigma`` with its own step
    size ``alpha_sigma`` on returns standardised by their spread across the batch:

        log sigma <- log sigma + alpha_sigma * 1/N sum_i ((theta_i - mu)^2 / sigma^2 - 1) A_i,
        A_i = (R_i - b) / std(R),   sigma >= sigma_min.

    Why: the returns of the throwing task shrink by four orders of magnitude during
    learning (-2e5 to -10), so a raw-gradient step on sigma that is safe at the start
    does nothing later (measured: no gain over fixed sigma). The log parameterisation
    keeps sigma positive and makes the step relative; the standardisation makes it
    independent of the reward scale, so one ``alpha_sigma`` works over the whole run.
    The mean keeps the course's update. The sigma step uses the pre-update mean.
    """

    name = "pg"
    rank = 10
    Config = PGConfig
    config: PGConfig

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        d, c = self.dist, self.config
        g_mu = likelihood_ratio_gradient(
            d.grad_log_mu(thetas), returns, c.baseline, leave_one_out=c.leave_one_out
        )
        if c.learn_sigma:
            spread = np.std(returns)
            if np.isfinite(spread) and spread > 0:
                g_ls = likelihood_ratio_gradient(
                    d.grad_log_spread(thetas, "log_std"),
                    returns / spread,
                    c.baseline,
                    leave_one_out=c.leave_one_out,
                )
                d.sigma = np.maximum(d.sigma * np.exp(c.alpha_sigma * g_ls), c.sigma_min)
        d.mu = d.mu + c.alpha * g_mu
