"""Each policy-search figure's caption against the data it draws (issue 30): trial counts,
the iterations at which trials diverged, which curves are present."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robolearn.figures import new_figure
from robolearn.policy_search import plots
from robolearn.policy_search import report as ps


def _curves(trials=10, iterations=30, diverge=None, level=-100.0, seed=0):
    """Mean returns (trials x iterations); ``diverge`` maps a trial to the 1-based iteration
    from which it is non-finite."""
    rng = np.random.default_rng(seed)
    v = level * np.exp(rng.normal(0, 0.1, size=(trials, iterations)))
    for t, it in (diverge or {}).items():
        v[t, it - 1:] = np.nan
    return v


def test_legend_names_every_iteration_at_which_trials_diverged():
    """The legend said "7/30 trials diverged at it. 7" while they diverged at 7 to 20."""
    values = _curves(30, 40, {0: 7, 3: 12, 9: 20, 11: 7})
    d = plots.describe_curve("no baseline", values)
    assert d["diverged_at"] == [7, 7, 12, 20] and d["trials"] == 30 and d["stop"] == 6
    assert d["legend"].startswith("no baseline (4/30 trials diverged, at iterations 7-20)")
    assert plots.iteration_span([7]) == "iteration 7"
    assert plots.iteration_span([12, 7]) == "iterations 7 and 12"
    fig = new_figure()
    drawn = plots.draw_curves(fig.subplots(), [("no baseline", values)], symlog=True)
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert drawn == [d] and legend[0] == d["legend"]
    finite = np.isfinite(values[:, -1])
    assert d["final"] == pytest.approx(float(np.mean(values[finite, -1]))) and d["final_trials"] == 26


def test_drawn_sentence_states_trials_divergences_and_only_the_curves_drawn():
    series = [("no baseline, alpha=0.1", _curves(10, 30, {2: 9, 5: 14})),
              ("mean baseline, alpha=0.1", _curves(10, 30))]
    drawn = [plots.describe_curve(label, values) for label, values in series]
    text = ps.drawn_sentence(drawn)
    assert text.startswith("Drawn (10 trials x 30 iterations each): no baseline, alpha=0.1, 2 diverged "
                           "(at iterations 9 and 14)")
    assert "over the 8 finite trials" in text and "mean baseline, alpha=0.1, final mean" in text
    assert "band" not in text  # 10 trials: every curve has its band
    few = ps.drawn_sentence([plots.describe_curve("x", _curves(2, 5)),
                             plots.describe_curve("y", _curves(3, 5))])
    assert "x, 2 trials x 5 iterations" in few and "y, 3 trials x 5 iterations" in few
    assert few.startswith("Drawn (no 95% band: fewer than 4 trials): x, 2 trials x 5 iterations")


def _conf(mean, lo, hi, trials=10, label="x"):
    return {"label": label, "final_mean_return": mean, "final_ci95": [lo, hi], "diverged": False,
            "diverged_trials": 0, "trials": trials, "iterations": 100, "best_theta_return": mean,
            "final_mean_return_finite": mean, "final_ci95_finite": [lo, hi], "finite_trials": trials}


def test_step_sizes_are_ranked_by_the_stated_interval_test():
    """"The step sizes do not order the returns here" stood next to -1787 against -56."""
    text = ps.alpha_order([(0.1, _conf(-1787, -1900, -1700)), (0.2, _conf(-56, -60, -52)),
                           (0.4, _conf(-55, -59, -51))])
    assert text.startswith("The step sizes order the returns only in part: alpha 0.1 -1787")
    assert "0.2 against 0.1: above (intervals disjoint)" in text
    assert "0.4 against 0.2: not ordered (intervals overlap)" in text
    ordered = ps.alpha_order([(0.4, _conf(-10, -12, -8)), (0.1, _conf(-1787, -1900, -1700)),
                              (0.2, _conf(-56, -60, -52))])
    assert ordered.startswith("Larger steps learn faster")
    none = ps.alpha_order([(0.1, _conf(-1787, math.nan, math.nan, trials=2)), (0.2, _conf(-56, -60, -52))])
    assert none.startswith("Final mean return by step size") and "not tested (no interval)" in none


def _confs(trials=10):
    names = list(ps.COURSE_SET) + list(ps.COMPARISON)
    out = {n: _conf(-100.0 - k, -110.0 - k, -90.0 - k, trials, label=(ps.COURSE_SET | ps.COMPARISON)[n][0])
           for k, n in enumerate(names)}
    out["fig8_learned_sigma_a0.4"] = _conf(-20.0, -22.0, -18.0, trials)
    return out


def test_physical_captions_quote_no_course_number():
    """The physical profile's text quoted "-1.7e3" and "plateaus near -60" from the course."""
    text = ps.captions(_confs(), None)
    for caption in text.values():
        assert "course:" not in caption and "1.7e3" not in caption and "-60" not in caption
    course = ps.captions(_confs(), {"mean_baseline_a0.4_at_50": {"measured": -57.8}})
    exp = ps.COURSE_EXPECTATIONS
    assert exp["mean_baseline_a0.1_final"]["text"] in course["fig6_mean_baseline"]
    assert exp["mean_baseline_a0.4_plateau"]["text"] in course["fig7_learning_rates"]
    assert all("source" in e for e in exp.values())


