"""Malformed arguments and paths for every command, and the dispatcher's exit contract.

The numeric cases are generated from the argparse parsers (every ``int``/``float`` option
of every command gets ``abc``, ``nan``, ``inf``, ``-inf``, ``-1``, ``1.5`` as applicable), the
path cases from :mod:`._cases` (missing files, directories as files, empty and binary
files, unusable output paths).  Each must exit 2 with one ``error:`` line and leave no file.

Cases that fail today in other strands' code are ``xfail(strict=True)`` with the owner in
the reason: they turn into failures the day they are fixed, so the mark must then go.
"""

from __future__ import annotations

import argparse

import pytest

from robolearn.cli import build_parser, main

from . import _cases
from ._harness import assert_refused, run_cli

_THROW = "throw strand"
_SEARCH = "policy-search strand"

#: Case id -> (reason, per-case time limit in seconds).  Each names what is wrong today.
KNOWN_FAILURES: dict[str, tuple[str, float]] = {}


def _params(cases):
    out = []
    for cid, argv in cases:
        marks = []
        if cid in KNOWN_FAILURES:
            marks.append(pytest.mark.xfail(strict=True, reason=KNOWN_FAILURES[cid][0]))
        out.append(pytest.param(cid, argv, id=cid, marks=marks))
    return out


_PARSER = build_parser()


@pytest.mark.parametrize(("cid", "argv"), _params(_cases.number_cases(_PARSER)))
def test_malformed_number_is_refused(tmp_path, cid, argv):
    timeout = KNOWN_FAILURES.get(cid, ("", 20))[1]
    assert_refused(run_cli(_cases.resolve(argv, tmp_path), tmp_path, timeout=timeout))


@pytest.mark.parametrize(("cid", "argv"), _params(_cases.path_cases()))
def test_unusable_path_is_refused(tmp_path, cid, argv):
    timeout = KNOWN_FAILURES.get(cid, ("", 20))[1]
    assert_refused(run_cli(_cases.resolve(argv, tmp_path), tmp_path, timeout=timeout))


_B = _cases.BASE
#: Issue 14's silently ignored or mis-handled inputs in other strands (all refused now).
ISSUE_CASES = [
    pytest.param(["search", "run", *_B["search run"][:-2], "--scheduler", "foo"],
                 id="search run --scheduler foo"),
    pytest.param(["search", "run", *_B["search run"], "--method", "pg", "--epsilon", "0.5"],
                 id="search run --epsilon with pg"),
    pytest.param(["search", "run", *_B["search run"], "--method", "cma", "--temperature", "3"],
                 id="search run --temperature with cma"),
    pytest.param(["throw", "render", *_B["throw render"], "--width", "0"],
                 id="throw render --width 0"),
    pytest.param(["throw", "render", "--out", "r.png", "--renderer", "schematic",
                  "--animation", "x.avi"], id="throw render --animation x.avi"),
    pytest.param(["spinbot", "simulate", "--out", "d.json", "--samples", "20"],
                 id="spinbot simulate --out d.json"),
    pytest.param(["identify", *_B["identify"], "--method", "hybrid", "--seed=-1"],
                 id="identify --method hybrid --seed -1"),
]


@pytest.mark.parametrize("argv", ISSUE_CASES)
def test_issue_14_cases_of_other_strands(tmp_path, argv):
    assert_refused(run_cli(_cases.resolve(argv, tmp_path), tmp_path))


# --- the dispatcher ---------------------------------------------------------------------


def test_no_command_prints_the_command_list(tmp_path):
    o = run_cli([], tmp_path)
    assert o.code == 0 and o.err == ""
    for command in ("gridworld", "identify", "reproduce", "search", "simulate", "spinbot",
                    "throw"):
        assert f"\n    {command}" in o.out
    assert "examples:" in o.out


def test_unknown_command_and_option_are_one_line(tmp_path):
    assert_refused(run_cli(["no-such-command"], tmp_path), "invalid choice")
    assert_refused(run_cli(["gridworld", "solve", "--no-such-flag"], tmp_path),
                   "unrecognized arguments")
    assert_refused(run_cli(["gridworld"], tmp_path), "required")


