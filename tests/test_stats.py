"""Statistics over trials: Student-t intervals, finite trials, per-episode divergence."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robolearn.stats import confidence_interval, diverged_trials, finite_statistics, mean_ci, mean_se


def test_confidence_interval_is_the_student_t_interval():
    x = np.array([1.0, 2.0, 4.0, 7.0])
    mean, lo, hi = confidence_interval(x)
    # t_{0.975, 3} = 3.1824463052837078; s = sqrt(7) for these four numbers
    half = 3.1824463052837078 * math.sqrt(7.0) / 2.0
    assert mean == pytest.approx(3.5, abs=1e-15)
    assert (lo, hi) == pytest.approx((3.5 - half, 3.5 + half), rel=1e-12)
    # along axis 0 of (trials, iterations), column by column
    m2, lo2, hi2 = confidence_interval(np.column_stack([x, 2 * x]))
    np.testing.assert_allclose(m2, [3.5, 7.0])
    np.testing.assert_allclose(hi2 - lo2, [2 * half, 4 * half], rtol=1e-12)
    _, lo99, hi99 = confidence_interval(x, level=0.99)
    assert hi99 - lo99 > hi - lo


def test_confidence_interval_reports_divergence_instead_of_averaging_it_away():
    mean, lo, hi = confidence_interval(np.array([[1.0, 2.0], [math.nan, 3.0], [2.0, 4.0]]))
    assert math.isnan(mean[0]) and math.isnan(lo[0]) and math.isnan(hi[0])
    assert mean[1] == pytest.approx(3.0)
    one = confidence_interval(np.array([5.0]))  # one trial: no interval
    assert one[0] == 5.0 and math.isnan(one[1]) and math.isnan(one[2])


def test_finite_statistics_and_mean_ci():
    values = np.array([1.0, math.nan, 2.0, 4.0, 7.0, -math.inf])
    m, ci, n = finite_statistics(values)
    ref = mean_ci(np.array([1.0, 2.0, 4.0, 7.0]))
    assert n == 4 and m == ref["mean"] and ci == ref["ci95"]
    assert isinstance(ref["mean"], float) and all(isinstance(c, float) for c in ref["ci95"])
    m0, ci0, n0 = finite_statistics(np.array([math.nan, math.inf]))
    assert n0 == 0 and math.isnan(m0) and all(math.isnan(c) for c in ci0)


def test_diverged_trials_tests_every_episode():
    flags = np.zeros((3, 4, 25), bool)  # trials, iterations, episodes
    flags[1, 2, 17] = True  # one episode of 25, in one iteration
    assert diverged_trials(flags).tolist() == [False, True, False]
    assert diverged_trials(np.array([False, True])).tolist() == [False, True]


def test_mean_se_is_the_standard_error_of_the_mean():
    m, se = mean_se(np.array([1.0, 2.0, 4.0, 7.0]))
    assert m == 3.5 and se == pytest.approx(math.sqrt(7.0) / 2.0, rel=1e-15)
    assert isinstance(m, float) and isinstance(se, float)


def test_bootstrap_interval_of_negative_returns_stays_below_zero():
    """Issue 30: the t interval of [-1.96e5, ...] reached +1.24e4, where no return can be."""
    from robolearn.stats import MIN_TRIALS, bootstrap_interval

    rng = np.random.default_rng(3)
    for n in (MIN_TRIALS, 10, 30):
        x = -np.exp(rng.normal(5, 3, size=n))  # heavy-tailed negative returns
        mean, lo, hi = bootstrap_interval(x)
        assert x.min() <= lo <= mean <= hi <= x.max() < 0
        assert float(mean) == pytest.approx(float(np.mean(x)))
    x = np.array([-1.964e5, -12.0, -30.0, -2.0e3, -45.0])
    assert confidence_interval(x)[2] > 0  # the t interval the report printed
    assert bootstrap_interval(x)[2] < 0


def test_bootstrap_interval_too_few_trials_columns_and_determinism():
    from robolearn.stats import MIN_TRIALS, bootstrap_interval

    few = np.array([-3.0, -1.0, -2.0])[: MIN_TRIALS - 1]
    m, lo, hi = bootstrap_interval(few)
    assert m == pytest.approx(few.mean()) and math.isnan(lo) and math.isnan(hi)
    x = np.array([[-1.0, -10.0], [-2.0, math.nan], [-4.0, -30.0], [-8.0, -20.0], [-3.0, -5.0]])
    _, lo, hi = bootstrap_interval(x)
    one = bootstrap_interval(x[:, 0])
    assert (lo[0], hi[0]) == (one[1], one[2])  # the same resamples for every column
    assert math.isnan(lo[1]) and math.isnan(hi[1])  # a diverged trial: no interval, not averaged
    again = bootstrap_interval(x[:, 0])
    assert (again[1], again[2]) == (one[1], one[2])  # a fixed seed: the same numbers
    assert bootstrap_interval(x[:, 0], level=0.5)[1] >= one[1]
