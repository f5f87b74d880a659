"""The statistics of a finished (or interrupted) run: its summary and its arrays.

Per iteration, each trial contributes its average return over the episodes; the
curve is the mean over trials with the percentile-bootstrap 95% interval of
:func:`robolearn.stats.bootstrap_interval` (n = 10 trials by default; none for fewer
than :data:`robolearn.stats.MIN_TRIALS`, and never above 0 for negative returns). The summary
also gives the statistics of the finite trials alone, with the number of diverged
ones (:func:`robolearn.stats.finite_statistics`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from robolearn.policy_search.config import RunConfig
from robolearn.policy_search.trial import Trial
from robolearn.stats import CI_METHOD, bootstrap_interval, finite_statistics

__all__ = ["summarise"]


def summarise(
    config: RunConfig,
    history: list[list[dict[str, Any]]],
    trials: list[Trial],
    objective: Any,
    elapsed: float,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Summary dict and arrays (trials x iterations [x episodes | x D]) of a run.

    ``history`` holds one list of per-trial records per iteration
    (:func:`~robolearn.policy_search.trial.step_group`); the final means of the
    trials are evaluated once more on ``objective`` (noise-free returns).
    """
    n_it, n_tr = len(history), config.trials
    returns = np.array([[rec[t]["returns"] for rec in history] for t in range(n_tr)])
    mean_returns = np.array([[rec[t]["mean_return"] for rec in history] for t in range(n_tr)])
    mus = np.array([[rec[t]["mu"] for rec in history] for t in range(n_tr)])
    sigmas = np.array([[rec[t]["sigma"] for rec in history] for t in range(n_tr)])
    final_mu = np.array([t.method.mean for t in trials])
    final_sigma = np.array([t.method.sigma for t in trials])
    diverged = np.array([t.diverged for t in trials])
    finite_mu = np.all(np.isfinite(final_mu), axis=1)
    mu_return = np.full(n_tr, np.nan)
    if finite_mu.any():
        r, b = objective.evaluate(final_mu[finite_mu])
        mu_return[finite_mu] = np.where(b, np.nan, r)
    curve, lo, hi = bootstrap_interval(mean_returns)
    best = int(np.nanargmax(mu_return)) if np.isfinite(mu_return).any() else 0
    final = float(curve[-1]) if n_it else math.nan
    last = mean_returns[:, -1] if n_it else np.full(n_tr, np.nan)
    f_mean, f_ci, f_n = finite_statistics(last)
    summary = {
        "method": config.method,
        "config": config.to_dict(),
        "final_mean_return": final,
        "final_ci95": [float(lo[-1]), float(hi[-1])] if n_it else [math.nan, math.nan],
        "final_mean_return_finite": f_mean,
        "final_ci95_finite": f_ci,
        "finite_trials": f_n,
        "diverged": bool(diverged.any()),
        "diverged_trials": int(diverged.sum()),
        "nonfinite_at": [t.nonfinite_at for t in trials],
        "wall_seconds": float(elapsed),
        "episodes": int(n_tr * n_it * config.samples),
        "iterations_done": n_it,
        "curve_mean": curve,
        "curve_ci95_low": lo,
        "curve_ci95_high": hi,
        "final_mean_return_per_trial": last,
        "final_mu_return_per_trial": mu_return,
        "best_trial": best,
        "best_theta": final_mu[best],
        "best_theta_return": float(mu_return[best]),
        "ci_method": CI_METHOD,
    }
    arrays = {"returns": returns, "mean_returns": mean_returns, "mu": mus, "sigma": sigmas,
              "final_mu": final_mu, "final_sigma": final_sigma, "diverged": diverged}
    return summary, arrays
