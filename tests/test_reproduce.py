"""``robolearn reproduce``: report files, caching of finished parts, provenance."""

from __future__ import annotations

import json

import pytest

from robolearn import reproduce as rep
from robolearn.cli import main
from robolearn.spinbot import report as spinbot_report


@pytest.fixture
def only_model_learning(monkeypatch):
    monkeypatch.setattr(rep, "parts_for", spinbot_report.parts)


def test_parts_are_declared_by_the_strands_and_reproduce_names_none():
    from pathlib import Path

    specs = rep.parts_for(rep.Options())
    assert [s.name for s in specs] == ["model_learning", "identification", "gridworld",
                                       "policy_search_course", "policy_search_physical", "exploration"]
    assert [s.name for s in rep.parts_for(rep.Options(profiles=("physical",)))][3:5] == [
        "policy_search_physical", "exploration"]
    gallery = [f"{s.name}/{rel}" for s in specs for rel, _ in s.gallery]
    assert gallery[0] == "model_learning/course/spinbot_prediction_train.png"
    assert "policy_search_course/best_throw_course.png" in gallery and len(gallery) == 17
    (cmp,) = [c for s in specs for c in s.comparisons]
    assert cmp.name == "policy_search_profiles"
    assert cmp.parts == ("policy_search_course", "policy_search_physical")
    source = Path(rep.__file__).read_text(encoding="utf-8")
    for strand in ("spinbot", "identification", "gridworld", "policy_search", "exploration",
                   "model_learning"):
        assert strand not in source, strand


def test_a_comparison_follows_the_later_of_its_parts(tmp_path, monkeypatch):
    from robolearn.report import Comparison, Part, PartSpec, paragraph

    def run(label):
        return lambda out, opt: Part(label, [paragraph(f"{label} text")], {"value": len(label)})

    def blocks(a, b, folder, dir_a, dir_b):
        assert folder == tmp_path / "a_vs_b" and folder.is_dir() and dir_b == tmp_path / "b"
        return [paragraph(f"compared {a['value']} with {b['value']}")]

    both = Comparison("a_vs_b", ("a", "b"), blocks, lambda a, b: {"sum": a["value"] + b["value"]})
    specs = [PartSpec("b", run("Bee"), order=2, comparisons=(both,)), PartSpec("a", run("A"), order=1),
             PartSpec("c", run("Cee"), order=3)]
    monkeypatch.setattr(rep, "parts_for", lambda opt: sorted(specs, key=lambda s: s.order))
    rep.reproduce(tmp_path, rep.Options(quick=True), log=lambda m: None)
    md = (tmp_path / "report.md").read_text()
    assert md.index("Bee text") < md.index("compared 1 with 3") < md.index("## Cee")
    numbers = json.loads((tmp_path / "results.json").read_text())["numbers"]
    assert list(numbers) == ["a", "b", "c", "a_vs_b"] and numbers["a_vs_b"] == {"sum": 4}
    # with one of its parts left out, the comparison is too
    rep.reproduce(tmp_path / "one", rep.Options(quick=True), log=lambda m: None, only=("b", "c"))
    assert "compared" not in (tmp_path / "one" / "report.md").read_text()
    assert "a_vs_b" not in json.loads((tmp_path / "one" / "results.json").read_text())["numbers"]


