"""The generic adversarial cases: malformed numbers and paths for every command.

Each case is ``(id, argv)`` where ``argv`` may contain the placeholders of :func:`resolve`
(files the test creates in its temporary folder).  Commands and numeric options are found
by walking the argparse parsers, so a new option is covered the day it is added.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from robolearn.numparse import float_arg, int_arg

#: Smallest argv that satisfies each command's required arguments, chosen so that work
#: started by mistake (instead of a refusal) is small.  ``{COURSE}`` is the shipped data.
BASE: dict[str, list[str]] = {
    "gridworld solve": [],
    "gridworld sweep": ["--state", "8", "3"],
    "identify": ["--model", "spinbot", "--data", "{COURSE}"],
    "reproduce": ["--quick", "--out", "rep"],
    "search run": ["--out", "run", "--trials", "1", "--iterations", "1", "--samples", "2",
                   "--workers", "1"],
    "search plot": ["{RUNDIR}", "--out", "fig.png"],
    "simulate": ["--model", "spinbot", "--out", "d.txt", "--samples", "20"],
    "spinbot simulate": ["--out", "d.txt", "--samples", "20"],
    "spinbot identify": ["{COURSE}"],
    "spinbot evaluate": ["{COURSE}", "--out", "ev"],
    "throw reward": ["--profile", "physical"],
    "throw render": ["--out", "r.png", "--renderer", "schematic"],
}

#: Float options for which a negative value is meaningless (the rest, e.g. ``--mu0``,
#: may legitimately be negative).
NON_NEGATIVE_FLOATS = {
    "--discount", "--eps", "--rate", "--noise-q", "--noise-dq", "--noise-ddq", "--noise-u",
    "--holdout", "--alpha", "--sigma-min", "--alpha-sigma", "--epsilon", "--temperature",
    "--sigma0", "--torque-limit", "--m1", "--m2", "--worker-timeout",
}

#: Input paths (files read) and output paths (written) per command.
INPUTS: dict[str, list[str]] = {
    "gridworld solve": ["--grid"],
    "gridworld sweep": ["--grid"],
    "identify": ["--data"],
    "reproduce": ["--course-data"],
    "spinbot identify": ["<data>"],
    "spinbot evaluate": ["<data>", "--test"],
    "search plot": ["<runs>"],
}
OUTPUTS: dict[str, tuple[str, str]] = {  # option -> "file" or "dir" (what it writes)
    "gridworld solve": ("--plot", "dir"),
    "reproduce": ("--out", "dir"),
    "search run": ("--out", "dir"),
    "search plot": ("--out", "file"),
    "simulate": ("--out", "file"),
    "spinbot simulate": ("--out", "file"),
    "spinbot evaluate": ("--out", "dir"),
    "throw render": ("--out", "file"),
}


def leaf_parsers(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()):
    """``(command path, parser)`` for every runnable command."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield " ".join(path), parser
        return
    for name, sub in subs[0].choices.items():
        yield from leaf_parsers(sub, (*path, name))


def all_actions(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()):
    """``(command path, action)`` for every argument of every parser, groups included."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from all_actions(sub, (*path, name))
        else:
            yield " ".join(path) or "robolearn", action


def _set(argv: list[str], option: str, value: str) -> list[str]:
    """``argv`` with ``option`` set to ``value`` (replacing an existing setting)."""
    out = list(argv)
    if option in out:
        i = out.index(option)
        del out[i : i + 2]
    # "--opt=-1": a value that starts with "-" must not be read as an option.
    return [*out, f"{option}={value}"] if value.startswith("-") else [*out, option, value]


def _set_positional(command: str, argv: list[str], value: str) -> list[str]:
    out = list(argv)
    i = next(i for i, a in enumerate(out) if a.startswith("{"))
    out[i] = value
    return out


_NUMBER_TYPES = {int: int, float: float, int_arg: int, float_arg: float}


def number_cases(parser: argparse.ArgumentParser) -> list[tuple[str, list[str]]]:
    """Malformed values of every numeric option of every command."""
    cases = []
    for command, leaf in leaf_parsers(parser):
        base = command.split() + BASE[command]
        for action in leaf._actions:
            kind = _NUMBER_TYPES.get(action.type)  # the CLI swaps int/float for strict parsers
            if not action.option_strings or kind is None:
                continue
            opt = action.option_strings[-1]
            nargs = action.nargs if isinstance(action.nargs, int) else 1
            values = ["abc"]
            if kind is float:
                values += ["nan", "inf", "-inf"]
                if opt in NON_NEGATIVE_FLOATS:
                    values.append("-1")
            else:
                values += ["-1", "1.5"]
            for v in values:
                if nargs == 1:
                    argv = _set(base, opt, v)
                else:  # e.g. --state R C: the bad value in the first slot
                    i = base.index(opt) if opt in base else None
                    argv = list(base) if i is not None else [*base, opt, *["0"] * nargs]
                    i = argv.index(opt)
                    argv[i + 1] = v
                cases.append((f"{command} {opt} {v}", argv))
    return cases


def path_cases() -> list[tuple[str, list[str]]]:
    """Missing, directory and garbage input files; unusable output paths."""
    cases = []
    for command, options in INPUTS.items():
        base = command.split() + BASE[command]
        for opt in options:
            for label, value in (("missing", "{MISSING}"), ("directory", "{DIR}"),
                                 ("empty file", "{EMPTY}"), ("random bytes", "{GARBAGE}")):
                if opt.startswith("<"):
                    argv = _set_positional(command, base, value)
                else:
                    argv = _set(base, opt, value)
                cases.append((f"{command} {opt} {label}", argv))
    for command, (opt, kind) in OUTPUTS.items():
        base = command.split() + BASE[command]
        bad = [("empty", ""), ("under a file", "{FILE}/sub/x")]
        bad.append(("an existing file", "{FILE}") if kind == "dir" else ("a directory", "{DIR}"))
        if command == "search run":
            bad.append(("the working folder", "."))
        for label, value in bad:
            cases.append((f"{command} {opt} {label}", _set(base, opt, value)))
    return cases


def resolve(argv: list[str], root: Path) -> list[str]:
    """Create the placeholder files under ``root`` and substitute them."""
    from robolearn.spinbot import course_data_path

    (root / "a_dir").mkdir(exist_ok=True)
    (root / "a_file.txt").write_text("not a folder\n")
    (root / "empty.txt").write_bytes(b"")
    (root / "garbage.bin").write_bytes(bytes(range(256)) * 8)
    subs = {"{COURSE}": str(course_data_path()), "{MISSING}": str(root / "no_such_file.txt"),
            "{DIR}": str(root / "a_dir"), "{EMPTY}": str(root / "empty.txt"),
            "{GARBAGE}": str(root / "garbage.bin"), "{FILE}": str(root / "a_file.txt"),
            "{RUNDIR}": str(root / "no_such_run")}
    out = []
    for a in argv:
        for k, v in subs.items():
            a = a.replace(k, v)
        out.append(a)
    return out
