"""Calling the CLI in-process from a test: its exit code and what it printed."""

from __future__ import annotations

from robolearn.cli import main


def run_main(argv: list[str], capsys) -> tuple[int, object]:
    """``main(argv)``'s exit code (also from ``SystemExit``) and ``capsys``' captured output."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr()
