"""Ctrl-C at any moment prints one line (issue 31 item 7), the CLI's imports included.

A KeyboardInterrupt raised inside the CLI's first imports (tqdm, argparse) used to print
a raw traceback from the import machinery; ``robolearn.__main__`` guards them. The
interpreter's own start-up (its ``site`` import, before any robolearn code runs) is
CPython's and out of reach: the sweep starts after it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from tests.adversarial._harness import REPO

ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], env=ENV, capture_output=True, text=True,
                          timeout=60, check=False)


@pytest.mark.parametrize("module", ["tqdm", "argparse", "robolearn.progress", "numpy"])
def test_an_interrupt_inside_the_cli_imports_prints_one_line(module):
    code = f"""
import builtins, sys
sys.argv = ["robolearn", "gridworld", "solve"]
orig = builtins.__import__
def imp(name, *a, **k):
    if name == {module!r} or name.startswith({module!r} + "."):
        raise KeyboardInterrupt
    return orig(name, *a, **k)
builtins.__import__ = imp
for m in [m for m in sys.modules if m == {module!r} or m.startswith({module!r} + ".")]:
    del sys.modules[m]
import robolearn.__main__ as entry
raise SystemExit(entry.main())
"""
    proc = _run(code)
    assert proc.returncode == 130, proc.stderr
    assert proc.stderr == "error: interrupted\n" and proc.stdout == ""


def test_sigint_at_any_moment_prints_one_line():
    """A real Ctrl-C at delays spanning start-up, imports and work: one line or a clean finish.

    A signal inside the interpreter's own start-up (its ``site`` and ``runpy`` imports,
    before ``python -m robolearn`` runs) fails in CPython itself ("init_import_site",
    "Could not import runpy module", or frozen import frames only); any other traceback
    fails the test.
    """
    outcomes = []
    for delay in (0.03, 0.06, 0.1, 0.15, 0.2, 0.3, 0.45, 0.7):
        proc = subprocess.Popen([sys.executable, "-m", "robolearn", "gridworld", "solve"], env=ENV,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        err = proc.communicate(timeout=60)[1]
        outcomes.append((delay, proc.returncode))
        frames = [line for line in err.splitlines() if line.startswith('  File "')]
        if ("init_import_site" in err or "Could not import runpy module" in err
                or (frames and all(f.startswith('  File "<frozen ') for f in frames))):
            continue  # CPython's own start-up (site, .pth files, runpy), before robolearn runs
        assert "Traceback" not in err, (delay, err)
        if err:  # 130, or -2 when the interrupt came as the interpreter exited
            assert err == "error: interrupted\n" and proc.returncode in (130, -signal.SIGINT), (delay, err)
        else:  # finished before the signal came, or killed while exiting
            assert proc.returncode in (0, -signal.SIGINT) and "error" not in err, (delay, err)
    assert any(code == 130 for _, code in outcomes), outcomes


def test_hybrid_cross_validation_states_its_cost_before_the_fits(tmp_path, monkeypatch, course_data_path):
    import robolearn.identification.pipeline as pipeline
    from robolearn.errors import ModelError
    from tests.adversarial._harness import run_cli

    def stop(*args, **kwargs):
        raise ModelError("stopped after the note")

    monkeypatch.setattr(pipeline, "identify", stop)
    o = run_cli(["identify", "--model", "spinbot", "--data", str(course_data_path), "--method", "hybrid",
                 "--cv", "3"], tmp_path)
    lines = o.err.splitlines()
    assert lines[0].startswith("note: --method hybrid --cv 3 fits the hybrid model 4 times"), o.err
    assert "300 samples" in lines[0] and lines[-1] == "error: stopped after the note"
    # other methods' cross-validation is fast: no note
    o = run_cli(["identify", "--model", "spinbot", "--data", str(course_data_path), "--cv", "3"], tmp_path)
    assert "note:" not in o.err


def test_cross_validation_folds_show_progress_on_a_terminal(monkeypatch, capsys):
    import numpy as np

    import robolearn.identification.cross_validation as cv
    from robolearn.identification.least_squares import OLS
    from robolearn.spinbot import course_dataset

    seen = []

    def spy(iterable, *, desc="", total=None):
        seen.append((desc, total))
        yield from iterable

    monkeypatch.setattr(cv, "progress", spy)
    ds = course_dataset()
    out = cv.cross_validate(OLS("spinbot"), ds.X, ds.u, 4)
    assert seen == [("cross-validation folds", 4)] and out["k"] == 4
    assert np.isfinite(list(out["mean"].values())).all()
