"""The course's policy gradient with its own sigma update, bug included (issue 30).

The course's exercise code learns the covariance with

    gradient_sigma = diag(diag(Sigma))          # overwrites the estimated gradient
    Sigma <- Sigma + alpha * gradient_sigma / N
    Sigma_kk <- max(Sigma_kk, 1)                # the lower bound on the diagonal

so the "learned" variance ignores the returns: it grows by the factor 1 + alpha / N
every iteration (x4.9 over 100 iterations at alpha 0.4 and N 25; sigma from 10 to 22).
The mean takes the course's step ``mu <- mu + alpha * grad / N`` (as :mod:`.pg`). This
variant runs that code path so that Figure 8 can show what the course's rule does,
next to the fixed sigma and this project's corrected update (``pg --learn-sigma``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn.policy_search.gradients import likelihood_ratio_gradient
from robolearn.policy_search.method import MethodConfig, SearchMethod, param
from robolearn.policy_search.registry import register

__all__ = ["CoursePG", "CoursePGConfig"]


@dataclass(frozen=True)
class CoursePGConfig(MethodConfig):
    """The course's policy gradient with its sigma update (Sigma <- Sigma + alpha Sigma / N)."""

    alpha: float = param(0.1, "learning rate of the mean: mu <- mu + alpha grad / N",
                         check="positive")
    variance_floor: float = param(1.0, "lower bound on the diagonal of Sigma (the course's 1)",
                                  check="non_negative")

    def min_samples(self) -> tuple[int, str]:
        return 2, "the course's mean baseline"

    def label(self) -> str:
        return f"course's sigma update (Sigma <- Sigma + alpha Sigma/N), alpha={self.alpha:g}"


@register
class CoursePG(SearchMethod):
    """The course's code path: mean by the likelihood-ratio gradient, Sigma by itself.

    Per iteration (N episodes): ``mu <- mu + alpha g_mu`` (g_mu as in :mod:`.pg` with the
    course's mean baseline and the pre-update Sigma), then
    ``var <- max(var (1 + alpha / N), variance_floor)``.
    """

    name = "pg-course"
    rank = 15
    Config = CoursePGConfig
    config: CoursePGConfig

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        d, c = self.dist, self.config
        g_mu = likelihood_ratio_gradient(d.grad_log_mu(thetas), returns, "mean")
        var = d.sigma**2
        gradient_sigma = var  # the course: gradient_sigma = diag(diag(Sigma))
        var = np.maximum(var + c.alpha * gradient_sigma / self.samples, c.variance_floor)
        d.mu = d.mu + c.alpha * g_mu
        d.sigma = np.sqrt(var)
