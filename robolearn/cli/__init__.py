"""The ``robolearn`` command line.

Each strand contributes one module in this package that defines
``register(subparsers)``; :func:`main` discovers them, so adding a command
never touches this file. Conventions shared by every command:

- ``--help`` shows examples (pass ``epilog=`` built with :func:`examples`);
- ``--json`` prints exactly one JSON object on stdout;
- progress bars go to stderr and only when it is a terminal (``--quiet`` silences them);
- bad input prints a single ``error: ...`` line and exits with status 2.

Exit statuses (the dispatcher maps exceptions to them, so no command prints a traceback):

- ``0`` success; also ``robolearn`` with no command, which prints the command list;
- ``1`` an internal error (a bug: one ``error: internal error ...`` line; set
  ``ROBOLEARN_DEBUG=1`` to see the traceback);
- ``2`` bad input or an unusable path (:class:`~robolearn.errors.RobolearnError`, missing
  files, ``OSError``), including argparse's usage errors;
- ``3`` the command ran but its result is not converged (:data:`EXIT_NOT_CONVERGED`): the
  output is written and flagged (``"converged": false`` in JSON) and one ``error: ... not
  converged ...`` line says why;
- ``130`` interrupted (Ctrl-C);
- ``141`` stdout was closed early (``robolearn ... | head``): the command stops quietly, as
  a process killed by SIGPIPE would.

Every non-zero status except 141 comes with exactly one ``error: ...`` line on stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import logging
import os
import pkgutil
import sys
from collections.abc import Sequence

from robolearn import __version__
from robolearn.errors import ParameterError, RobolearnError
from robolearn.progress import set_quiet

__all__ = [
    "ALWAYS",
    "DEBUG_ENV",
    "EXIT_BROKEN_PIPE",
    "EXIT_INTERNAL",
    "EXIT_INTERRUPTED",
    "EXIT_NOT_CONVERGED",
    "EXIT_USAGE",
    "FORMAT_RULE",
    "ArgumentParser",
    "Rule",
    "add_common",
    "build_parser",
    "check_rules",
    "configure_logging",
    "examples",
    "format_override",
    "given_options",
    "main",
    "one_line",
    "option_name",
    "option_rules",
    "print_error",
    "subparser",
]

EXIT_INTERNAL = 1
EXIT_USAGE = 2
EXIT_NOT_CONVERGED = 3
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE
DEBUG_ENV = "ROBOLEARN_DEBUG"


def one_line(text: object) -> str:
    """``text`` on one line: the CLI's errors are exactly one line each."""
    return " ".join(str(text).split())


def print_error(message: object) -> None:
    """Write the one ``error: ...`` line of a failing command to stderr."""
    try:
        sys.stderr.write(f"error: {one_line(message)}\n")
        sys.stderr.flush()
    except (BrokenPipeError, ValueError):  # stderr closed too: nothing left to tell
        pass


