"""Run ``robolearn`` as an adversarial user would and check the refusal contract.

The contract (issue 14): bad input exits with status 2 and prints exactly one line,
``error: ...``, on stderr; no traceback, no warning, nothing on stdout, and no file is
left behind in the working folder.  :func:`run_cli` runs a command in-process (fast: the
default) or as a subprocess (for pipes, signals and the console script itself), with a
wall-clock limit so that a command that starts working instead of refusing fails the test
instead of hanging it.  The memory budget is fixed (:data:`MEMORY_BUDGET`) so that
resource refusals do not depend on the machine.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import signal
import subprocess
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
MEMORY_BUDGET = "2G"
DEFAULT_TIMEOUT = 20.0
#: An atomic writer's temporary name (``.name.<32 hex>.tmp``): errors must name the user's
#: path, never this.
_INTERNAL_TMP = re.compile(r"\.[0-9a-f]{32}\.tmp")


class CommandTimeout(BaseException):
    """Raised in-process when a command runs past its limit (a BaseException so that the
    CLI's own catch-all cannot turn it into an ``error:`` line)."""


@dataclass
class Outcome:
    argv: list[str]
    code: int
    out: str
    err: str
    warnings: list[str] = field(default_factory=list)
    created: list[str] = field(default_factory=list)

    def describe(self) -> str:
        return (f"robolearn {' '.join(self.argv)} -> exit {self.code}\n"
                f"stderr: {self.err[-2000:]!r}\nstdout: {self.out[-500:]!r}\n"
                f"warnings: {self.warnings}\ncreated: {self.created}")


def snapshot(root: Path) -> set[str]:
    """Every file and folder under ``root`` (relative paths)."""
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@contextlib.contextmanager
def _alarm(seconds: float):
    def fire(signum, frame):
        raise CommandTimeout(f"still running after {seconds:g} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@contextlib.contextmanager
def _env(extra: dict[str, str]):
    saved = {k: os.environ.get(k) for k in extra}
    os.environ.update(extra)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def run_cli(argv: list[str], cwd: Path, *, subprocess_: bool = False,
            timeout: float = DEFAULT_TIMEOUT, env: dict[str, str] | None = None) -> Outcome:
    """Run ``robolearn *argv`` in ``cwd``; record status, output, warnings and new files."""
    argv = [str(a) for a in argv]
    extra = {"ROBOLEARN_MEMORY_BUDGET": MEMORY_BUDGET, **(env or {})}
    before = snapshot(cwd)
    if subprocess_:
        full_env = {**os.environ, **extra,
                    "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
        proc = subprocess.run([sys.executable, "-m", "robolearn", *argv], cwd=cwd, env=full_env,
                              capture_output=True, text=True, timeout=timeout, check=False)
        outcome = Outcome(argv, proc.returncode, proc.stdout, proc.stderr)
    else:
        from robolearn.cli import main

        out, err = io.StringIO(), io.StringIO()
        with contextlib.ExitStack() as stack:
            stack.enter_context(contextlib.chdir(cwd))
            stack.enter_context(_env(extra))
            caught = stack.enter_context(warnings.catch_warnings(record=True))
            warnings.simplefilter("always")
            stack.enter_context(contextlib.redirect_stdout(out))
            stack.enter_context(contextlib.redirect_stderr(err))
            stack.enter_context(_alarm(timeout))
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        outcome = Outcome(argv, int(code), out.getvalue(), err.getvalue(),
                          [f"{w.category.__name__}: {w.message}" for w in caught])
    outcome.created = sorted(snapshot(cwd) - before)
    return outcome


def assert_refused(o: Outcome, *needles: str) -> None:
    """Exit 2, exactly one ``error:`` line (containing each needle), nothing else."""
    info = o.describe()
    assert o.code == 2, info
    lines = o.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), info
    assert "Traceback" not in o.err + o.out, info
    assert not _INTERNAL_TMP.search(lines[0]), info
    assert o.out == "", info
    assert not o.warnings, info
    assert not o.created, info
    for needle in needles:
        assert needle in lines[0], info


def assert_ok(o: Outcome) -> None:
    """Exit 0, nothing on stderr but progress, no warning reaching the user."""
    info = o.describe()
    assert o.code == 0, info
    assert "Traceback" not in o.err and "error:" not in o.err, info
    assert not [w for w in o.warnings if "RuntimeWarning" in w], info