def test_progress_is_logged_and_the_cli_shows_it(tmp_path, monkeypatch, caplog, capsys):
    """The library logs its progress lines (logger robolearn.reproduce, INFO) and prints
    nothing itself; the CLI shows them on stderr, and --quiet does not."""
    import logging

    from robolearn.cli import main
    from robolearn.report import Part, PartSpec, paragraph

    spec = PartSpec("a", lambda out, opt: Part("A", [paragraph("text")], {"value": 1}), order=1)
    monkeypatch.setattr(rep, "parts_for", lambda opt: [spec])
    with caplog.at_level(logging.INFO, logger="robolearn.reproduce"):
        rep.reproduce(tmp_path / "lib", rep.Options(quick=True))
    assert [r.name for r in caplog.records] == ["robolearn.reproduce"] * 2
    assert caplog.records[0].getMessage() == "[1/1] a ..."
    assert capsys.readouterr().err == ""
    assert main(["reproduce", "--quick", "--out", str(tmp_path / "cli")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "[1/1] a ..." and err[1].startswith("[1/1] a: done in ")
    assert main(["reproduce", "--quick", "--quiet", "--out", str(tmp_path / "quiet")]) == 0
    assert capsys.readouterr().err == ""
    assert not logging.getLogger("robolearn").handlers[1:]  # the CLI's handler is gone again


def test_report_and_reuse(tmp_path, only_model_learning):
    opt = rep.Options(quick=True, course_data=None)
    logs: list[str] = []
    summary = rep.reproduce(tmp_path, opt, log=logs.append)
    md = (tmp_path / "report.md").read_text()
    html = (tmp_path / "report.html").read_text()
    assert "Model learning" in md and "simulated, friction" in md
    assert md.count("![") >= 3 and "data:image/png;base64," in html
    assert all((tmp_path / "model_learning" / "simulated" / f).is_file()
               for f in ("spinbot_prediction_test.png", "spinbot_prediction_test.pdf"))
    results = json.loads((tmp_path / "results.json").read_text())
    numbers = results["numbers"]["model_learning"]
    assert numbers["simulated, noise-free"]["m2"] == pytest.approx(1.5, rel=1e-6)
    assert results["provenance"]["packages"]["mujoco"]
    assert summary["timings"]["reused"] == []
    # A second run reuses the finished part instead of recomputing it ...
    logs.clear()
    again = rep.reproduce(tmp_path, opt, log=logs.append)
    assert again["timings"]["reused"] == ["model_learning"]
    assert any("reusing" in line for line in logs)
    # ... unless the configuration changed or a figure went missing.
    (tmp_path / "model_learning" / "simulated" / "spinbot_prediction_test.png").unlink()
    third = rep.reproduce(tmp_path, opt, log=logs.append)
    assert third["timings"]["reused"] == []
    fourth = rep.reproduce(tmp_path, rep.Options(quick=True, seed=1), log=logs.append)
    assert fourth["timings"]["reused"] == []


def test_course_result_in_the_report(tmp_path, only_model_learning, course_data_path):
    rep.reproduce(tmp_path, rep.Options(quick=True, course_data=str(course_data_path)),
                  log=lambda m: None)
    md = (tmp_path / "report.md").read_text()
    assert "1.5767" in md and "implausible" in md
    numbers = json.loads((tmp_path / "results.json").read_text())["numbers"]["model_learning"]
    assert numbers["course data"]["m1"] == pytest.approx(-0.073, abs=1e-3)
    assert (tmp_path / "model_learning" / "course" / "spinbot_prediction_test.png").is_file()
    (thumb,) = (tmp_path / "gallery").glob("*.png")  # the README gallery: small copies
    assert thumb.name == "spinbot_prediction_train.png"
    assert thumb.stat().st_size < (tmp_path / "model_learning" / "course" / thumb.name).stat().st_size


def test_cli_bad_course_data_is_one_line(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path), "--course-data", "nope.txt"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: nope.txt") and err.count("\n") == 1


def test_filmstrip_says_how_it_was_drawn(tmp_path, monkeypatch):
    import numpy as np

    import robolearn.throw.render as render

    monkeypatch.setattr(render, "gl_backend", lambda: None)
    from robolearn.policy_search.report import throw_filmstrip

    fig = throw_filmstrip(np.zeros(10), "course", tmp_path / "strip.png", "zero weights")
    assert "schematic drawn from the MuJoCo rollout" in fig["caption"]
    assert (tmp_path / "strip.png").stat().st_size > 5000
    assert (tmp_path / "strip.pdf").is_file()


NAMES = ("fig5_no_baseline_a0.1", "fig6_mean_baseline_a0.1", "fig7_mean_baseline_a0.2",
         "fig7_mean_baseline_a0.4", "fig8_learned_sigma_a0.4", "fig8_fixed_sigma_a0.4",
         "natural_kl2", "em_lambda7", "cma")


def _profile(finals, *, diverged=(), trials=4, iterations=60, width=1.0, profile="course"):
    """Synthetic run_figures numbers: ``finals`` maps configuration -> final mean return."""
    from robolearn.policy_search.experiments import COMPARISON, COURSE_SET

    confs = {}
    for name in NAMES:
        ret = finals.get(name, finals.get("fig7_mean_baseline_a0.4") if name == "fig8_fixed_sigma_a0.4"
                         else -1000.0)
        div = trials if name in diverged else 0
        confs[name] = {"label": (COURSE_SET | COMPARISON)[name][0],
                       "final_mean_return": None if div else ret,
                       "final_ci95": [None, None] if div else [ret - width, ret + width],
                       "diverged": bool(div), "diverged_trials": div, "trials": trials,
                       "iterations": iterations, "best_theta_return": None if div else ret + 1.0,
                       "best_theta": [0.0] * 10}
    return {"profile": profile, "quick": True, "seed": 0, "trials": trials, "iterations": iterations,
            "samples": 25, "configurations": confs}


COURSE_LIKE = {"fig6_mean_baseline_a0.1": -1700.0, "fig7_mean_baseline_a0.2": -300.0,
               "fig7_mean_baseline_a0.4": -60.0, "fig8_learned_sigma_a0.4": -20.0,
               "natural_kl2": -500.0, "em_lambda7": -800.0, "cma": -40.0}


def test_defaults_run_both_profiles(tmp_path, monkeypatch):
    from robolearn.errors import ParameterError
    from robolearn.throw.profiles import PROFILES

    assert rep.Options().profiles == tuple(PROFILES) == ("course", "physical")
    assert rep.Options(profiles=["physical"]).profiles == ("physical",)
    with pytest.raises(ParameterError, match=r"--profile: unknown profile 'moon' \(choose from course, ph"):
        rep.Options(profiles=("course", "moon"))
    with pytest.raises(ParameterError, match="no profile"):
        rep.Options(profiles=())
    assert [s.name for s in rep.parts_for(rep.Options()) if s.name.startswith("policy_search")] == [
        "policy_search_course", "policy_search_physical"]
    seen = {}

    def fake(out, opt, **kw):
        seen["profiles"] = opt.profiles
        return {"files": [], "timings": {"wall_seconds": {}, "reused": []}}

    monkeypatch.setattr(rep, "reproduce", fake)
    assert main(["reproduce", "--quick", "--out", str(tmp_path / "a")]) == 0
    assert seen["profiles"] == ("course", "physical")
    assert main(["reproduce", "--quick", "--profile", "physical", "--out", str(tmp_path / "b")]) == 0
    assert seen["profiles"] == ("physical",)


def test_profile_choice_does_not_invalidate_the_other_parts():
    both, one = rep.Options(), rep.Options(profiles=("course",))
    assert rep.cache_key(both, "policy_search_course") == rep.cache_key(one, "policy_search_course")
    assert rep.cache_key(both, "gridworld") == rep.cache_key(one, "gridworld")


def test_physics_paragraph_keeps_the_course_conclusions():
    from robolearn.policy_search.report import physics_changes, profile_comparison

    course = _profile(COURSE_LIKE, diverged=("fig5_no_baseline_a0.1",))
    physical = _profile({k: 10 * v for k, v in COURSE_LIKE.items()}, diverged=("fig5_no_baseline_a0.1",),
                        trials=2, iterations=30, profile="physical")
    cmp = profile_comparison(course, physical)
    assert cmp["course"]["best_alpha"] == cmp["physical"]["best_alpha"] == 0.4
    assert cmp["course"]["learned_sigma_wins"] and cmp["physical"]["learned_sigma_wins"]
    assert cmp["course"]["best_method"] == cmp["physical"]["best_method"] == "fig8_learned_sigma_a0.4"
    assert cmp["physical"]["no_baseline_diverged"] == [2, 2]
    assert cmp["physical"]["best_final_return"] == -200.0
    text = physics_changes(cmp)
    assert "still diverges (4/4 course trials, 2/2 physical trials)" in text
    calm = physics_changes(profile_comparison(_profile(COURSE_LIKE), _profile(COURSE_LIKE, iterations=30)))
    assert "does not diverge on either profile within this run's 60 (course) and 30 (physical)" in calm
    assert "alpha 0.4 on the course profile and alpha 0.4 on the physical one (the same conclusion);" in text
    assert "learned variance wins (-20 against fixed -60) on the course profile" in text
    assert "learned variance wins (-200 against fixed -600) on the physical one" in text
    assert "the conclusion changes" not in text and "not resolved" not in text
    assert "-20 on the course profile and -200 on the physical one" in text


def test_physics_paragraph_reports_changed_conclusions():
    from robolearn.policy_search.report import physics_changes, profile_comparison

    course = _profile(COURSE_LIKE, diverged=("fig5_no_baseline_a0.1",))
    physical = _profile({"fig6_mean_baseline_a0.1": -90.0, "fig7_mean_baseline_a0.2": -50.0,
                         "fig7_mean_baseline_a0.4": -70.0, "fig8_learned_sigma_a0.4": -80.0,
                         "natural_kl2": -95.0, "em_lambda7": -99.0, "cma": -30.0},
                        trials=2, iterations=30, width=30.0, profile="physical")
    cmp = profile_comparison(course, physical)
    assert cmp["physical"]["best_alpha"] == 0.2 and not cmp["physical"]["best_alpha_resolved"]
    assert cmp["course"]["best_alpha_resolved"]
    both = physics_changes(profile_comparison(_profile(COURSE_LIKE, width=1e3), physical))
    assert "(the conclusion changes, but on both profiles the 95% intervals of the best two overlap" in both
    assert cmp["physical"]["learned_sigma_wins"] is False
    assert cmp["physical"]["best_method"] == "cma"
    assert cmp["course"]["best_method"] == "fig8_learned_sigma_a0.4"
    text = physics_changes(cmp)
    assert "with rigid-body physics the no-baseline run no longer diverges" in text
    assert "4/4 course trials and 0/2 physical trials diverged" in text
    assert ("alpha 0.4 on the course profile and alpha 0.2 on the physical one "
            "(the conclusion changes, but on the physical profile the 95% intervals of the best two "
            "overlap, so this run does not resolve that ranking)") in text
    assert ("fixed variance wins (-70 against learned -80) on the physical one "
            "(the conclusion changes, but on the physical profile") in text
    assert "CMA-ES (popsize 25) on the physical one (the conclusion changes, but" in text
    # and the other direction of the divergence sentence
    flipped = physics_changes(profile_comparison(physical, course))
    assert "makes the no-baseline run diverge where the course's did not" in flipped


def _write_runs(folder, res):
    import numpy as np

    runs = folder / "runs" / "quick" / "seed0" / res["profile"]
    rng = np.random.default_rng(0)
    for name in NAMES:
        if name == "fig8_fixed_sigma_a0.4":
            continue  # run once, as fig7_mean_baseline_a0.4
        (runs / name).mkdir(parents=True)
        curve = -1000 * np.exp(-np.arange(res["iterations"]) / 10) + rng.normal(size=(res["trials"], 1))
        np.savez(runs / name / "results.npz", mean_returns=curve)


def test_profiles_side_by_side_blocks(tmp_path):
    from robolearn.policy_search.report import profiles_side_by_side

    course = _profile(COURSE_LIKE, diverged=("fig5_no_baseline_a0.1",))
    physical = _profile({k: 10 * v for k, v in COURSE_LIKE.items()}, trials=2, iterations=30,
                        profile="physical")
    heading, text, setting, table, *rest = profiles_side_by_side(course, physical)
    assert heading["kind"] == "heading" and text["text"].startswith("**What rigid-body physics changes.**")
    assert table["header"] == ["configuration", "course profile", "physical profile"]
    assert table["rows"][0] == ["no baseline, alpha=0.1", "diverged (4/4 trials)", "-1000 [-1001, -999]"]
    assert table["rows"][1] == ["mean baseline, alpha=0.1", "-1700 [-1701, -1699]",
                                "-1.7e+04 [-1.7e+04, -1.7e+04]"]
    assert "course 4 x 60, physical 2 x 30" in setting["text"]
    _title, throws = rest
    ls = "learned sigma (log sigma, sigma_min=0.1), alpha=0.4"
    assert throws["rows"] == [["course", ls, -19.0, -20.0], ["physical", ls, -199.0, -200.0]]
    # with the parts' folders: the two-panel Figures 5-8 and comparison, and both best throws
    for name, res in (("course", course), ("physical", physical)):
        _write_runs(tmp_path / name, res)
        (tmp_path / name / f"best_throw_{name}.png").write_bytes(b"png")
    blocks = profiles_side_by_side(course, physical, tmp_path / "both", tmp_path / "course",
                                   tmp_path / "physical")
    figs = [b for b in blocks if b["kind"] == "figure"]
    assert [f["path"].name for f in figs] == [
        "policy_search_profiles_fig5_no_baseline.png", "policy_search_profiles_fig6_mean_baseline.png",
        "policy_search_profiles_fig7_learning_rates.png", "policy_search_profiles_fig8_learned_variance.png",
        "policy_search_profiles_comparison.png", "policy_search_profiles_all_methods.png",
        "best_throw_course.png", "best_throw_physical.png"]
    assert all(f["path"].is_file() for f in figs)
    assert "Course: Without a baseline" in figs[0]["caption"] and "Physical: " in figs[0]["caption"]


def test_report_sets_the_profiles_side_by_side(tmp_path, monkeypatch):
    from robolearn.report import Part, check_report

    def fake(res):
        def run(out, opt):
            _write_runs(out, res)
            return Part(f"Policy search ({res['profile']} profile)", [], res)
        return run

    course = _profile(COURSE_LIKE, diverged=("fig5_no_baseline_a0.1",))
    physical = _profile({k: 10 * v for k, v in COURSE_LIKE.items()}, trials=2, iterations=30,
                        profile="physical")
    from robolearn.policy_search.report import SIDE_BY_SIDE
    from robolearn.report import PartSpec

    monkeypatch.setattr(rep, "parts_for", lambda opt: [
        PartSpec("policy_search_course", fake(course), 40),
        PartSpec("policy_search_physical", fake(physical), 40, comparisons=(SIDE_BY_SIDE,))])
    rep.reproduce(tmp_path, rep.Options(quick=True), log=lambda m: None)
    md = (tmp_path / "report.md").read_text()
    assert md.index("## Policy search (physical profile)") < md.index("side by side")
    assert "Without a baseline 4/4 course trials and 0/2 physical trials diverged" in md
    assert md.count("policy_search_profiles/policy_search_profiles_") == 6  # + all methods
    assert check_report(tmp_path) == []
    numbers = json.loads((tmp_path / "results.json").read_text())["numbers"]
    assert numbers["policy_search_profiles"]["physical"]["best_final_return"] == -200.0
    assert numbers["policy_search_profiles"]["course"]["no_baseline_diverged"] == [4, 4]


def test_markdown_escapes_table_pipes_and_links_resolve(tmp_path):
    from robolearn import report as rp

    (tmp_path / "sub dir").mkdir()
    (tmp_path / "sub dir" / "f.png").write_bytes(b"png")
    blocks = [rp.table(["estimator", "||grad R||"], [["REINFORCE", 1.5]]),
              rp.figure(tmp_path / "sub dir" / "f.png", "a [0, 1] caption")]
    md = rp.to_markdown(blocks, tmp_path)
    assert "| estimator | \\|\\|grad R\\|\\| |" in md  # one header row of two cells
    assert rp.links(md) == ["sub dir/f.png"]
    (tmp_path / "report.md").write_text(md + "\n![gone](missing.png) [web](https://x.org)\n")
    assert rp.broken_links(tmp_path / "report.md") == ["missing.png"]
    problems = rp.check_report(tmp_path)
    assert any("report.html: missing" in p for p in problems)
    assert any("'missing.png' does not resolve" in p for p in problems)
    (tmp_path / "report.md").write_text(md)
    (tmp_path / "report.html").write_text("<html/>")
    (tmp_path / "results.json").write_text("{}")
    assert rp.check_report(tmp_path) == []


def test_relative_out_is_not_joined_to_itself(tmp_path, monkeypatch, only_model_learning):
    monkeypatch.chdir(tmp_path)
    rep.reproduce("rel out", rep.Options(quick=True), log=lambda m: None)
    from robolearn.report import check_report

    assert check_report(tmp_path / "rel out") == []
    assert (tmp_path / "rel out" / "model_learning" / "simulated" / "spinbot_prediction_train.png").is_file()


def _same_file(a, b) -> bool:
    return a.read_bytes() == b.read_bytes()


def _numbers(out, seed, only):
    rep.reproduce(out, rep.Options(quick=True, seed=seed), log=lambda m: None, only=only)
    return json.loads((out / "results.json").read_text())


def test_seed_reaches_the_fast_stochastic_parts(tmp_path):
    only = ("model_learning", "gridworld")
    one, two = _numbers(tmp_path / "s1", 1, only), _numbers(tmp_path / "s2", 2, only)
    for part in only:
        assert one["numbers"][part] != two["numbers"][part], part
    assert one["numbers"]["gridworld"]["expected_return"]["seed"] == 1
    again = _numbers(tmp_path / "again", 1, only)
    assert again == one  # results.json: no wall time, no path of the run folder
    assert _same_file(tmp_path / "again" / "results.json", tmp_path / "s1" / "results.json")
    timings = json.loads((tmp_path / "s1" / "timings.json").read_text())
    assert set(timings["wall_seconds"]) == set(only)
    text = (tmp_path / "s1" / "results.json").read_text()
    assert '"nan"' not in text and '"seconds"' not in text and '"wall_seconds"' not in text


@pytest.mark.slow
def test_seed_reaches_every_part_and_fixes_results_json(tmp_path):
    one, two = _numbers(tmp_path / "s1", 1, None), _numbers(tmp_path / "s2", 2, None)
    assert set(one["numbers"]) == {"model_learning", "identification", "gridworld",
                                   "policy_search_course", "policy_search_physical",
                                   "policy_search_profiles", "exploration"}
    for part in one["numbers"]:
        assert one["numbers"][part] != two["numbers"][part], part
    _numbers(tmp_path / "again", 1, None)
    assert _same_file(tmp_path / "again" / "results.json", tmp_path / "s1" / "results.json")


def _conf(label, ret, diverged=0, trials=4, iterations=60):
    return {"label": label, "final_mean_return": ret, "diverged": bool(diverged),
            "diverged_trials": diverged, "trials": trials, "iterations": iterations}


def test_policy_search_captions_follow_the_run():
    from robolearn.policy_search.report import captions

    confs = {"fig5_no_baseline_a0.1": _conf("none", -2000.0),
             "fig6_mean_baseline_a0.1": _conf("a0.1", -2.7e4),
             "fig7_mean_baseline_a0.2": _conf("a0.2", -584.0),
             "fig7_mean_baseline_a0.4": _conf("a0.4", -64.7),
             "fig8_learned_sigma_a0.4": _conf("ls", -20.3),
             "natural_kl2": _conf("nat", -3e4), "em_lambda7": _conf("em", -5e4),
             "cma": _conf("cma", -44.2)}
    calm = captions(confs, None)
    assert "explodes" not in calm["fig5_no_baseline"]
    assert "no trial diverged within 60 iterations" in calm["fig5_no_baseline"]
    assert calm["fig7_learning_rates"].startswith("Larger steps learn faster")
    assert "lifts the noise plateau" in calm["fig8_learned_variance"]
    confs["fig5_no_baseline_a0.1"] = _conf("none", float("nan"), diverged=3)
    confs["fig7_mean_baseline_a0.2"] = _conf("a0.2", -5e4)
    wild = captions(confs, None)
    assert "3/4 trials diverged" in wild["fig5_no_baseline"]
    assert wild["fig7_learning_rates"].startswith("The step sizes do not order")


def test_horizon_answer_names_ties():
    from types import SimpleNamespace

    from robolearn.gridworld.report import _horizon_answer

    sw = SimpleNamespace(optimal_sets=[[0, 1, 2, 3, 4], [0, 4], [0, 4], [1], [1]])
    assert _horizon_answer(sw) == ("T = 1: down or right or up or left or stay (tied); "
                                   "T = 2..3: down or stay (tied); T = 4..5: right")


def test_gradient_variance_legend_has_one_entry_per_estimator_and_theta(tmp_path, monkeypatch):
    from robolearn.exploration import plots

    rows = [{"point": p, "method": m, "factor": f, "relative_variance": 1.0 + f, "cosine": 0.5,
             "cosine_se": 0.01} for p in ("theta = 0", "mid", "end")
            for m in ("episode", "reinforce", "gpomdp") for f in (0.5, 2.0)]
    legends = []
    real = plots.save_figure
    monkeypatch.setattr(plots, "save_figure",
                        lambda fig, path: legends.extend(fig.legends) or real(fig, path))
    plots.plot_variance({"variance": rows, "sigmas": {"episode": 10, "reinforce": 5.25},
                         "settings": {"episodes": 25}}, tmp_path / "v")
    (legend,) = legends
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels == ["episode-based", "step-based REINFORCE", "step-based G(PO)MDP",
                      "at theta = 0", "at mid", "at end"]
    assert (tmp_path / "v.png").is_file()
