"""The ``robolearn`` command line.

Each strand contributes one module in this package that defines
``register(subparsers)``; :func:`main` discovers them, so adding a command
never touches this file. Conventions shared by every command:

- ``--help`` shows examples (pass ``epilog=`` built with :func:`examples`);
- ``--json`` prints exactly one JSON object on stdout;
- progress bars go to stderr and only when it is a terminal (``--quiet`` silences them);
- bad input prints a single ``error: ...`` line and exits with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from robolearn import __version__
from robolearn.errors import RobolearnError
from robolearn.progress import set_quiet

EXIT_USAGE = 2


class ArgumentParser(argparse.ArgumentParser):
    """argparse with a one-line error message (no usage dump) and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"error: {self.prog}: {message}\n")
        raise SystemExit(EXIT_USAGE)


def examples(*lines: str) -> str:
    """Format an ``epilog`` listing example invocations."""
    return "examples:\n" + "\n".join(f"  {line}" for line in lines)


def add_common(parser: argparse.ArgumentParser, *, json: bool = True) -> None:
    """Add the ``--json`` and ``--quiet`` flags every command understands."""
    if json:
        parser.add_argument(
            "--json", action="store_true", help="print one machine-readable JSON object on stdout"
        )
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bars")


def subparser(subparsers, name: str, *, help: str, description: str | None = None, epilog=None):
    """Create a sub-command parser with robolearn's conventions."""
    return subparsers.add_parser(
        name,
        help=help,
        description=description or help,
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def build_parser() -> ArgumentParser:
    parser = ArgumentParser(
        prog="robolearn",
        description="Robot-learning exercises on real physics (MuJoCo, Pinocchio).",
        epilog=examples(
            "robolearn reproduce --quick --out reproduce",
            "robolearn spinbot simulate --samples 1000 --seed 1 --out data.txt",
            "robolearn spinbot identify data.txt --json",
            "robolearn <command> --help",
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"robolearn {__version__}")
    subparsers = parser.add_subparsers(
        dest="command", metavar="COMMAND", parser_class=ArgumentParser
    )
    subparsers.required = True
    package = importlib.import_module(__name__)
    for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``robolearn`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    set_quiet(getattr(args, "quiet", False))
    try:
        result = args.func(args)
    except RobolearnError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return EXIT_USAGE
    except FileNotFoundError as exc:
        sys.stderr.write(f"error: {exc.filename or exc}: file not found\n")
        return EXIT_USAGE
    except (IsADirectoryError, PermissionError, NotADirectoryError) as exc:
        sys.stderr.write(f"error: {exc.filename or exc}: {exc.strerror}\n")
        return EXIT_USAGE
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130
    return int(result or 0)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
