"""``robolearn identify``: rigid-body identification of any MJCF chain from torque data."""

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
from robolearn.io import dumps, output_dir

#: ``--method`` choices: the keys of :data:`robolearn.identification.pipeline.ESTIMATORS`.
METHODS = ("ols", "wls", "physical", "hybrid", "sheet")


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
        ),
    )
    p.add_argument("--model", required=True, help=model_help())
    p.add_argument("--data", required=True, help="torque data set (course .txt, .csv or .npz)")
    p.add_argument("--format", choices=("course", "csv", "npz"), default=None,
                   help="data format, overriding the file suffix")
    p.add_argument("--method", choices=METHODS, default="ols",
                   help="ols (default), wls (per-joint noise weights), physical (physically "
                        "consistent SDP), hybrid (rigid body + GP residual), sheet (the course "
                        "sheet's Spinbot least squares)")
    for flag, what, key in (("armature", "rotor inertia (MuJoCo armature)", "armature"),
                            ("viscous", "viscous friction (MuJoCo damping)", "damping"),
                            ("coulomb", "Coulomb friction (MuJoCo frictionloss)", "frictionloss")):
        p.add_argument(f"--{flag}", action=argparse.BooleanOptionalAction, default=None,
                       help=f"identify {what} per joint; default: exactly when the MJCF declares "
                            f"a non-zero {key}")
    p.add_argument("--solver", choices=("CLARABEL", "SCS"), default="CLARABEL",
                   help="cvxpy solver of --method physical")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the random states that define the base parameters (and of the "
                        f"GP subsets of --method hybrid); an integer 0 .. {validate.SEED_MAX}")
    p.add_argument("--holdout", type=float, default=0.0,
                   help="fraction of samples (the last ones) held out to report held-out nMSE; "
                        "0 (default) fits on all")
    p.add_argument("--truth", action="store_true",
                   help="compare with the MJCF's own parameters: relative base-parameter error "
                        "and per-joint held-out nMSE (for simulated data)")
    p.add_argument("--plot", type=Path, default=None, metavar="DIR",
                   help="write measured vs predicted forces (identify_torques.png/.pdf) to DIR")
    add_common(p)
    rigid = Rule({"--method": ("ols", "wls", "physical", "hybrid")})
    option_rules(p, {"--model": ALWAYS, "--data": ALWAYS, "--format": FORMAT_RULE, "--method": ALWAYS,
                     "--armature": rigid, "--viscous": rigid, "--coulomb": rigid, "--seed": rigid,
                     "--solver": Rule({"--method": ("physical",)}), "--holdout": ALWAYS,
                     "--truth": rigid, "--plot": ALWAYS})
    p.set_defaults(func=run)


#: Arguments of :func:`robolearn.identification.identify` and the options that set them.
_FLAGS = {"method": "--method", "seed": "--seed", "holdout": "--holdout", "truth": "--truth"}


def run(args) -> int:
    from robolearn.identification.pipeline import identify

    plot = None if args.plot is None else output_dir(args.plot, "--plot", allow_cwd=True)
    try:
        result = identify(
            args.model, args.data, args.method, fmt=format_override(args.data, args.format),
            armature=args.armature,
            viscous=args.viscous, coulomb=args.coulomb, solver=args.solver, seed=args.seed,
            holdout=args.holdout, truth=args.truth,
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
        which = "held-out" if "heldout_nmse" in out else "training"
        fig = torque_figure(evaluation.u, result.predicted, robot.joint_names, robot.joint_types,
                            rate=evaluation.rate,
                            title=f"{args.method} on {Path(str(args.model)).name}: {which} data")
        out["figures"] = [str(p) for p in save_figure(fig, plot / "identify_torques")]
    for note in out["warnings"]:
        sys.stderr.write(f"warning: {note}\n")
    if args.json:
        print(dumps(out))
        return 0
    from robolearn.identification.text import format_fit

    print(format_fit(out))
    return 0
