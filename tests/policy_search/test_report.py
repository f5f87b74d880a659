"""The policy-search report's statements follow its numbers: divergence rates, the
course's sigma update, finite-trial table cells."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robolearn.policy_search import report as ps


@pytest.mark.parametrize(("k", "n", "lo", "hi"), [
    (0, 10, 0.0, 0.2775),    # closed form at k = 0: z^2 / (n + z^2)
    (10, 10, 0.7225, 1.0),
    (5, 10, 0.2366, 0.7634),
    (3, 30, 0.0346, 0.2562),
])
def test_wilson_interval(k, n, lo, hi):
    from robolearn.stats import proportion_interval

    got = proportion_interval(k, n)
    assert got == pytest.approx((lo, hi), abs=1e-4)
    z2 = 1.959963984540054 ** 2
    if k == 0:
        assert got[1] == pytest.approx(z2 / (n + z2))


def test_finite_final_skips_diverged_trials():
    out = ps.finite_final([1.0, 3.0, math.nan])
    assert out["mean"] == 2.0 and out["finite"] == 2
    assert out["ci95"][0] < 2.0 < out["ci95"][1]
    assert ps.finite_final([math.nan])["mean"] is None
    assert ps.finite_final([5.0])["ci95"] == [None, None]


def _conf(mean, diverged=0, trials=10, finite=None):
    finite = trials - diverged if finite is None else finite
    return {"label": "x", "final_mean_return": math.nan if diverged else mean,
            "final_ci95": [math.nan, math.nan] if diverged else [mean - 1, mean + 1],
            "final_mean_return_finite": mean if finite else None,
            "final_ci95_finite": [mean - 1, mean + 1] if finite > 1 else [None, None],
            "finite_trials": finite, "diverged": bool(diverged), "diverged_trials": diverged,
            "trials": trials, "iterations": 100}


def test_final_cells_never_show_nan():
    cells = ps.final_cells(_conf(-1208.47, diverged=1))
    assert cells[0] == "-1208 (9 of 10 trials)" and cells[2] == "**1/10**"
    assert not any("nan" in c for c in cells)
    assert ps.final_cells(_conf(0.0, diverged=10))[:2] == ["none finite", "n/a"]
    assert ps.final_cells(_conf(-5.0, diverged=9))[1] == "n/a (one finite trial)"
    # numbers saved before the finite-trial statistics existed
    old = {k: v for k, v in _conf(-3.0).items() if "finite" not in k}
    assert ps.final_cells(old)[0] == "-3"


def _study(per_seed_nb, per_seed_mean, trials=10):
    runs = {}
    for s, (a, b) in enumerate(zip(per_seed_nb, per_seed_mean, strict=True)):
        def summary(k):
            curves = np.full((trials, 5), -100.0)
            curves[:k, -1] = np.nan
            return {"diverged_trials": k, "arrays": {"mean_returns": curves}}
        runs[s] = {ps.STUDY[0]: summary(a), ps.STUDY[1]: summary(b)}
    return ps.divergence_study(runs, {"trials": trials, "iterations": 5})


def test_divergence_study_states_the_finding_only_when_the_intervals_separate():
    holds = _study([5, 6, 4], [0, 0, 0])
    a = holds["configurations"][ps.STUDY[0]]
    assert (a["diverged"], a["trials"], a["per_seed"]) == (15, 30, {0: 5, 1: 6, 2: 4})
    assert a["final"]["finite"] == 15
    assert holds["finding_holds"]
    nb = _conf(-1e3, diverged=5)
    assert "As in the course" in ps.fig5_caption(nb, holds)
    assert "course's finding is reproduced" in ps.study_paragraph(holds, quick=False)
    weak = _study([1, 0, 1], [0, 0, 0])
    assert not weak["finding_holds"]
    assert "As in the course" not in ps.fig5_caption(nb, weak)
    assert "do not resolve" in ps.fig5_caption(nb, weak)
    assert "quick setting" in ps.study_paragraph(weak, quick=True)
    none = _study([0, 0, 0], [0, 0, 0])
    assert "does not show" in ps.fig5_caption(nb, none)


def test_figure8_names_both_updates():
    ls, fixed = _conf(-6.9), _conf(-58.7)
    course = _conf(-61.0) | {"seed": 0, "final_sigma": 22.1,
                             "config": {"alpha": 0.4, "samples": 25, "sigma0": 10.0}}
    text = ps.fig8_caption(ls, fixed, course)
    assert "lifts the noise plateau" in text and "almost no difference" in text
    assert "sigma from 10 to 22.1" in text  # what the course's rule does, from its run
    para = ps.variance_paragraph({"fig8_learned_sigma_a0.4": ls, "fig7_mean_baseline_a0.4": fixed}, course)
    assert "overwrites the sigma gradient with Sigma itself" in para
    assert "1 + alpha/N = 1.016" in para and "sigma ends at 22.1" in para
    assert "-61" in para and "-58.7" in para and "-6.9" in para
    assert "another random stream" not in text + para  # executed, not relabelled
