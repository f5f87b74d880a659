"""Natural policy gradient with a KL trust region."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robolearn.policy_search import distribution as dist
from robolearn.policy_search.gradients import BASELINES, likelihood_ratio_gradient
from robolearn.policy_search.method import MethodConfig, SearchMethod, param
from robolearn.policy_search.registry import register

__all__ = ["NaturalConfig", "NaturalGradient"]


@dataclass(frozen=True)
class NaturalConfig(MethodConfig):
    """Natural gradient with a KL trust region.

    The defaults are the ones that work on the throwing task: the optimum lies ~100
    sigma from mu_0, so the trust region must be wide (KL 2) and only the mean moves
    (learning sigma as well shrinks sigma and stalls at -1.1e5).
    """

    epsilon: float = param(2.0, "KL bound per iteration of the natural-gradient step",
                           check="positive")
    baseline: str = param("optimal", "baseline subtracted from the returns", check="choice",
                          choices=BASELINES)
    learn_sigma: bool = param(False, "also learn sigma (in log sigma)", check="bool")
    sigma_min: float = param(0.1, "lower bound on a learned sigma", check="non_negative",
                             needs="learn_sigma")

    def min_samples(self) -> tuple[int, str]:
        return (2, f"a {self.baseline} baseline") if self.baseline != "none" else (1, "")

    def label(self) -> str:
        return f"natural gradient, KL<={self.epsilon:g}"


@register
class NaturalGradient(SearchMethod):
    """Natural policy gradient over (mu, log sigma) with a KL trust region.

    The vanilla gradient g (likelihood ratio, per-component optimal baseline by default)
    is preconditioned with the closed-form Fisher information of the diagonal Gaussian,
    F = diag(1/sigma^2, 2) in (mu, log sigma). The step is scaled so that the quadratic
    model of the KL divergence equals ``epsilon``:

        omega <- omega + eta F^-1 g,   eta = sqrt(2 epsilon / (g^T F^-1 g)),

    and then halved until the exact KL(new || old) is at most ``epsilon`` (the quadratic
    model underestimates it for large sigma steps). The step is invariant to the scale
    of the returns. With ``learn_sigma=False`` only the mean is moved.
    """

    name = "natural"
    rank = 20
    Config = NaturalConfig
    config: NaturalConfig

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        d, c = self.dist, self.config
        dim = d.dim
        scores = d.grad_log_mu(thetas)
        if c.learn_sigma:
            scores = np.hstack([scores, d.grad_log_spread(thetas, "log_std")])
        g = likelihood_ratio_gradient(scores, returns, c.baseline)
        fisher = dist.fisher_diagonal(d.sigma, "log_std")[: scores.shape[1]]
        nat = g / fisher
        quad = float(g @ nat)
        if not np.isfinite(quad) or quad <= 0:
            return
        eta = math.sqrt(2.0 * c.epsilon / quad)
        mu_old, sig_old = d.mu, d.sigma
        for _ in range(30):
            step = eta * nat
            mu_new = mu_old + step[:dim]
            sig_new = sig_old * np.exp(step[dim:]) if c.learn_sigma else sig_old
            sig_new = np.maximum(sig_new, c.sigma_min)
            if dist.kl_diagonal(mu_new, sig_new, mu_old, sig_old) <= c.epsilon * (1 + 1e-9):
                break
            eta *= 0.5
        d.mu, d.sigma = mu_new, sig_new
