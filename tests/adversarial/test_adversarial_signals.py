"""Quiet interruption (issue 20): Ctrl-C (SIGINT to the whole process group, as a terminal
sends it) and SIGTERM of ``search run --workers 2`` print exactly ``error: interrupted``,
no worker traceback and no resource-tracker warning, and leave no worker behind; the run
folder then resumes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from tests.adversarial._harness import REPO


def _python_children(pid: int) -> list:
    import psutil

    out = []
    for k in psutil.Process(pid).children(recursive=True):
        try:
            if "python" in k.name().lower():
                out.append(k)
        except psutil.NoSuchProcess:
            pass
    return out


def _workers(procs: list) -> list:
    """The pool's workers: the python children other than multiprocessing's resource tracker
    (counting it, one worker and the tracker looked like two workers)."""
    import psutil

    out = []
    for k in procs:
        try:
            if "resource_tracker" not in " ".join(k.cmdline()):
                out.append(k)
        except psutil.NoSuchProcess:
            pass
    return out


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_interrupted_pool_run_is_one_line(tmp_path, sig):
    import psutil

    out = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.Popen(
        [sys.executable, "-m", "robolearn", "search", "run", "--out", str(out), "--workers", "2",
         "--trials", "4", "--iterations", "5000", "--samples", "5", "-q"],
        env=env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True)  # its own process group: SIGINT reaches it and its workers only
    kids: list = []
    try:
        # liveness bounds only, generous for a loaded machine: start-up (imports, the pool,
        # the first iteration) can take long there; the assertions below are unchanged
        deadline = time.monotonic() + 300
        while len(_workers(kids)) < 2 or not (out / "log" / "iter_0001.json").exists():
            assert proc.poll() is None, proc.communicate()[1]
            assert time.monotonic() < deadline, "the run did not start its workers"
            kids = _python_children(proc.pid)
            time.sleep(0.1)
        kids = _python_children(proc.pid)  # everything alive at the signal (tracker included)
        if sig == "SIGINT":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=180)
        assert proc.returncode == 130, stderr
        assert stderr == "error: interrupted\n" and stdout == ""
        _, alive = psutil.wait_procs(kids, timeout=60)
        assert not alive, f"orphaned workers {alive}"
        assert (out / "manifest.json").is_file()  # the folder resumes from its last commit
    finally:
        if proc.poll() is None:
            proc.kill()
        for k in kids:
            try:
                k.kill()
            except psutil.NoSuchProcess:
                pass