def _with_handler(monkeypatch, exc: BaseException):
    import robolearn.cli.gridworld as cli_gw

    def boom(args):
        print("partial output")
        raise exc

    monkeypatch.setattr(cli_gw, "_solve", boom)


@pytest.mark.parametrize(
    ("exc", "code", "needle"),
    [
        (RuntimeError("a bug\nwith two lines"), 1, "internal error (RuntimeError: a bug with two"),
        (OSError(28, "No space left on device", "/full/disk/x"), 2,
         "/full/disk/x: No space left on device"),
        (IsADirectoryError(21, "Is a directory", "some/dir"), 2, "some/dir: Is a directory"),
        (FileNotFoundError(2, "No such file", "gone.txt"), 2, "gone.txt: file not found"),
        (MemoryError(), 2, "out of memory"),
        (KeyboardInterrupt(), 130, "interrupted"),
    ],
)
def test_exceptions_become_one_error_line(monkeypatch, tmp_path, exc, code, needle):
    _with_handler(monkeypatch, exc)
    o = run_cli(["gridworld", "solve"], tmp_path)
    lines = o.err.splitlines()
    assert o.code == code and len(lines) == 1 and lines[0].startswith("error: "), o.describe()
    assert needle in lines[0] and "Traceback" not in o.err


def test_debug_environment_shows_the_traceback(monkeypatch, tmp_path):
    _with_handler(monkeypatch, RuntimeError("a bug"))
    monkeypatch.setenv("ROBOLEARN_DEBUG", "1")
    with pytest.raises(RuntimeError, match="a bug"):
        main(["gridworld", "solve"])


def test_multi_line_library_errors_are_flattened(monkeypatch, tmp_path):
    from robolearn.errors import ModelError

    _with_handler(monkeypatch, ModelError("line one\n  line two\n"))
    o = run_cli(["gridworld", "solve"], tmp_path)
    assert o.code == 2 and o.err == "error: line one line two\n"


def test_broken_pipe_in_process_is_quiet(monkeypatch, tmp_path):
    _with_handler(monkeypatch, BrokenPipeError(32, "Broken pipe"))
    o = run_cli(["gridworld", "solve"], tmp_path)
    assert o.code == 141 and o.err == ""


# --- every option documents itself -----------------------------------------------------

#: Options without help text today, owned by other strands (each engineer adds their own).
MISSING_HELP: dict[str, str] = {}


def _help_params():
    params = []
    for command, action in _cases.all_actions(_PARSER):
        if isinstance(action, argparse._HelpAction | argparse._VersionAction):
            continue
        name = action.option_strings[-1] if action.option_strings else action.dest
        cid = f"{command} {name}"
        marks = []
        if cid in MISSING_HELP:
            marks.append(pytest.mark.xfail(strict=True, reason=f"{MISSING_HELP[cid]}: no help"))
        params.append(pytest.param(action, id=cid, marks=marks))
    return params


@pytest.mark.parametrize("action", _help_params())
def test_every_option_has_help_text(action):
    assert action.help and action.help != argparse.SUPPRESS and action.help.strip()


def test_every_command_has_help_and_examples():
    for command, leaf in _cases.leaf_parsers(_PARSER):
        assert leaf.description and leaf.description.strip(), command
    for action in _PARSER._actions:
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                assert choice.help and choice.help.strip(), choice.dest


# --- valid runs stay quiet -----------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["gridworld", "solve", "--discount", "0.8", "--stochastic", "--json"],
        ["gridworld", "sweep", "--state", "8", "3", "--max-horizon", "12"],
        ["throw", "reward", "--json"],
        ["spinbot", "identify", "{COURSE}", "--json"],
        ["identify", "--model", "spinbot", "--data", "{COURSE}", "--json"],
        ["spinbot", "simulate", "--out", "d.txt", "--samples", "50", "--json"],
    ],
    ids=["gridworld solve", "gridworld sweep", "throw reward", "spinbot identify", "identify",
         "spinbot simulate"],
)
def test_valid_runs_exit_0_without_warnings(tmp_path, argv):
    """No RuntimeWarning (or any other) reaches the user from a run that succeeds."""
    from ._harness import assert_ok

    o = run_cli(_cases.resolve(argv, tmp_path), tmp_path)
    assert_ok(o)
    assert not o.warnings and "Warning" not in o.err, o.describe()
