"""``robolearn identify``: rigid-body identification of any MJCF or URDF chain from torque data
(or of a payload on one of its bodies)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from robolearn import validate
from robolearn.cli import (
    ALWAYS,
    FORMAT_RULE,
    Rule,
    add_common,
    examples,
    format_override,
    option_rules,
    subparser,
)
from robolearn.cli._simulation import model_help
from robolearn.errors import ParameterError
from robolearn.estimation.registry import ESTIMATORS
from robolearn.io import dumps, output_dir

__all__ = ["METHODS", "register", "run"]

#: ``--method`` choices: the registered methods (:data:`robolearn.estimation.registry.ESTIMATORS`).
METHODS = ESTIMATORS.names()


def hybrid_cv_cost(k: int) -> str:
    """The up-front statement of what ``--method hybrid --cv K`` costs: K + 1 hybrid fits."""
    import inspect

    from robolearn.identification.hybrid import HybridGP

    defaults = {n: p.default for n, p in inspect.signature(HybridGP.__init__).parameters.items()}
    return (f"note: --method hybrid --cv {k} fits the hybrid model {k + 1} times (all the data, then "
            f"each of {k} folds): per fit, one Gaussian process per joint on {defaults['n_subset']} "
            f"samples plus {defaults['n_inducing']} inducing points over all of them; expect "
            f"{k + 1} times the minutes of one hybrid fit (progress on a terminal)")


def register(subparsers) -> None:
    p = subparser(
        subparsers,
        "identify",
        help="identify inertial and friction parameters from torque data",
        epilog=examples(
            "robolearn identify --model spinbot --data robolearn/data/spinbotdata.txt --json",
            "robolearn identify --model spinbot --data robolearn/data/spinbotdata.txt --method sheet",
            "robolearn identify --model menagerie/panda_nohand --data d.npz --truth --holdout 0.3",
            "robolearn identify --model arm.xml --data d.csv --method physical --plot figures/",
            "robolearn identify --model pend2d --data d.npz --no-viscous --method hybrid",
            "robolearn identify --model erd:ur5 --data d.npz --truth --cv 5",
            "robolearn identify --model arm.urdf --data joint_states.csv --format log --cutoff 10",
            "robolearn identify --model menagerie/gen3 --data a.csv b.csv --format log --validate c.csv",
            "robolearn identify --model menagerie/ur5e --data with_load.npz --payload wrist_3_link",
        ),
    )
    p.add_argument("--model", required=True, help=model_help())
    p.add_argument("--data", required=True, nargs="+", metavar="FILE",
                   help="torque data set (course .txt, .csv or .npz) or a CSV robot log (--format log); "
                        "several files are each read (resampled and filtered) on their own, then "
                        "stacked")
    p.add_argument("--validate", nargs="+", default=None, metavar="FILE",
                   help="other trajectories (read as --data is) to score the fit on: per-joint "
                        "nMSE pooled and per file, next to the --model file's own parameters on "
                        "the same samples (the baseline row)")
    p.add_argument("--format", choices=("course", "csv", "npz", "log"), default=None,
                   help="data format, overriding the file suffix; log: a CSV robot log with a time "
                        "column and per-joint position/velocity/effort columns (a joint_states "
                        "export, or t, q_1.., u_1..), mapped to the model's joints by name, "
                        "resampled when uneven, filtered and differentiated (see --cutoff)")
    p.add_argument("--cutoff", type=float, default=None, metavar="HZ",
                   help="cutoff of the zero-phase Butterworth filter of a robot log (default: ten times the "
                        "frequency below which 99%% of the positions' power lies, reported)")
    p.add_argument("--joint-map", type=_joint_pairs, action="append", default=None,
                   metavar="FILE_JOINT=MODEL_JOINT",
                   help="map a robot log's joint names to the model's (repeatable, or comma-separated: "
                        "panda_joint1=joint1,panda_joint2=joint2); without it equal names match, then a "
                        "name suffix, the prefix most joints share winning (noted)")
    p.add_argument("--effort", default=None, metavar="WORD",
                   help="the word naming a robot log's effort columns (e.g. TorqueSm for TorqueSm1..7) "
                        "instead of effort/torque")
    p.add_argument("--time-column", default=None, metavar="NAME",
                   help="a robot log's time column, where several qualify")
    p.add_argument("--time-unit", choices=("s", "ms", "us", "ns"), default=None,
                   help="unit of a robot log's time column, overriding its header (a 1 kHz sample "
                        "counter: ms)")
    p.add_argument("--gaps", choices=("refuse", "split"), default="refuse",
                   help="a robot log's timestamp gaps above --max-gap median intervals: refuse (default) "
                        "or split the log there, each segment filtered on its own")
    p.add_argument("--max-gap", type=float, default=None, metavar="INTERVALS",
                   help="largest gap interpolated, in median intervals (default 10)")
    p.add_argument("--compensate-lag", action="store_true",
                   help="shift a robot log's measured velocity by its estimated lag behind the "
                        "derivative of the position (the lag is always reported)")
    p.add_argument("--method", choices=METHODS, default="ols",
                   help=", ".join(m.help or m.name for m in ESTIMATORS.methods()))
    # What MuJoCo's URDF parser maps onto each column (URDF has no rotor inertia).
    for flag, what, key, urdf in (
            ("armature", "rotor inertia (MuJoCo armature)", "armature", "a URDF declares none"),
            ("viscous", "viscous friction (MuJoCo damping)", "damping",
             "in a URDF, the joint's dynamics damping"),
            ("coulomb", "Coulomb friction (MuJoCo frictionloss)", "frictionloss",
             "in a URDF, the joint's dynamics friction")):
        p.add_argument(f"--{flag}", action=argparse.BooleanOptionalAction, default=None,
                       help=f"identify {what} per joint; default: exactly when the --model file "
                            f"(MJCF or URDF) declares a non-zero {key} ({urdf})")
    p.add_argument("--columns", default=None, metavar="TERMS",
                   help="the regressor's per-joint columns, comma-separated, in place of "
                        "--armature/--viscous/--coulomb/--offsets: "
                        f"{', '.join(_term_forms())}; 'none': inertial columns only "
                        "(e.g. 'viscous,tanh(0.05),offsets')")
    p.add_argument("--offsets", action=argparse.BooleanOptionalAction, default=None,
                   help="identify a constant joint-torque offset per joint (u0_<joint>); default: "
                        "only when the data's metadata states one (offset_added)")
    p.add_argument("--prior", choices=("file", "none"), default=None,
                   help="prior of --method physical: file pulls toward the --model file's inertial "
                        "parameters (weight chosen by validation) within mass and centre-of-mass "
                        "bounds, and reports total mass, distance to the file and per-link "
                        "plausibility with its rule; default: file for --format log, else none")
    p.add_argument("--torque-side", choices=("motor", "link"), default=None,
                   help="what the torque sensor measures: motor (sees rotor inertia) or link (a "
                        "link-side sensor: no armature columns by default); default: the model's "
                        "columns for simulated data, motor side for a real log")
    p.add_argument("--solver", choices=("CLARABEL", "SCS"), default="CLARABEL",
                   help="cvxpy solver of --method physical")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the random states that define the base parameters (and of the "
                        f"GP subsets of --method hybrid); an integer 0 .. {validate.SEED_MAX}")
    p.add_argument("--holdout", type=float, default=0.0,
                   help="fraction of samples (the last ones) held out to report held-out nMSE; "
                        "0 (default) fits on all")
    p.add_argument("--truth", action="store_true",
                   help="compare with the --model file's own parameters (MJCF or URDF): relative "
                        "base-parameter error and per-joint held-out nMSE (for simulated data)")
    p.add_argument("--cv", type=int, default=None, metavar="K",
                   help="K-fold cross-validation over K contiguous folds: per-joint held-out nMSE "
                        "per fold, their mean and spread (K >= 2)")
    p.add_argument("--payload", default=None, metavar="BODY",
                   help="identify the 10 inertial parameters of a payload fixed to BODY from "
                        "--data taken with it; the arm is the --model file's, or identified from "
                        "--arm-data")
    p.add_argument("--arm-data", default=None, metavar="FILE",
                   help="data of the arm without the payload, to identify the arm "
                        "first (with --method ols, wls or physical)")
    p.add_argument("--plot", type=Path, default=None, metavar="DIR",
                   help="write measured vs predicted forces (identify_torques.png/.pdf) to DIR")
    add_common(p)
    rigid_methods = tuple(m.name for m in ESTIMATORS.methods() if m.rigid_body)
    rigid = Rule({"--method": rigid_methods})
    option_rules(p, {"--model": ALWAYS, "--data": ALWAYS, "--format": FORMAT_RULE, "--method": ALWAYS,
                     "--validate": Rule(excludes=("--payload",)),
                     "--armature": rigid, "--viscous": rigid, "--coulomb": rigid, "--seed": rigid,
                     "--solver": Rule({"--method": tuple(m.name for m in ESTIMATORS.methods()
                                                         if "solver" in m.options)}), "--holdout": ALWAYS,
                     "--prior": Rule({"--method": ("physical",)}, excludes=("--payload",)),
                     "--truth": rigid, "--plot": ALWAYS,
                     "--cutoff": Rule({"--format": ("log",)}),
                     "--columns": Rule({"--method": rigid_methods},
                                       excludes=("--payload", "--armature", "--viscous", "--coulomb",
                                                 "--offsets")),
                     **{flag: Rule({"--format": ("log",)}) for flag in _LOG_OPTIONS.values()},
                     "--offsets": Rule({"--method": rigid_methods},
                                       excludes=("--payload",)),
                     "--torque-side": Rule({"--method": rigid_methods}, excludes=("--payload",)),
                     "--cv": Rule(excludes=("--holdout", "--payload")),
                     "--payload": Rule({"--method": ("ols", "wls", "physical")}),
                     "--arm-data": Rule({"--payload": None})})
    p.set_defaults(func=run)


#: Keyword arguments of :func:`robolearn.logs.load_log` and the options that set them.
_LOG_OPTIONS = {"joint_map": "--joint-map", "effort": "--effort", "time_column": "--time-column",
                "time_unit": "--time-unit", "gaps": "--gaps", "max_gap": "--max-gap",
                "compensate_lag": "--compensate-lag"}
#: Arguments of :func:`robolearn.identification.identify` and the options that set them.
_FLAGS = {"method": "--method", "seed": "--seed", "holdout": "--holdout", "truth": "--truth",
          "cv": "--cv", "cutoff": "--cutoff", "offsets": "--offsets", "validate_on": "--validate",
          "prior": "--prior", "data": "--data", "columns": "--columns", "torque_side": "--torque-side",
          **_LOG_OPTIONS}


def _term_forms() -> list[str]:
    """Each registered column term as written in --columns (a new term file shows up here)."""
    import dataclasses

    from robolearn.columns import TERMS

    out = []
    for key, cls in sorted(TERMS.items(), key=lambda kv: (kv[1].order, kv[0])):
        args = [f.name.upper()[0] for f in dataclasses.fields(cls)]
        out.append(f"{key}({','.join(args)})" if args else key)
    return out


def _joint_pairs(text: str) -> dict[str, str]:
    """argparse type of ``--joint-map``: ``A=B[,C=D...]``."""
    out = {}
    for item in text.split(","):
        src, sep, dst = (part.strip() for part in item.partition("="))
        if not sep or not src or not dst:
            raise argparse.ArgumentTypeError(f"expected FILE_JOINT=MODEL_JOINT, got {item.strip()!r}")
        if src in out:
            raise argparse.ArgumentTypeError(f"joint {src!r} mapped twice")
        out[src] = dst
    return out


def _log_options(args) -> dict:
    """The robot-log options given, as :func:`robolearn.logs.load_log` keywords."""
    out: dict = {}
    if args.joint_map:
        merged: dict[str, str] = {}
        for pairs in args.joint_map:
            twice = sorted(set(merged) & set(pairs))
            if twice:
                raise ParameterError("--joint-map", f"joint {twice[0]!r} mapped twice")
            merged.update(pairs)
        out["joint_map"] = merged
    for key in ("effort", "time_column", "time_unit", "max_gap"):
        if getattr(args, key) is not None:
            out[key] = getattr(args, key)
    if args.gaps != "refuse":
        out["gaps"] = args.gaps
    if args.compensate_lag:
        out["compensate_lag"] = True
    return out


def _run_payload(args) -> int:
    from robolearn.identification.pipeline import identify_payload_data

    if len(args.data) > 1:
        raise ParameterError("--data", "--payload takes one data file")
    data = args.data[0]
    given = [flag for flag, on in (("--cv", args.cv), ("--holdout", args.holdout), ("--truth", args.truth),
                                   ("--plot", args.plot is not None), ("--offsets", args.offsets),
                                   ("--columns", args.columns))
             if on]
    given += [_LOG_OPTIONS[key] for key in _log_options(args)]
    if given:
        raise ParameterError("--payload", f"takes none of {', '.join(given)}")
    try:
        out = identify_payload_data(args.model, data, args.payload, arm_data=args.arm_data,
                                    method=args.method, fmt=format_override(data, args.format),
                                    solver=args.solver,
                                    seed=args.seed, cutoff=args.cutoff)
    except ParameterError as exc:
        if exc.name not in _FLAGS:
            raise
        raise ParameterError(_FLAGS[exc.name], exc.message) from None
    for note in out["warnings"]:
        sys.stderr.write(f"warning: {note}\n")
    if args.json:
        print(dumps(out))
        return 0
    from robolearn.identification.text import format_payload

    print(format_payload(out))
    return 0


def run(args) -> int:
    from robolearn.identification.pipeline import identify

    if args.cv is not None and args.cv < 2:  # --cv 0 is refused like --cv 1: no folds to cross
        raise ParameterError("--cv", f"K must be at least 2 folds, got {args.cv}")
    if args.payload is not None:
        return _run_payload(args)
    if args.arm_data is not None:
        raise ParameterError("--arm-data", "only with --payload")
    plot = None if args.plot is None else output_dir(args.plot, "--plot", allow_cwd=True)
    fmt = args.format
    for path in [*args.data, *(args.validate or [])]:
        fmt = format_override(path, args.format)
    data = args.data[0] if len(args.data) == 1 else list(args.data)
    if args.method == "hybrid" and args.cv:  # minutes with no other output: the cost first
        sys.stderr.write(hybrid_cv_cost(args.cv) + "\n")
        sys.stderr.flush()
    try:
        result = identify(
            args.model, data, args.method, fmt=fmt, validate_on=args.validate,
            columns=args.columns, armature=args.armature, viscous=args.viscous, coulomb=args.coulomb,
            offsets=args.offsets, torque_side=args.torque_side,
            solver=args.solver, seed=args.seed, holdout=args.holdout, truth=args.truth, cv=args.cv or 0,
            cutoff=args.cutoff, prior=args.prior, log_options=_log_options(args),
        )
    except ParameterError as exc:  # name the option, not the library's argument
        if exc.name not in _FLAGS:
            raise
        raise ParameterError(_FLAGS[exc.name], exc.message) from None
    out = result.summary
    if plot is not None:
        from robolearn.figures import save_figure
        from robolearn.identification.plots import torque_figure

        evaluation, robot = result.evaluation, result.robot
        which = ("validation" if "validation" in out else "held-out" if "heldout_nmse" in out
                 else "training")
        fig = torque_figure(evaluation.u, result.predicted, robot.joint_names, robot.joint_types,
                            rate=evaluation.rate,
                            title=f"{args.method} on {Path(str(args.model)).name}: {which} data")
        out["figures"] = [str(p) for p in save_figure(fig, plot / "identify_torques")]
        if "validation" in out and result.baseline is not None:
            from robolearn.identification.validation_plot import validation_figure

            fig = validation_figure(evaluation.u, result.predicted, result.baseline, robot.joint_names,
                                    robot.joint_types, rate=evaluation.rate, physical=out.get("physical"),
                                    title=f"{args.method} on {Path(str(args.model)).name}, validation")
            out["figures"] += [str(p) for p in save_figure(fig, plot / "identify_validation")]
    if "column_choice" in out:  # what was chosen for real data, and why
        sys.stderr.write(f"note: {out['column_choice']['reason']}\n")
    for note in out["warnings"]:
        sys.stderr.write(f"warning: {note}\n")
    if args.json:
        print(dumps(out))
        return 0
    from robolearn.identification.text import format_fit

    print(format_fit(out))
    return 0
