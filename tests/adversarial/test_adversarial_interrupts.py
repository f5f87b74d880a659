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

    A signal inside the interpreter's own ``site`` import (before ``python -m robolearn``
    runs any robolearn code) fails in CPython itself ("init_import_site"); any other
    traceback is ours and fails the test.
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
        if "init_import_site" in err:  # CPython's start-up, before robolearn
            continue
        assert "Traceback" not in err, (delay, err)
        if proc.returncode == 130:
            assert err == "error: interrupted\n", (delay, err)
        else:  # finished before the signal came, or killed while exiting
            assert proc.returncode in (0, -signal.SIGINT) and "error" not in err, (delay, err)
    assert any(code == 130 for _, code in outcomes), outcomes
