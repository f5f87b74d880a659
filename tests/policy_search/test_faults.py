"""Policy search under faults: locks with real processes, tampered and corrupt run folders,
leftover temporary files, lost Dask schedulers and workers, orphaned pool workers, and
runs where some trials diverge. Every failure is one ``error:`` line, exit 2."""

from __future__ import annotations

import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from robolearn.cli import main
from robolearn.errors import DataFormatError, RobolearnError, SimulationError
from robolearn.policy_search.config import RunConfig
from robolearn.policy_search.objectives import Quadratic
from robolearn.policy_search.runner import run_experiment
from tests.policy_search._runs import interrupted

QUAD = Quadratic(center=[2.0, -1.0, 0.5])
CFG = RunConfig(trials=3, iterations=6, samples=6, sigma0=1.0, alpha=0.05)
ENV = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))


def _interrupted(path: Path, at: int = 3, cfg: RunConfig = CFG) -> None:
    interrupted(path, cfg, QUAD, at)


def _one_error(capsys, *needles: str) -> str:
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for n in needles:
        assert n in err, err
    return err


def _cli(argv):
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


# ------------------------------------------------------------------ lock


def test_second_run_into_the_same_folder_fails_at_once(tmp_path, capsys):
    out = tmp_path / "run"
    code = (
        "import sys, time\n"
        "from robolearn.policy_search import RunConfig, run_experiment, Quadratic\n"
        "cfg = RunConfig(trials=2, iterations=400, samples=4, sigma0=1.0)\n"
        "run_experiment(cfg, sys.argv[1], objective=Quadratic(center=[1.0]),"
        " callback=lambda it, r: time.sleep(0.05))\n"
    )
    first = subprocess.Popen([sys.executable, "-c", code, str(out)], env=ENV)
    try:
        deadline = time.monotonic() + 60
        while not (out / "log" / "iter_0001.json").exists():
            assert first.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        t = time.monotonic()
        rc = _cli(["search", "run", "--out", str(out), "--resume", "-q"])
        assert time.monotonic() - t < 5
        assert rc == 2
        _one_error(capsys, "in use by another 'search run'", str(first.pid))
        with pytest.raises(RobolearnError, match="in use"):
            run_experiment(CFG, out, objective=QUAD)
    finally:
        first.kill()
        first.wait()
    # the lock dies with its holder: the folder resumes (from its last checkpoint)
    assert _cli(["search", "run", "--out", str(out), "--resume", "-q"]) == 0
    assert "over 2 trials" in capsys.readouterr().out


# ------------------------------------------------------------------ tampering


def test_edited_config_or_foreign_checkpoint_is_refused(tmp_path, capsys):
    _interrupted(tmp_path / "a")
    _interrupted(tmp_path / "b", cfg=RunConfig.from_dict(CFG.to_dict() | {"seed": 7}))
    # hand-edited config.json (and the caller passing the edited configuration)
    cfg_path = tmp_path / "a" / "config.json"
    data = json.loads(cfg_path.read_text())
    cfg_path.write_text(json.dumps(data | {"alpha": 0.2}))
    edited = RunConfig.from_dict({k: v for k, v in data.items() if k != "robolearn_version"}
                                 | {"alpha": 0.2})
    with pytest.raises(DataFormatError, match="another configuration"):
        run_experiment(edited, tmp_path / "a", objective=QUAD, resume=True)
    assert _cli(["search", "run", "--out", str(tmp_path / "a"), "--resume", "-q"]) == 2
    _one_error(capsys, "config.json", "manifest.json", "another configuration")
    # a checkpoint copied from another run
    cfg_path.write_text(json.dumps(data))
    shutil.copy(tmp_path / "b" / "manifest.json", tmp_path / "a" / "manifest.json")
    with pytest.raises(DataFormatError, match="another configuration"):
        run_experiment(CFG, tmp_path / "a", objective=QUAD, resume=True)


@pytest.mark.parametrize("content", [b"", b"\x80\x04\x95", os.urandom(64), pickle.dumps([1, 2]),
                                     b"[1, 2]", b'{"format": "robolearn run folder"}', "truncate"])
