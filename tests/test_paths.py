"""Every command that writes files accepts a relative path from any working directory.

Each case runs as a subprocess, exactly as a user types it, from a working
directory that is not the repository root, with a relative output path that
contains a space and a non-ASCII character. The files must land where the
user expects them: relative to the working directory. (A relative ``--out``
of ``robolearn reproduce`` used to be joined to itself.)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
OUT = "out dir é"  # relative, with a space and a non-ASCII character
THETA = "0,0,0,0,0,0,0,0,0,0"


def rl(*args: str) -> list[str]:
    """``robolearn ARGS`` as a user runs it (the interpreter of this test run)."""
    return [sys.executable, "-m", "robolearn", *args]


def experiment(name: str, *args: str) -> list[str]:
    return [sys.executable, str(REPO / "experiments" / f"{name}.py"), *args]


# id -> (commands run in order, files expected under the relative output folder)
CASES: dict[str, tuple[list[list[str]], list[str]]] = {
    "reproduce": (
        [rl("reproduce", "--quick", "--only", "model_learning", "--out", f"{OUT}/r", "-q")],
        ["r/report.md", "r/report.html", "r/results.json",
         "r/model_learning/course/spinbot_prediction_train.png",
         "r/gallery/spinbot_prediction_train.png"]),
    "spinbot simulate": (
        [rl("spinbot", "simulate", "--samples", "200", "--out", f"{OUT}/d.txt")],
        ["d.txt"]),
    "simulate": (
        [rl("simulate", "--model", "pend2d", "--samples", "200", "--out", f"{OUT}/p.npz")],
        ["p.npz"]),
    "spinbot evaluate": (
        [rl("spinbot", "simulate", "--samples", "200", "--out", f"{OUT}/d.txt"),
         rl("spinbot", "evaluate", f"{OUT}/d.txt", "--out", f"{OUT}/ev")],
        ["ev/spinbot_prediction_train.png", "ev/spinbot_residuals_test.pdf"]),
    "gridworld solve --plot": (
        [rl("gridworld", "solve", "--horizon", "3", "--plot", f"{OUT}/gw")],
        ["gw/gridworld_finite_T3_deterministic.png", "gw/gridworld_finite_T3_deterministic_mesh.pdf"]),
    "throw render": (
        [rl("throw", "render", "--theta", THETA, "--renderer", "schematic",
            "--out", f"{OUT}/t.png")],
        ["t.png", "t.pdf"]),
    "search run + plot": (
        [rl("search", "run", "--trials", "1", "--iterations", "2", "--samples", "3",
            "--workers", "1", "--out", f"{OUT}/run", "-q"),
         rl("search", "plot", f"{OUT}/run", "--out", f"{OUT}/fig.png")],
        ["run/summary.json", "run/results.npz", "fig.png", "fig.pdf"]),
    "experiments/spinbot_figure1.py": (
        [experiment("spinbot_figure1", "--quick", "--out", f"{OUT}/sf")],
        ["sf/course/spinbot_prediction_train.png", "sf/simulated/spinbot_prediction_test.png"]),
    "experiments/gridworld_figures.py": (
        [experiment("gridworld_figures", "--quick", "--out", f"{OUT}/gf")],
        ["gf/gridworld_world.png", "gf/gridworld_summary.json"]),
    "experiments/exploration.py": (
        [experiment("exploration", "--quick", "--out", f"{OUT}/ex")],
        ["ex/exploration_learning_curves.png", "ex/exploration.json"]),
    "experiments/identification_study.py": (
        [experiment("identification_study", "--quick", "--models", "spinbot", "--out", f"{OUT}/id")],
        ["id/identification_study_spinbot.png", "id/identification_study_spinbot.json"]),

    "python -m benchmarks": (
        [[sys.executable, "-m", "benchmarks", "--quick", "--only", "identification",
          "--out", f"{OUT}/bench.json"]],
        ["bench.json"]),
}


#: the slowest case (~20 s) runs with ``-m slow``; its paths go through the same helpers
SLOW_CASES = {
    "experiments/policy_search_figures.py": (
        [experiment("policy_search_figures", "--quick", "--profiles", "course", "--out", f"{OUT}/ps")],
        ["ps/policy_search_course_fig5_no_baseline.png", "ps/policy_search_results.json"]),
}
CASES |= SLOW_CASES


@pytest.mark.parametrize("case", [pytest.param(c, marks=pytest.mark.slow) if c in SLOW_CASES else c
                                  for c in CASES])
def test_relative_output_from_another_directory(case, tmp_path):
    commands, expected = CASES[case]
    cwd = tmp_path / "somewhere else"
    cwd.mkdir()
    env = os.environ | {"MPLBACKEND": "Agg",
                        "PYTHONPATH": os.pathsep.join(filter(None, [str(REPO),
                                                                    os.environ.get("PYTHONPATH")]))}
    for cmd in commands:
        proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, f"{cmd}: exit {proc.returncode}\n{proc.stderr[-2000:]}"
        assert "Traceback" not in proc.stderr
    missing = [f for f in expected if not (cwd / OUT / f).is_file()]
    assert not missing, f"{case}: not written where expected: {missing}"
    # nothing landed relative to the repository or doubled inside the output folder
    assert not list((cwd / OUT).rglob(OUT)), "output path joined to itself"
    if case == "reproduce":
        md = (cwd / OUT / "r" / "report.md").read_text(encoding="utf-8")
        results = json.loads((cwd / OUT / "r" / "results.json").read_text(encoding="utf-8"))
        assert results["numbers"]["model_learning"]
        from robolearn.report import broken_links

        assert broken_links(cwd / OUT / "r" / "report.md") == [], md[:500]


#: every writing command, its output argument last (in-process: the checks come before any work)
WRITERS = {
    "reproduce": ["reproduce", "--quick", "--only", "model_learning", "--out"],
    "spinbot simulate": ["spinbot", "simulate", "--samples", "10", "--out"],
    "simulate": ["simulate", "--model", "pend2d", "--samples", "10", "--out"],
    "spinbot evaluate": ["spinbot", "evaluate", "afile", "--out"],
    "throw render": ["throw", "render", "--theta", THETA, "--renderer", "schematic", "--out"],
    "search run": ["search", "run", "--trials", "1", "--iterations", "1", "--samples", "2",
                   "--workers", "1", "--out"],
    "search plot": ["search", "plot", "afile", "--out"],
    "gridworld solve --plot": ["gridworld", "solve", "--horizon", "2", "--plot"],
}


#: (command, bad output path); loose figures may go into the current folder (``--plot .``)
BAD_OUTPUTS = [(c, o) for c in WRITERS for o in ("afile/sub", "afile/sub/x.png", ".", "sub/../.")
               if not (c == "gridworld solve --plot" and o in (".", "sub/../."))]


@pytest.mark.parametrize(("command", "out"), BAD_OUTPUTS)
def test_bad_output_path_is_one_error_line_naming_it(command, out, tmp_path, monkeypatch, capsys):
    from robolearn.cli import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("keep me")
    assert main([*WRITERS[command], out]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert (out in err or str(Path(out)) in err) and ".tmp" not in err  # argparse's Path() may normalise
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]  # nothing written
    assert (tmp_path / "afile").read_text() == "keep me"


@pytest.mark.parametrize("out", ["afile", ""])
def test_reproduce_refuses_a_file_or_an_empty_out(out, tmp_path, monkeypatch, capsys):
    from robolearn.cli import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("keep me")
    assert main([*WRITERS["reproduce"], out]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --out: ") and err.count("\n") == 1
    assert (out or "empty path") in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_writers_name_the_users_path_not_their_temporary_file(tmp_path):
    from robolearn.errors import RobolearnError
    from robolearn.io import atomic_write_text, output_file, write_json

    (tmp_path / "f").write_text("x")
    with pytest.raises(RobolearnError, match=r"f/g\.json: cannot write") as exc:
        write_json(tmp_path / "f" / "g.json", {})
    assert ".tmp" not in str(exc.value)
    with pytest.raises(RobolearnError, match="is a folder"):
        atomic_write_text(tmp_path, "x")
    for bad, msg in ((tmp_path, "is a folder"), (tmp_path / "f" / "x.png", "is a file, not a folder"),
                     ("", "empty path"), (tmp_path / "x.avi", "unsupported suffix")):
        with pytest.raises(RobolearnError, match=msg):
            output_file(bad, "--out", suffixes=(".png",))
    assert output_file(tmp_path / "new" / "x.png", "--out", suffixes=(".png",)).name == "x.png"
