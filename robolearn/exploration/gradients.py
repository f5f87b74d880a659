"""Likelihood-ratio gradient estimators for step-based and episode-based exploration.

Step-based (noise on the torque at every control step, scores ``s_{i,t}`` of
shape ``(N, T, P)``, per-step rewards ``r_{i,t}``):

``reinforce``
    ``g = 1/N sum_i (sum_t s_{i,t}) (R_i - b)``, ``R_i = sum_t r_{i,t}``; the
    baseline ``b`` is the batch mean of the returns (or 0).
``gpomdp``
    G(PO)MDP / the policy-gradient theorem with reward-to-go: a reward cannot
    depend on later actions, so ``g = 1/N sum_i sum_t s_{i,t} (G_{i,t} - b_t)``
    with ``G_{i,t} = sum_{t' >= t} r_{i,t'}`` and the time-dependent mean
    baseline ``b_t = mean_i G_{i,t}`` (or 0).

Episode-based (parameter-space exploration): ``theta_i ~ N(mu, sigma^2 I)``,
``g = 1/N sum_i Sigma^-1 (theta_i - mu) (R_i - mean R)`` - the course's
estimator, :func:`robolearn.policy_search.likelihood_ratio_gradient` with the
mean baseline.

A baseline computed from the same batch makes the estimate ``(N - 1)/N`` times
its expectation; ``leave_one_out=True`` computes sample ``i``'s baseline from
the other ``N - 1`` episodes, which is exactly unbiased (the tests use it).
"""

from __future__ import annotations

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.policy_search import likelihood_ratio_gradient
from robolearn.policy_search.distribution import grad_log_mu

__all__ = ["ESTIMATORS", "episode_gradient", "gpomdp_gradient", "reinforce_gradient",
           "reward_to_go", "step_gradient"]

ESTIMATORS = ("reinforce", "gpomdp")
STEP_BASELINES = ("none", "mean")


def _check(scores: np.ndarray, step_rewards: np.ndarray, baseline: str):
    if not isinstance(baseline, str) or baseline not in STEP_BASELINES:
        raise ParameterError("baseline", f"must be one of {STEP_BASELINES}, got {baseline!r}")
    s = validate.array("scores", scores, finite=False)
    r = validate.array("step_rewards", step_rewards, finite=False)
    if s.ndim != 3:
        raise ParameterError("scores", f"expected shape (N, T, P), got {s.shape}")
    if r.shape != s.shape[:2]:
        raise ParameterError("step_rewards", f"expected shape {s.shape[:2]}, got {r.shape}")
    if baseline != "none" and s.shape[0] < 2:
        raise ParameterError("episodes", "a mean baseline needs at least 2 episodes")
    return s, r


def reward_to_go(step_rewards: np.ndarray) -> np.ndarray:
    """``G[i, t] = sum_{t' >= t} r[i, t']`` (no discount, finite horizon)."""
    r = validate.array("step_rewards", step_rewards, ndim=2, finite=False)
    return np.cumsum(r[:, ::-1], axis=1)[:, ::-1]


def _mean_baseline(values: np.ndarray, leave_one_out: bool) -> np.ndarray:
    n = values.shape[0]
    total = values.sum(axis=0, keepdims=True)
    return (total - values) / (n - 1) if leave_one_out else np.broadcast_to(total / n, values.shape)


def reinforce_gradient(
    scores: np.ndarray, step_rewards: np.ndarray, baseline: str = "mean", *,
    leave_one_out: bool = False,
) -> np.ndarray:
    """Episodic REINFORCE over step-based scores (see the module docstring), shape ``(P,)``."""
    s, r = _check(scores, step_rewards, baseline)
    total = s.sum(axis=1)
    returns = r.sum(axis=1)
    return likelihood_ratio_gradient(total, returns, baseline, leave_one_out=leave_one_out)


def gpomdp_gradient(
    scores: np.ndarray, step_rewards: np.ndarray, baseline: str = "mean", *,
    leave_one_out: bool = False,
) -> np.ndarray:
    """G(PO)MDP: per-step scores times reward-to-go minus a per-step baseline, shape ``(P,)``."""
    s, r = _check(scores, step_rewards, baseline)
    g = reward_to_go(r)
    if baseline == "mean":
        g = g - _mean_baseline(g, leave_one_out)
    with np.errstate(over="ignore", invalid="ignore"):
        return np.einsum("ntp,nt->p", s, g) / s.shape[0]


def step_gradient(
    estimator: str, scores: np.ndarray, step_rewards: np.ndarray, baseline: str = "mean", *,
    leave_one_out: bool = False,
) -> np.ndarray:
    """Dispatch on ``estimator`` in :data:`ESTIMATORS`."""
    if not isinstance(estimator, str):
        raise ParameterError("estimator", f"must be one of {ESTIMATORS}, got {estimator!r}")
    if estimator == "reinforce":
        return reinforce_gradient(scores, step_rewards, baseline, leave_one_out=leave_one_out)
    if estimator == "gpomdp":
        return gpomdp_gradient(scores, step_rewards, baseline, leave_one_out=leave_one_out)
    raise ParameterError("estimator", f"must be one of {ESTIMATORS}, got {estimator!r}")


def episode_gradient(
    thetas: np.ndarray, mu: np.ndarray, sigma: float | np.ndarray, returns: np.ndarray,
    baseline: str = "mean", *, leave_one_out: bool = False,
) -> np.ndarray:
    """Parameter-space likelihood ratio ``1/N sum_i Sigma^-1 (theta_i - mu)(R_i - b)``, ``(P,)``."""
    mu = validate.array("mu", mu, ndim=1, min_size=1)
    thetas = validate.array("thetas", thetas, shape=(None, mu.size), finite=False)
    sig = validate.array("sigma", sigma, finite=False)
    if sig.ndim > 1 or sig.size not in (1, mu.size):
        raise ParameterError("sigma", f"needs one value or {mu.size}, got shape {sig.shape}")
    sigma = np.broadcast_to(sig, mu.shape)
    if np.any(~np.isfinite(sigma)) or np.any(sigma <= 0):
        raise ParameterError("sigma", "must be finite and > 0")
    scores = grad_log_mu(thetas, mu, sigma)
    return likelihood_ratio_gradient(scores, returns, baseline, leave_one_out=leave_one_out)
