"""Package foundation: model lookup, CLI conventions, file helpers."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from robolearn import assets
from robolearn.cli import main
from robolearn.errors import ModelError
from robolearn.io import dumps, to_jsonable, write_json


def test_model_path_finds_spinbot_from_checkout():
    path = assets.model_path("spinbot")
    assert path.name == "spinbot.xml" and path.is_file()
    assert assets.model_path("spinbot.xml") == path


def test_unknown_model_is_a_clear_error():
    with pytest.raises(ModelError, match=r"no shipped model 'nope'.*spinbot"):
        assets.model_path("nope")


def test_help_lists_examples(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "examples:" in capsys.readouterr().out


def test_unknown_command_is_one_line_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["no-such-command"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1


def test_console_script_runs_as_module():
    out = subprocess.run(
        [sys.executable, "-m", "robolearn", "--version"], capture_output=True, text=True, check=True
    )
    assert out.stdout.startswith("robolearn ")


def test_json_helpers_write_non_finite_as_null(tmp_path):
    obj = {"a": np.float64(1.5), "b": np.array([1, 2]), "c": float("nan"), "d": -np.inf,
           "e": np.array([np.inf, 2.0])}
    assert to_jsonable(obj) == {"a": 1.5, "b": [1, 2], "c": None, "d": None, "e": [None, 2.0]}
    assert json.loads(dumps(obj))["c"] is None and "nan" not in dumps(obj).lower()
    from robolearn.io import from_json_number

    assert np.isnan(from_json_number(None)) and from_json_number(2) == 2.0
    write_json(tmp_path / "x" / "y.json", obj)
    assert json.loads((tmp_path / "x" / "y.json").read_text())["b"] == [1, 2]
    assert not list((tmp_path / "x").glob(".*tmp"))


def test_atomic_writes_respect_the_umask(tmp_path):
    import os
    import stat

    from robolearn.io import atomic_write_text

    old = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "r.md", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "r.md").stat().st_mode) == 0o644


def test_progress_only_on_a_terminal_and_not_when_quiet(monkeypatch, capsys):
    import sys

    from robolearn import progress as pg

    class TTY:
        def isatty(self):
            return True

        def write(self, text):
            return len(text)

        def flush(self):
            pass

    assert list(pg.progress(range(3))) == [0, 1, 2]  # pytest's stderr is no terminal
    assert not pg.enabled()
    monkeypatch.setattr(sys, "stderr", TTY())
    assert pg.enabled()
    pg.set_quiet(True)
    try:
        assert not pg.enabled()
    finally:
        pg.set_quiet(False)
