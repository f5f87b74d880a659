"""The CLI's "did you mean" for a mistyped sub-command or option (issue 30)."""

from __future__ import annotations

import pytest

from robolearn.cli import did_you_mean
from tests._cli import run_main


@pytest.mark.parametrize("argv, hint", [
    (["reproducee"], "did you mean 'reproduce'?"),
    (["spinbot", "identfy", "x.txt"], "did you mean 'identify'?"),
    (["search", "rn"], "did you mean 'run'?"),
    (["reproduce", "--quik"], "did you mean '--quick'?"),
    (["reproduce", "--sed=3"], "did you mean '--seed'?"),
    (["search", "run", "--method", "cmaa"], "did you mean 'cma'?"),
    (["gridworld", "solve", "--discont", "0.9"], "did you mean '--discount'?"),
])
def test_typo_gets_one_error_line_with_a_suggestion(argv, hint, capsys):
    code, out = run_main(argv, capsys)
    assert code == 2
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and lines[0].endswith(f"({hint})")


def test_no_suggestion_for_a_word_far_from_every_option(capsys):
    code, out = run_main(["reproduce", "--zzzzzz"], capsys)
    assert code == 2
    assert "unrecognized arguments: --zzzzzz" in out.err and "did you mean" not in out.err


def test_did_you_mean_picks_the_closest():
    assert did_you_mean("--seeed", ["--seed", "--samples", "--quick"]) == " (did you mean '--seed'?)"
    assert did_you_mean("xyz", ["--seed"]) == ""
