"""Likelihood-ratio (REINFORCE) estimators of the gradient of the expected return.

For samples theta_i ~ pi(. | omega), returns R_i and scores
s_i = d log pi(theta_i | omega) / d omega (one row per sample),

    grad J  ~=  1/N sum_i s_i (R_i - b),

with the baseline b one of

- ``none``: b = 0 (unbiased, high variance);
- ``mean``: b = mean_j R_j, the course's choice;
- ``optimal``: the variance-minimising baseline per component k,
  b_k = sum_i s_ik^2 R_i / sum_i s_ik^2.

A baseline estimated from the same samples that it is subtracted from makes the
estimator slightly biased: for the sample-mean baseline the expectation is exactly
(N - 1)/N grad J. ``leave_one_out=True`` computes the baseline of sample i from the
other N - 1 samples only, which makes both baselines exactly unbiased (for the mean
this equals rescaling the course estimator by N/(N - 1)). The default (``False``)
is the course's estimator.

Everything here is a pure function of arrays.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError

__all__ = ["BASELINES", "Baseline", "baseline_values", "likelihood_ratio_gradient"]

Baseline = Literal["none", "mean", "optimal"]
BASELINES: tuple[str, ...] = ("none", "mean", "optimal")


def _check(scores: np.ndarray, returns: np.ndarray, baseline: str) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(baseline, str) or baseline not in BASELINES:
        raise ParameterError("baseline", f"unknown baseline {baseline!r}; choose one of {BASELINES}")
    scores = np.atleast_2d(validate.array("scores", scores, ndim=(1, 2), finite=False))
    returns = validate.array("returns", returns, finite=False).reshape(-1)
    if scores.shape[0] != returns.shape[0]:
        raise ParameterError(
            "returns", f"{returns.shape[0]} returns for {scores.shape[0]} score rows"
        )
    if baseline != "none" and returns.shape[0] < 2:
        raise ParameterError("samples", f"a {baseline} baseline needs at least 2 episodes")
    return scores, returns


def baseline_values(
    scores: np.ndarray, returns: np.ndarray, baseline: Baseline, *, leave_one_out: bool = False
) -> np.ndarray:
    """The baseline subtracted from each return, shape ``(N, P)`` (broadcast per component).

    Row i holds the baseline used for sample i (all rows equal unless ``leave_one_out``).
    """
    scores, returns = _check(scores, returns, baseline)
    return np.broadcast_to(_baseline_values(scores, returns, baseline, leave_one_out),
                           scores.shape)


def _baseline_values(scores: np.ndarray, returns: np.ndarray, baseline: str,
                     leave_one_out: bool) -> np.ndarray:
    """The baselines, broadcastable to ``scores.shape`` ((N, 1) or (1, P) where all
    samples or all components share one: no (N, P) array is built for them)."""
    n = scores.shape[0]
    if baseline == "none":
        return np.zeros((1, 1))
    if baseline == "mean":
        total = returns.sum()
        if leave_one_out:
            return ((total - returns) / (n - 1))[:, None]
        return np.full((1, 1), total / n)
    s2 = scores * scores
    num = s2.T @ returns  # (P,)
    den = s2.sum(axis=0)
    if leave_one_out:
        num_i = num[None, :] - s2 * returns[:, None]
        den_i = den[None, :] - s2
        with np.errstate(invalid="ignore", divide="ignore"):
            b = np.where(den_i > 0, num_i / np.where(den_i > 0, den_i, 1.0), 0.0)
        return b
    with np.errstate(invalid="ignore", divide="ignore"):
        b = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    return b[None, :]


def likelihood_ratio_gradient(
    scores: np.ndarray,
    returns: np.ndarray,
    baseline: Baseline | str = "mean",  # a name of BASELINES (checked)
    *,
    leave_one_out: bool = False,
) -> np.ndarray:
    """Estimate grad J = E[s (R - b)] from ``N`` episodes.

    Parameters
    ----------
    scores : ndarray, shape (N, P)
        d log pi / d omega per episode.
    returns : ndarray, shape (N,)
        Episode returns.
    baseline : {"none", "mean", "optimal"}
        See the module docstring.
    leave_one_out : bool
        Compute each sample's baseline without that sample (exactly unbiased).

    Returns
    -------
    ndarray, shape (P,)
        The gradient estimate 1/N sum_i s_i (R_i - b_i); the course's update is
        ``mu <- mu + alpha * estimate`` (its ``grad / N``).
    """
    scores, returns = _check(scores, returns, baseline)
    n = scores.shape[0]
    with np.errstate(over="ignore", invalid="ignore"):
        if baseline == "none":
            return scores.T @ returns / n
        b = _baseline_values(scores, returns, baseline, leave_one_out)
        adv = returns[:, None] - b
        return np.sum(scores * adv, axis=0) / n
