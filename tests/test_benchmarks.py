"""``python -m benchmarks``: a partial run merges into the table instead of replacing it."""

from __future__ import annotations

import json

import pytest

from benchmarks.__main__ import main, merge


def _row(bench: str, case: str, module: str | None = None) -> dict:
    r = {"benchmark": bench, "case": case, "value": 1.0, "unit": "s", "baseline": "", "ratio": None,
         "target": ""}
    return r | ({"module": module} if module else {})


def test_merge_replaces_only_the_rerun_modules():
    previous = {"rows": [_row("throw", "old"), _row("spinbot generation", "old spin"),
                         _row("grid", "g", "bench_gridworld")],
                "wall_seconds": {"bench_throw": 1.0, "bench_spinbot": 2.0, "bench_gridworld": 3.0}}
    rows, timings = merge(previous, [_row("spinbot generation", "new", "bench_spinbot")],
                          {"bench_spinbot": 5.0})
    assert [r["case"] for r in rows] == ["old", "new", "g"]  # module order kept
    assert timings == {"bench_throw": 1.0, "bench_spinbot": 5.0, "bench_gridworld": 3.0}


def test_merge_of_a_part_replaces_only_its_benchmarks():
    previous = {"rows": [_row("stacking", "s", "bench_identification"),
                         _row("excitation condition number", "old", "bench_identification"),
                         _row("grid", "g", "bench_gridworld")],
                "wall_seconds": {"bench_gridworld": 3.0, "bench_identification": 480.0}}
    rows, timings = merge(previous, [_row("excitation condition number", "new", "bench_identification")],
                          {}, frozenset({"bench_identification"}))
    assert [r["case"] for r in rows] == ["g", "s", "new"]
    assert timings == previous["wall_seconds"]  # the full run's time stays


def test_unknown_part_is_refused(capsys):
    with pytest.raises(SystemExit):
        main(["--only", "identification:nope"])
    assert "bench_identification has no part 'nope' (choose from regressor" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--only", "gridworld:x"])
    assert "(it has no parts)" in capsys.readouterr().err


def test_only_keeps_the_other_rows_of_the_file(tmp_path):
    out = tmp_path / "results.json"
    other = _row("throw", "kept", "bench_throw")
    out.write_text(json.dumps({"quick": True, "rows": [other], "wall_seconds": {"bench_throw": 9.0},
                               "date": "2020-01-01"}))
    assert main(["--quick", "--only", "identification", "--out", str(out)]) == 0
    saved = json.loads(out.read_text())
    assert saved["rows"][0] == other and len(saved["rows"]) > 1
    assert {r["module"] for r in saved["rows"][1:]} == {"bench_identification"}
    assert [e["modules"] for e in saved["reruns"]] == [["bench_identification"]]
    assert saved["date"] == "2020-01-01"
    assert "kept" in saved["table"]
    # a quick partial run never lands in a full table
    out.write_text(json.dumps({"quick": False, "rows": [other], "wall_seconds": {}}))
    with pytest.raises(SystemExit):
        main(["--quick", "--only", "identification", "--out", str(out)])
    assert json.loads(out.read_text())["rows"] == [other]


def test_unknown_benchmark_is_refused(capsys):
    with pytest.raises(SystemExit):
        main(["--only", "nope"])
    assert "unknown benchmark 'nope'" in capsys.readouterr().err


def test_reruns_credit_each_row_to_the_run_that_made_it():
    from benchmarks.__main__ import reruns

    a, b = {"cpu": "A"}, {"cpu": "B"}
    first = reruns({}, ["bench_identification:excitation"], "d1", a)
    assert first == [{"modules": ["bench_identification:excitation"], "date": "d1", "machine": a}]
    # another module on another machine: both runs recorded
    two = reruns({"reruns": first}, ["bench_throw"], "d2", b)
    assert [(e["modules"], e["date"]) for e in two] == [
        (["bench_identification:excitation"], "d1"), (["bench_throw"], "d2")]
    # the same day and machine: one entry
    assert reruns({"reruns": two}, ["bench_gridworld"], "d2", b)[-1]["modules"] == [
        "bench_gridworld", "bench_throw"]
    # the whole module re-run covers its part's older entry, which is dropped
    assert reruns({"reruns": two}, ["bench_identification"], "d3", a) == [
        {"modules": ["bench_throw"], "date": "d2", "machine": b},
        {"modules": ["bench_identification"], "date": "d3", "machine": a}]
    # an older table's single re-run is read too
    legacy = {"updated": ["bench_throw"], "updated_date": "d0", "updated_machine": a}
    assert reruns(legacy, ["bench_spinbot"], "d4", b)[0] == {
        "modules": ["bench_throw"], "date": "d0", "machine": a}