def did_you_mean(word: str, candidates: Sequence[str]) -> str:
    """``" (did you mean 'X'?)"`` for the candidate closest to a mistyped ``word``, or ``""``.

    Python 3.14's ``argparse`` has ``suggest_on_error``; this is the same idea for 3.11
    (``difflib``'s ratio, cut-off 0.6, as ``get_close_matches`` has it).
    """
    import difflib

    match = difflib.get_close_matches(word, list(candidates), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


#: Where a sub-parser leaves the arguments it did not know (namespace attribute).
_LEAF = "_unrecognized_by"


class ArgumentParser(argparse.ArgumentParser):
    """argparse with a one-line error message (no usage dump), exit status 2 and a
    "did you mean" for a mistyped sub-command or option."""

    def error(self, message: str) -> None:  # type: ignore[override]
        import re

        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m:
            message += did_you_mean(m.group(1), re.findall(r"'([^']*)'", m.group(2)))
        print_error(f"{self.prog}: {message}")
        raise SystemExit(EXIT_USAGE)

    def parse_known_args(self, args=None, namespace=None):
        ns, extras = super().parse_known_args(args, namespace)
        if extras and not hasattr(ns, _LEAF):  # the innermost parser returns first
            setattr(ns, _LEAF, self)
        return ns, extras

    def parse_args(self, args=None, namespace=None):
        ns, extras = self.parse_known_args(args, namespace)
        leaf = vars(ns).pop(_LEAF, self)
        if extras:
            options = [o for a in leaf._actions for o in a.option_strings]
            hints = [w.split("=", 1)[0] for w in extras if w.startswith("-")]
            hint = next((h for h in (did_you_mean(w, options) for w in hints) if h), "")
            self.error(f"unrecognized arguments: {' '.join(extras)}{hint}")
        return ns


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


class Rule:
    """When an option of a command has an effect; given anywhere else it is an error.

    ``needs``: ``{flag: None}`` (the other option must be given) or ``{flag: values}``
    (its value must be one of ``values``); ``excludes``: options that, given, take its
    effect away. :func:`option_rules` writes the rule into the option's ``--help`` and
    :func:`main` refuses a violation before the command runs. ``text`` replaces the
    generated wording (a rule the command checks itself, such as a search method's
    hyper-parameters).
    """

    def __init__(self, needs: dict[str, tuple | None] | None = None,
                 excludes: tuple[str, ...] = (), text: str | None = None) -> None:
        self.needs = dict(needs or {})
        self.excludes = tuple(excludes)
        self.text = text

    def describe(self) -> str:
        if self.text is not None:
            return self.text
        parts = [f"{f} {'/'.join(map(str, v))}" if v else f
                 for f, v in self.needs.items()]
        out = ("only with " + " and ".join(parts)) if parts else ""
        if self.excludes:
            out += ("; " if out else "") + "not with " + " or ".join(self.excludes)
        return out


#: An option that has an effect in every combination (the table still names it).
ALWAYS = Rule(text="")


def option_rules(parser: argparse.ArgumentParser, rules: dict[str, Rule]) -> None:
    """Attach a command's option table: every option of ``parser`` must be in it.

    The rule goes into the option's help text; :func:`main` checks it after parsing.
    ``--help``, ``--json`` and ``--quiet`` need no entry.
    """
    flags = {option_name(a): a for a in parser._actions
             if a.dest not in ("help",) and "--json" not in a.option_strings
             and "--quiet" not in a.option_strings}
    missing = sorted(set(flags) - set(rules))
    unknown = sorted(set(rules) - set(flags))
    if missing or unknown:  # pragma: no cover - a programming error, caught by the tests
        raise RuntimeError(f"{parser.prog}: option table misses {missing}, names unknown {unknown}")
    for flag, rule in rules.items():
        text = rule.describe()
        if text and flags[flag].help and rule.text is None:
            flags[flag].help = f"{flags[flag].help} [{text}]"
    parser.set_defaults(_rules=rules, _parser=parser)


#: ``--format`` of a data file read: it overrides the suffix, so it must differ from it.
FORMAT_RULE = Rule(text="only where the file's suffix does not select the format")


def format_override(path: object, fmt: str | None) -> str | None:
    """``fmt``, refused when the suffix of ``path`` already selects that format."""
    from pathlib import Path

    from robolearn.dataset import SUFFIXES

    if fmt is not None and SUFFIXES.get(Path(str(path)).suffix.lower()) == fmt:
        raise ParameterError("--format", f"has no effect here: the suffix of {path} already "
                             f"selects {fmt}")
    return fmt


_UNSET = object()


def option_name(action: argparse.Action) -> str:
    """An action's name in the option tables: its first ``--`` flag, or a positional's dest."""
    return next((o for o in action.option_strings if o.startswith("--")), action.dest)


def given_options(args: argparse.Namespace, argv: Sequence[str]) -> set[str]:
    """The options of the command that the user typed (abbreviations and ``=`` included)."""
    leaf = getattr(args, "_parser", None)
    if leaf is None:
        return set()
    depth = len(leaf.prog.split()) - 1  # the command words after "robolearn"
    saved = [(a, a.default) for a in leaf._actions]
    try:
        for a, _ in saved:  # appending actions build on their default: None starts a list
            a.default = None if isinstance(a, argparse._AppendAction | argparse._CountAction) else _UNSET
        ns, _ = leaf.parse_known_args(list(argv)[depth:])
    finally:
        for a, d in saved:
            a.default = d
    return {option_name(a) for a in leaf._actions
            if a.option_strings and getattr(ns, a.dest, _UNSET) not in (_UNSET, None)}


def check_rules(args: argparse.Namespace, argv: Sequence[str]) -> None:
    """Refuse a given option whose :class:`Rule` does not hold (one error naming both)."""
    rules: dict[str, Rule] = getattr(args, "_rules", {})
    if not rules:
        return
    given = given_options(args, argv)
    dest = {option_name(a): a.dest for a in args._parser._actions if a.option_strings}
    for flag in sorted(given):
        rule = rules.get(flag)
        if rule is None or rule.text is not None:
            continue
        for other, values in rule.needs.items():
            ok = other in given if values is None else getattr(args, dest[other]) in values
            if not ok:
                raise ParameterError(flag, f"has no effect here: it applies {rule.describe()}")
        for other in rule.excludes:
            if other in given:
                raise ParameterError(flag, f"has no effect with {other}")


def _command_modules() -> list[str]:
    package = importlib.import_module(__name__)
    return sorted(m.name for m in pkgutil.iter_modules(package.__path__) if not m.name.startswith("_"))


def build_parser(only: str | None = None) -> ArgumentParser:
    """The full parser, or (``only``) one with just that command module's commands.

    One module per top-level command, named after it (see ``docs/CONVENTIONS.md``), so
    ``robolearn gridworld ...`` need not import and build the other commands' parsers.
    """
    parser = ArgumentParser(
        prog="robolearn",
        description="Robot-learning exercises on real physics (MuJoCo, Pinocchio).\n\n"
        "Exit status: 0 ok, 1 internal error (a bug), 2 bad input (one 'error:' line), "
        "3 not converged (result flagged), 130 interrupted, 141 output pipe closed.",
        epilog=examples(
            "robolearn reproduce --quick",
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
    for name in _command_modules() if only is None else [only]:
        module = importlib.import_module(f"{__name__}.{name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(subparsers)
    strict_numbers(parser)
    return parser


def strict_numbers(parser: argparse.ArgumentParser) -> None:
    """Every ``type=float`` / ``type=int`` option of ``parser`` and its sub-commands parses
    strictly (:mod:`robolearn.numparse`): ``--theta=1_0`` or Arabic-Indic digits are refused,
    not read as 10. One place, so that no command's option can miss it."""
    from robolearn.numparse import float_arg, int_arg

    strict = {float: float_arg, int: int_arg}
    for action in parser._actions:
        if action.type in strict:
            action.type = strict[action.type]
        for sub in getattr(action, "choices", None) or {}:
            child = action.choices[sub] if isinstance(action.choices, dict) else None
            if isinstance(child, argparse.ArgumentParser):
                strict_numbers(child)


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM ends a command like Ctrl-C: its ``finally`` blocks run (pools shut down,
    locks released, no leaked semaphores) and it prints one ``error: interrupted``."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # not a real file (pytest capture)
        pass


def _path_error(exc: OSError) -> str:
    where = exc.filename if exc.filename is not None else None
    why = exc.strerror or str(exc)
    return f"{where}: {why}" if where is not None else why


@contextlib.contextmanager
def configure_logging(quiet: bool = False):
    """Show the library's log records of level INFO (WARNING with ``quiet``) on stderr, as
    bare messages, for one command; an in-process caller's next call starts afresh."""
    handler = logging.StreamHandler(sys.stderr)  # the stderr of this call (tests swap it)
    handler.setFormatter(logging.Formatter("%(message)s"))
    root = logging.getLogger("robolearn")
    level, propagate = root.level, root.propagate
    root.addHandler(handler)
    root.setLevel(logging.WARNING if quiet else logging.INFO)
    root.propagate = False  # the records are shown here, once
    try:
        yield
    finally:
        root.removeHandler(handler)
        root.setLevel(level)
        root.propagate = propagate


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``robolearn`` console script; returns the exit status."""
    # The CLI (not the library) chooses matplotlib's backend: it only writes files.
    if "matplotlib" not in sys.modules:
        os.environ.setdefault("MPLBACKEND", "Agg")
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        # Build only the named command's parser when its module exists (fast start);
        # anything else (no command, a typo, --help) gets the full one.
        only = argv[0] if argv and argv[0] in _command_modules() else None
        parser = build_parser(only)
        if not argv:
            parser.print_help()
            sys.stdout.flush()
            return 0
        args = parser.parse_args(argv)
        check_rules(args, argv)
        set_quiet(getattr(args, "quiet", False))
        try:
            with _sigterm_as_interrupt(), configure_logging(getattr(args, "quiet", False)):
                result = args.func(args)
        finally:  # --quiet is this call's: an in-process caller's next call starts loud
            set_quiet(False)
        sys.stdout.flush()
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except SystemExit as exc:  # argparse: --help/--version (0) or a usage error (2)
        try:
            sys.stdout.flush()
        except BrokenPipeError:
            _silence_stdout()
            return EXIT_BROKEN_PIPE
        raise exc
    except RobolearnError as exc:
        print_error(exc)
        return EXIT_USAGE
    except FileNotFoundError as exc:
        print_error(f"{exc.filename or exc}: file not found")
        return EXIT_USAGE
    except OSError as exc:  # a directory as a file, permissions, a full disk, ...
        print_error(_path_error(exc))
        return EXIT_USAGE
    except MemoryError:
        print_error("out of memory (try a smaller problem or set ROBOLEARN_MEMORY_BUDGET)")
        return EXIT_USAGE
    except KeyboardInterrupt:
        print_error("interrupted")
        return EXIT_INTERRUPTED
    except Exception as exc:
        if os.environ.get(DEBUG_ENV):
            raise
        print_error(f"internal error ({type(exc).__name__}: {exc}); please report it "
                    f"(set {DEBUG_ENV}=1 for the traceback)")
        return EXIT_INTERNAL
    return int(result or 0)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
