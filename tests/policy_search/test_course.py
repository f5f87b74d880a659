"""Policy search on the real throwing environment: small runs by default, the course's
reference numbers in a slow test."""

from __future__ import annotations

import numpy as np
import pytest

from robolearn.policy_search.config import RunConfig
from robolearn.policy_search.experiments import course_facts, run_set
from robolearn.policy_search.runner import run_experiment


def test_throw_runs_are_identical_serial_and_pool():
    cfg = {"trials": 2, "iterations": 3, "samples": 5, "alpha": 0.4, "learn_sigma": True}
    a = run_experiment(RunConfig(**cfg), None)["arrays"]
    b = run_experiment(RunConfig(**cfg), None, workers=2)["arrays"]
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    # theta = 0 is the course's reference throw
    assert a["returns"].shape == (2, 3, 5)


def test_mean_baseline_learns_on_course_profile():
    s = run_experiment(RunConfig(trials=2, iterations=15, alpha=0.4), None)  # ~1.5 s
    curve = s["curve_mean"]
    assert curve[0] < -2e5 and curve[-1] > -6e4 and not s["diverged"]
    assert np.all(np.diff(curve) > 0)  # steady improvement, as in Figure 6


@pytest.mark.slow
def test_course_reference_numbers():
    runs = run_set(["fig5_no_baseline_a0.1", "fig6_mean_baseline_a0.1",
                    "fig7_mean_baseline_a0.4"], None)
    facts = course_facts(runs)
    assert facts["no_baseline_diverges"]["measured"] is True
    # course: about -1.7e3 after 100 iterations at alpha 0.1
    assert -2.5e3 < facts["mean_baseline_a0.1_final"]["measured"] < -1.2e3
    # course: alpha 0.4 plateaus around -60 within about 50 iterations
    assert -90 < facts["mean_baseline_a0.4_at_50"]["measured"] < -40
    assert -90 < facts["mean_baseline_a0.4_final"]["measured"] < -40


@pytest.mark.slow
def test_reproduce_quick_writes_figures_and_numbers(tmp_path):
    import json

    from robolearn.io import dumps
    from robolearn.policy_search.report import run_figures as reproduce

    res = reproduce(tmp_path, quick=True)
    json.loads(dumps(res))
    assert res["quick"] and res["trials"] == 4
    assert set(res["configurations"]) >= {"fig5_no_baseline_a0.1", "cma", "natural_kl2",
                                          "fig8_course_sigma_a0.4", "reps", "more", "power", "pgpe"}
    assert len(res["figures"]) == 6  # Figures 5-8, the comparison, every method (issue 29)
    # Figure 8's course update is the course's rule executed: sigma grew from 10
    assert res["course_sigma_update"]["config"]["method"] == "pg-course"
    assert res["course_sigma_update"]["final_sigma"] > 10.0
    for f in res["figures"]:
        assert (tmp_path / f["path"]).stat().st_size > 10_000 and f["caption"]
    again = reproduce(tmp_path, quick=True)  # reuses the finished run directories
    assert again["configurations"]["cma"]["final_mean_return"] == (
        res["configurations"]["cma"]["final_mean_return"])