def test_corrupt_checkpoint_is_one_error_line(tmp_path, capsys, content):
    out = tmp_path / "r"
    _interrupted(out)
    ck = out / "manifest.json"
    ck.write_bytes(ck.read_bytes()[: len(ck.read_bytes()) // 2] if content == "truncate"
                   else content)
    assert _cli(["search", "run", "--out", str(out), "--resume", "-q"]) == 2
    _one_error(capsys, str(ck))


@pytest.mark.parametrize("text", ["", "{", "[1, 2]", '{"method": "pg", "bogus": 1}',
                                  '{"method": "pg", "alpha": "fast"}', '{"trials": 0}'])
def test_bad_config_json_on_resume_is_one_error_line(tmp_path, capsys, text):
    out = tmp_path / "r"
    _interrupted(out)
    (out / "config.json").write_text(text)
    assert _cli(["search", "run", "--out", str(out), "--resume", "-q"]) == 2
    _one_error(capsys, "config.json")


def test_plot_of_corrupt_results_or_summary_is_one_error_line(tmp_path, capsys):
    out = tmp_path / "r"
    run_experiment(CFG, out, objective=QUAD)
    fig = tmp_path / "f.png"
    good = (out / "results.npz").read_bytes()
    for data in (b"", good[:100], os.urandom(300)):
        (out / "results.npz").write_bytes(data)
        assert _cli(["search", "plot", str(out), "--out", str(fig), "-q"]) == 2
        _one_error(capsys, "results.npz")
    (out / "results.npz").write_bytes(good)
    broken = json.loads((out / "summary.json").read_text())
    broken["config"] = broken["config"] | {"alpha": None, "method": "natural"}
    for text in ("", "{", "[]", json.dumps(broken)):
        (out / "summary.json").write_text(text)
        assert _cli(["search", "plot", str(out), "--out", str(fig), "-q"]) == 2
        _one_error(capsys, "summary.json")
    assert not fig.exists()


def test_plot_refuses_bad_figure_paths(tmp_path, capsys):
    out = tmp_path / "r"
    run_experiment(CFG, out, objective=QUAD)
    f = tmp_path / "file"
    f.write_text("x")
    (tmp_path / "d.png").mkdir()
    for target, needle in ((tmp_path / "x.avi", "suffix"), (f / "sub.png", "not a folder"),
                           ("", "not a figure"), (tmp_path / "d.png", "is a directory")):
        assert _cli(["search", "plot", str(out), "--out", str(target), "-q"]) == 2
        _one_error(capsys, needle)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.png", "file", "r"]


def test_leftover_temporary_files_are_cleaned_on_resume(tmp_path):
    out = tmp_path / "r"
    _interrupted(out)
    # what a SIGKILL during an atomic write leaves behind
    junk = [out / ".manifest.json.0123abcd.tmp", out / "log" / ".iter_0004.json.89ef.tmp"]
    for j in junk:
        j.write_bytes(b"partial")
    mine = out / ".notes.tmp"  # not ours: left alone
    mine.write_text("keep")
    resumed = run_experiment(CFG, out, objective=QUAD, resume=True)
    assert not any(j.exists() for j in junk)
    assert list(out.rglob("*.tmp")) == [mine]
    ref = run_experiment(CFG, None, objective=QUAD)
    assert resumed["final_mean_return"] == ref["final_mean_return"]


def test_bad_out_paths_are_refused_before_writing(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    for out in (str(f), str(f / "sub"), "."):
        assert _cli(["search", "run", "--out", out, "-q", "--trials", "1"]) == 2
        _one_error(capsys, "out")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


# ------------------------------------------------------------------ divergence report


def test_summary_line_reports_finite_trials_and_divergences():
    from robolearn.cli.search import summary_line

    # a simulator that reports divergence for rare wide samples: some trials survive
    wall = Quadratic(center=np.zeros(3), diverge_radius=2.8)
    cfg = RunConfig(trials=6, iterations=12, samples=6, sigma0=1.0, alpha=0.01)
    s = run_experiment(cfg, None, objective=wall)
    finite = np.isfinite(s["arrays"]["mean_returns"][:, -1])
    assert 0 < finite.sum() < 6, "the case needs finite and non-finite trials"
    assert np.isnan(s["final_mean_return"])
    line = summary_line(s, "OUT")
    assert "nan" not in line
    assert f"over the {finite.sum()} finite of 6 trials" in line
    assert f"diverged: {s['diverged_trials']}/6" in line
    assert s["final_mean_return_finite"] == pytest.approx(
        s["arrays"]["mean_returns"][finite, -1].mean())


# ------------------------------------------------------------------ processes


def _children(pid: int) -> list:
    import psutil

    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_pool_workers_die_with_their_parent(tmp_path, sig):
    import psutil

    out = tmp_path / "r"
    kids: list = []
    proc = subprocess.Popen(
        [sys.executable, "-m", "robolearn", "search", "run", "--out", str(out), "--workers", "2",
         "--trials", "4", "--iterations", "5000", "--samples", "5", "-q"],
        env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 90
        while len(kids) < 2:
            assert proc.poll() is None and time.monotonic() < deadline
            kids = [k for k in _children(proc.pid) if "python" in k.name().lower()]
            time.sleep(0.2)
        time.sleep(1.0)  # the workers are busy
        proc.send_signal(sig)
        proc.wait(timeout=30)
        _, alive = psutil.wait_procs(kids, timeout=15)
        assert not alive, f"orphaned workers {alive}"
    finally:
        if proc.poll() is None:
            proc.kill()
        for k in kids:  # reparented once the parent is gone: kill them by pid
            try:
                k.kill()
            except psutil.NoSuchProcess:
                pass


def _start(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", *args], env=ENV,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def test_lost_dask_workers_and_scheduler_fail_cleanly_and_resume(tmp_path, capsys):
    sf = tmp_path / "scheduler.json"
    sched = _start(["distributed.cli.dask_scheduler", "--scheduler-file", str(sf), "--port", "0",
                    "--host", "127.0.0.1", "--no-dashboard"])
    procs = [sched]

    def worker():
        w = _start(["distributed.cli.dask_worker", "--scheduler-file", str(sf), "--nthreads", "1",
                    "--no-nanny", "--no-dashboard"])
        procs.append(w)
        return w

    try:
        deadline = time.monotonic() + 60
        while not sf.exists():
            assert time.monotonic() < deadline
            time.sleep(0.1)
        time.sleep(0.3)
        address = json.loads(sf.read_text())["address"]
        ref = run_experiment(CFG, None, objective=QUAD)
        # every worker leaves mid-run: a clear error after worker_timeout, not a hang
        w = worker()

        def kill(proc):
            def cb(it, _):
                if it == 2:
                    proc.send_signal(signal.SIGKILL)
            return cb

        t = time.monotonic()
        with pytest.raises(SimulationError, match="no Dask worker for 2 s"):
            run_experiment(CFG, tmp_path / "a", objective=QUAD, scheduler=address,
                           worker_timeout=2, callback=kill(w))
        assert time.monotonic() - t < 60
        resumed = run_experiment(CFG, tmp_path / "a", objective=QUAD, resume=True)
        assert resumed["final_mean_return"] == ref["final_mean_return"]
        # the scheduler dies mid-run: one error line from the CLI, the folder resumes
        worker()
        cfg_b = tmp_path / "b"
        with pytest.raises(SimulationError, match="lost the Dask cluster"):
            run_experiment(CFG, cfg_b, objective=QUAD, scheduler=address, callback=kill(sched))
        assert _cli(["search", "run", "--out", str(cfg_b), "--resume", "-q",
                     "--scheduler", address]) == 2
        _one_error(capsys, "scheduler", address)
        assert _cli(["search", "run", "--out", str(cfg_b), "--resume", "-q"]) == 0
        out = capsys.readouterr().out
        assert "over 3 trials" in out
        a = np.load(tmp_path / "a" / "results.npz")
        b = np.load(cfg_b / "results.npz")
        for k in a.files:
            np.testing.assert_array_equal(a[k], b[k])
    finally:
        for p in procs:
            p.kill()
            p.wait()


def test_summary_line_prints_no_interval_for_two_trials_and_none_above_zero(tmp_path, capsys):
    """Issue 30: ``search run`` printed "95% CI -1.788e+06 .. 1.50903e+06" for two trials."""
    from robolearn.cli import main

    assert main(["search", "run", "--trials", "2", "--iterations", "3", "--out", str(tmp_path / "r2")]) == 0
    line = capsys.readouterr().out
    assert "no 95% CI: fewer than 4 finite trials" in line and "95% CI -" not in line
    assert main(["search", "run", "--trials", "5", "--iterations", "3", "--out", str(tmp_path / "r5")]) == 0
    line = capsys.readouterr().out
    lo, hi = (float(v) for v in line.split("95% CI ")[1].split(")")[0].split(" .. "))
    mean = float(line.split("final mean return ")[1].split(" ")[0])
    assert lo <= mean <= hi < 0
