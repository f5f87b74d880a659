"""``robolearn reproduce``: the whole exercise, headless, into one report."""

from __future__ import annotations

import argparse

from robolearn import validate
from robolearn.cli import ALWAYS, Rule, add_common, examples, option_rules, subparser
from robolearn.errors import ParameterError
from robolearn.io import dumps, output_dir

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    from robolearn.reproduce import Options, reproduce
    from robolearn.spinbot.report import find_course_data

    out = output_dir(args.out, "--out")  # before the minutes of work, not after
    validate.seed("--seed", args.seed)
    only = None
    if args.only is not None:
        only = tuple(p.strip() for p in args.only.split(",") if p.strip())
        if not only:
            raise ParameterError("--only", f"{args.only!r} names no part (omit --only to run all)")
        if args.profile is not None and not any(p.startswith("policy_search") for p in only):
            raise ParameterError("--profile", "has no effect here: --only runs no "
                                 "policy_search part")
        if args.course_data and not {"model_learning", "identification"} & set(only):
            raise ParameterError("--course-data", "has no effect here: --only runs neither "
                                 "model_learning nor identification")
    profile = args.profile or "both"
    profiles = None if profile == "both" else (profile,)  # None: every profile
    opt = Options(quick=args.quick, profiles=profiles,
                  course_data=find_course_data(args.course_data), seed=args.seed)
    if args.course_data:  # a malformed file is refused before any progress line or folder
        from robolearn.spinbot import load_dataset

        load_dataset(opt.course_data or args.course_data)
    summary = reproduce(out, opt, only=only)  # progress lines: logging (quiet: none)
    if args.json:
        print(dumps({"files": summary["files"], "wall_seconds": summary["timings"]["wall_seconds"],
                     "reused": summary["timings"]["reused"]}))
    else:
        print(f"wrote {out / 'report.md'} and {out / 'report.html'}")
    return 0


def register(subparsers) -> None:
    from robolearn.throw.profiles import PROFILES

    parser = subparser(
        subparsers,
        "reproduce",
        help="run every experiment of the exercise into DIR/report.md and report.html",
        description=(
            "Run every experiment of the exercise headless and seeded: Spinbot model "
            "learning and identification, grid-world dynamic programming, policy search "
            "on the throwing pendulum and the exploration comparison. Writes DIR/report.md, "
            "a self-contained DIR/report.html, every figure as PNG and PDF, "
            "DIR/results.json (every number; the same seed gives the same file) and "
            "DIR/timings.json. Re-running with the same --out reuses finished parts."
        ),
        epilog=examples(
            "robolearn reproduce --quick --out reproduce",
            "robolearn reproduce --profile course --out full",
            "robolearn reproduce --quick --only model_learning,gridworld --seed 1 --out r1",
            "robolearn reproduce --course-data robolearn/data/spinbotdata.txt --out r --json",
        ),
    )
    parser.add_argument("--out", default="reproduce",
                        help="output folder, relative to the current directory or absolute "
                             "(default: ./reproduce)")
    parser.add_argument("--quick", action="store_true",
                        help="reduced trials/iterations (under 2 minutes on 2 cores)")
    parser.add_argument("--profile", choices=(*PROFILES, "both"), default=None,
                        help="throwing-task profile(s) for policy search (default: both, "
                             "reported side by side); an error when --only runs no "
                             "policy_search part")
    parser.add_argument("--course-data", metavar="FILE",
                        help="course Spinbot recording (default: the copy shipped in "
                             "robolearn/data/spinbotdata.txt); an error when --only runs "
                             "neither model_learning nor identification")
    parser.add_argument("--seed", type=int, default=0,
                        help=f"base seed (0 .. {validate.SEED_MAX}, default 0); every random "
                             "process of every part derives its seed from it")
    parser.add_argument("--only", metavar="PART[,PART]",
                        help="run only these parts (model_learning, identification, gridworld, "
                             "policy_search_<profile>, exploration); default: all")
    add_common(parser)
    checked = Rule(text="checked against --only")
    option_rules(parser, {"--out": ALWAYS, "--quick": ALWAYS, "--profile": checked,
                          "--course-data": checked, "--seed": ALWAYS, "--only": ALWAYS})
    parser.set_defaults(func=_run)
