"""The exploration part's sentences follow their numbers (issue 30)."""

from __future__ import annotations

import math

from robolearn.exploration import report as ex


def test_bias_claim_follows_the_interval():
    """"Both estimators stay unbiased" stood next to 0.05 +- 1.98."""
    noisy = ex._unbiased("step-based", {"projection": 0.05, "projection_se": 1.98 / 1.96}, 0.96)
    assert noisy == "step-based 0.05 ± 1.98 (holds 0 too: too noisy to test)"
    assert ex._unbiased("e", {"projection": 0.98, "projection_se": 0.05}, 0.96).endswith("(consistent)")
    assert ex._unbiased("e", {"projection": 0.5, "projection_se": 0.05}, 0.96).endswith(
        "(biased: the interval misses it)")


def test_noise_sentence_is_written_from_the_sweep_not_fixed():
    """A fixed sentence about the noise "near the optimum" sat next to returns of -1770."""
    def result(at0, atl):
        rows = []
        for point, spread in (("theta=0", at0), ("final", atl)):
            for method in ("episode", "reinforce"):
                rows += [{"point": point, "method": method, "relative_variance": 1.0},
                         {"point": point, "method": method, "relative_variance": spread}]
        return {"variance": rows}

    more = ex._noise_effect(result(1.01, 1.09), "theta=0", "final", -1770.0)
    assert "noise-free return -1770" in more and "more there than at theta = 0, for both" in more
    assert "optimum" not in more
    less = ex._noise_effect(result(1.5, 1.1), "theta=0", "final", -50.0)
    assert "less there than at theta = 0" in less


def test_return_without_interval_says_why():
    assert ex._ci({"mean": -1409.0, "ci95": [math.nan, math.nan]}, 2) == "-1409 (no interval: 2 trials)"
    assert ex._ci({"mean": -1409.0, "ci95": [-1699.0, -1119.0]}, 4) == "-1409 [-1699, -1119]"
