"""Statistics over independent trials: means, Student-t intervals, finite trials, divergence.

Policy search (:mod:`robolearn.policy_search.summary`) and the exploration comparison
(:mod:`robolearn.exploration.compare`) report their learning curves with these, so the
two strands state their intervals and divergence counts the same way.

Confidence interval
-------------------
Each trial contributes one number per iteration (its average return over the
episodes); the curve is the mean over the n trials and the 95% interval is the
Student-t interval ``mean +- t_{0.975, n-1} s / sqrt(n)`` (s the sample standard
deviation over the trials). A non-finite trial makes the interval non-finite:
divergence is reported (:func:`finite_statistics`, :func:`diverged_trials`), not
averaged away.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["CI_METHOD", "confidence_interval", "diverged_trials", "finite_statistics", "mean_ci",
           "mean_se", "proportion_interval"]

#: How :func:`confidence_interval` is computed, in words (for summaries).
CI_METHOD = "Student-t 95% interval over trials of the per-trial average return"


def confidence_interval(values: np.ndarray, level: float = 0.95) -> tuple[Any, Any, Any]:
    """Mean over trials and the Student-t ``level`` interval (lo, hi) along axis 0.

    Works on arrays (trials, ...) and returns arrays; non-finite trials make the
    result non-finite (divergence is reported, not averaged away).
    """
    # scipy.special.stdtrit is what scipy.stats.t.ppf evaluates (same numbers), without
    # the seconds that importing scipy.stats costs every process
    from scipy.special import stdtrit

    values = np.asarray(values, float)
    n = values.shape[0]
    with np.errstate(all="ignore"):
        mean = np.mean(values, axis=0)
        if n < 2:
            half = np.full_like(mean, np.nan)
        else:
            half = stdtrit(n - 1, 0.5 + level / 2) * np.std(values, axis=0, ddof=1) / np.sqrt(n)
    return mean, mean - half, mean + half


def mean_se(values: np.ndarray) -> tuple[float, float]:
    """Mean and standard error ``s / sqrt(n)`` of n independent samples (a 1-D array, n >= 2)."""
    values = np.asarray(values, float)
    return float(np.mean(values)), float(np.std(values, ddof=1) / np.sqrt(values.size))


def mean_ci(values: np.ndarray) -> dict[str, Any]:
    """``{"mean", "ci95"}`` of one number per trial (a 1-D array), as plain floats."""
    mean, lo, hi = confidence_interval(np.asarray(values, float))
    return {"mean": float(mean), "ci95": [float(lo), float(hi)]}


def finite_statistics(values: np.ndarray) -> tuple[float, list[float], int]:
    """Mean, 95% interval and count of the finite trials alone (one number per trial).

    NaN and ``[NaN, NaN]`` with a count of 0 when no trial is finite.
    """
    values = np.asarray(values, float)
    ok = np.isfinite(values)
    if not ok.any():
        return math.nan, [math.nan, math.nan], 0
    m, lo, hi = confidence_interval(values[ok])
    return float(m), [float(lo), float(hi)], int(ok.sum())


def proportion_interval(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The 95% Wilson score interval of a proportion ``k / n`` (a divergence rate).

    Sound at k = 0 and k = n, where the normal approximation collapses to a point;
    ``(nan, nan)`` for n = 0.
    """
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def diverged_trials(flags: np.ndarray) -> np.ndarray:
    """One flag per trial: did any of its episodes diverge?

    ``flags`` (trials, ...) holds one flag per episode (any further axes: iterations,
    episodes). Test the episodes, not an average of their returns: a diverged episode
    scores a finite penalty (-1e30), so the mean of 25 episodes with one diverged is
    -4e28, above the penalty.
    """
    flags = np.asarray(flags, bool)
    return np.asarray(flags.reshape(flags.shape[0], -1).any(axis=1))
