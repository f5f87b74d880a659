"""The sheet's features and least squares (robolearn.spinbot.sheet)."""

from __future__ import annotations

import numpy as np
import pytest

from robolearn.simulate import SimulationConfig
from robolearn.spinbot import closed_form_torques, simulate_spinbot
from robolearn.spinbot.model import M1, M2, G
from robolearn.spinbot.sheet import SheetLS, feature_matrix, physical_std_errors, std_errors


def test_features_times_theta_are_the_closed_form():
    rng = np.random.default_rng(0)
    q, dq, ddq = rng.normal(size=(3, 50, 3))
    theta = np.array([M1 + M2, M2, G * (M1 + M2)])
    np.testing.assert_allclose(feature_matrix(q, dq, ddq) @ theta, closed_form_torques(q, dq, ddq),
                               rtol=1e-13, atol=1e-12)


def test_a_round_off_negative_variance_is_a_zero_standard_error_not_nan():
    """m1 = theta1 - theta2 has variance C11 - 2 C12 + C22, which round-off can push below 0."""
    theta = np.array([M1 + M2, M2, G * (M1 + M2)])
    c = 1.0 + 1e-12
    cov = np.array([[1.0, c, 0.0], [c, 1.0, 0.0], [0.0, 0.0, 1.0]])
    se = physical_std_errors(theta, cov)
    assert se["m1"] == 0.0 and se["m2"] == 1.0 and np.isfinite(se["g"])
    np.testing.assert_array_equal(std_errors(np.diag([4.0, -1e-30, 0.0])), [2.0, 0.0, 0.0])


def test_exact_data_give_the_truth_with_finite_non_negative_errors():
    fit = SheetLS().fit(*(lambda d: (d.X, d.u))(simulate_spinbot(SimulationConfig(500, seed=3))))
    assert fit.physical_ == pytest.approx({"m1": M1, "m2": M2, "g": G}, rel=1e-9)
    errors = [*fit.std_errors_, *fit.physical_std_errors_.values()]
    assert all(np.isfinite(e) and e >= 0 for e in errors)
    assert fit.plausible_ and fit.n_features_in_ == 9
