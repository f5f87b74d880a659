"""Progress on a terminal: the report's parts show they are alive (issue 30)."""

from __future__ import annotations

import fcntl
import os
import pty
import select
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

from robolearn import progress as pg

ROOT = Path(__file__).resolve().parents[1]


class TTY:
    """A stderr that says it is a terminal and keeps what is written to it."""

    def __init__(self):
        self.text = []

    def isatty(self):
        return True

    def write(self, text):
        self.text.append(text)
        return len(text)

    def flush(self):
        pass


def test_ticker_redraws_its_line_while_the_step_runs(monkeypatch):
    tty = TTY()
    monkeypatch.setattr(sys, "stderr", tty)
    with pg.ticker("[2/6] identification", interval=0.05):
        time.sleep(0.5)
    lines = [t for t in tty.text if "[2/6] identification: 00:00 elapsed" in t]
    assert len(lines) >= 4  # one redraw per interval, not only at the start and the end


def test_ticker_is_silent_when_quiet_or_not_a_terminal(monkeypatch, capsys):
    with pg.ticker("part", interval=0.01):  # pytest's stderr is no terminal
        time.sleep(0.05)
    assert capsys.readouterr().err == ""
    tty = TTY()
    monkeypatch.setattr(sys, "stderr", tty)
    pg.set_quiet(True)
    try:
        with pg.ticker("part", interval=0.01):
            time.sleep(0.05)
    finally:
        pg.set_quiet(False)
    assert "".join(tty.text) == ""


def stderr_gaps(argv: list[str], cwd: Path) -> tuple[int, list[float], str]:
    """Run ``argv`` with stderr on a pseudo-terminal: exit status, seconds between writes, text."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))  # tqdm needs a width
    env = os.environ | {"PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(argv, stderr=slave, stdout=subprocess.DEVNULL, cwd=cwd, env=env)
    os.close(slave)
    last, gaps, text = time.monotonic(), [], b""
    while True:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                data = os.read(master, 4096)
            except OSError:  # the child closed the terminal
                break
            if not data:
                break
            now = time.monotonic()
            gaps.append(now - last)
            last, text = now, text + data
        elif proc.poll() is not None:
            break
    os.close(master)
    return proc.wait(), gaps, text.decode(errors="replace")


def test_reproduce_shows_progress_at_least_every_few_seconds(tmp_path):
    """``make reproduce`` printed one line per part: minutes without output."""
    code, gaps, text = stderr_gaps([sys.executable, "-m", "robolearn", "reproduce", "--quick",
                                    "--only", "model_learning", "--out", "r"], tmp_path)
    assert code == 0, text
    assert "[1/1] model_learning: 00:0" in text  # the ticker drew
    assert max(gaps) < 10, (max(gaps), text)