def test_figure8_ranking_is_tested_not_read_off_the_means():
    confs = _confs(trials=2)
    confs["fig8_learned_sigma_a0.4"] = _conf(-375.6, math.nan, math.nan, 2)
    confs["fig7_mean_baseline_a0.4"] = _conf(-383.6, math.nan, math.nan, 2)
    text = ps.fig8_caption(confs["fig8_learned_sigma_a0.4"], confs["fig7_mean_baseline_a0.4"], None)
    assert "lifts" not in text and "is not tested against the fixed sigma" in text
    close = ps.fig8_caption(_conf(-60, -70, -50), _conf(-64, -72, -56), None)
    assert "does not separate from the fixed sigma = 10" in close
    clear = ps.fig8_caption(_conf(-20, -22, -18), _conf(-64, -72, -56), None)
    assert "lifts the noise plateau" in clear


def test_side_by_side_captions_describe_only_what_their_panels_draw(tmp_path, monkeypatch):
    """The side-by-side Figure 5 caption described 30 trials of a divergence study while the
    panel drew 10 trials of one seed; Figure 8's quoted a curve that was not drawn."""
    def result(trials, iterations, profile):
        return {"profile": profile, "quick": True, "seed": 0, "trials": trials, "iterations": iterations,
                "samples": 25, "configurations": _confs(trials),
                "divergence_study": {"seeds": 3}, "course_sigma_update": {"final_mean_return": -60.05}}

    course, physical = result(10, 30, "course"), result(2, 20, "physical")
    curves = {"course": {n: _curves(10, 30, {1: 7, 4: 20} if n.startswith("fig5") else None)
                         for n in course["configurations"]},
              "physical": {n: _curves(2, 20) for n in physical["configurations"]}}
    monkeypatch.setattr(ps, "_curves", lambda part_dir, res: curves[res["profile"]])
    blocks = ps.profiles_side_by_side(course, physical, tmp_path, tmp_path / "c", tmp_path / "p")
    captions = {b["path"].stem: b["caption"] for b in blocks if b["kind"] == "figure"}
    fig5 = captions["policy_search_profiles_fig5_no_baseline"]
    assert "Divergence over" not in fig5 and "30 trials" not in fig5
    assert "course profile (left) (10 trials x 30 iterations each): no baseline, alpha=0.1, 2 diverged " \
           "(at iterations 7 and 20)" in fig5
    assert ("physical profile (right) (2 trials x 20 iterations each; no 95% band: fewer than 4 "
            "trials)") in fig5
    assert "mean baseline" not in fig5  # not drawn in these panels
    fig8 = captions["policy_search_profiles_fig8_learned_variance"]
    from robolearn.policy_search.experiments import COURSE_VARIANTS, LAB_METHODS

    table = ps.COURSE_SET | COURSE_VARIANTS | ps.COMPARISON | LAB_METHODS
    assert "-60.05" not in fig8 and table[ps.COURSE_SIGMA][0] not in fig8  # that curve is not drawn
    for key, _title, members in ps.FIGURES:
        text = captions[f"policy_search_profiles_{key}"]
        for m in members:  # a curve drawn is named, one not drawn is not
            assert (table[m][0] in text) == (m in curves["course"]), (key, m)
    assert len(set(captions.values())) == len(captions)


def test_symlog_axis_has_a_labelled_tick_near_the_final_value():
    """Figure 6 had two y ticks (-1e4, -1e5): its final value, about -1.8e3, could not be read."""
    values = np.linspace(-2e5, -1.8e3, 100)[None, :] * np.ones((10, 1))
    fig = new_figure()
    ax = fig.subplots()
    plots.draw_curves(ax, [("mean baseline", values)], symlog=True)
    fig.canvas.draw()
    lo, hi = ax.get_ylim()
    ticks = [t for t in ax.get_yticks() if lo <= t <= hi]
    assert any(-1.8e3 * 2.5 <= t <= -1.8e3 / 2.5 for t in ticks)  # within a factor 2.5
    assert lo <= -2e5 and hi >= -1.8e3 and len(ticks) >= 5
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert "-2e3" in labels and "-1e5" in labels
