"""``robolearn reproduce``: report files, caching of finished parts, provenance."""

from __future__ import annotations

import json

import pytest

from robolearn import reproduce as rep
from robolearn.cli import main
from robolearn.spinbot import report as spinbot_report


@pytest.fixture
def only_model_learning(monkeypatch):
    monkeypatch.setattr(rep, "parts_for", lambda opt: [("model_learning", spinbot_report.part)])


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


def test_profiles_side_by_side_table():
    def conf(label, ret, div=False):
        return {"label": label, "final_mean_return": ret, "final_ci95": [ret - 1, ret + 1],
                "diverged": div}

    course = {"trials": 4, "iterations": 60, "samples": 25,
              "configurations": {"a": conf("alpha 0.1", -1700.0), "b": conf("none", -1e9, True)}}
    physical = {"trials": 2, "iterations": 30, "samples": 25,
                "configurations": {"a": conf("alpha 0.1", -400.0)}}
    from robolearn.policy_search.report import profiles_side_by_side

    heading, text, table = profiles_side_by_side(course, physical)
    assert heading["kind"] == "heading"
    assert table["header"] == ["configuration", "course profile", "physical profile"]
    assert table["rows"] == [["alpha 0.1", "-1700 [-1701, -1699]", "-400 [-401, -399]"]]
    assert "course 4 x 60, physical 2 x 30" in text["text"]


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
                                   "policy_search_course", "exploration"}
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
