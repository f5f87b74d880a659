"""``robolearn spinbot``: simulate data sets, identify the sheet's model, plot the fit."""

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
from robolearn.cli._simulation import (
    MAX_PHYSICAL,
    SIMULATION_RULES,
    add_simulation_options,
    check_output,
    simulation_config,
    write_and_report,
)
from robolearn.errors import ParameterError
from robolearn.io import dumps, output_dir
from robolearn.spinbot.model import M1, M2, G

__all__ = ["register"]


def _simulate(args: argparse.Namespace) -> int:
    from robolearn.spinbot import simulate_spinbot

    for name in ("m1", "m2", "g"):
        validate.finite(f"--{name}", getattr(args, name), maximum=MAX_PHYSICAL)
    check_output(args)
    ds = simulate_spinbot(simulation_config(args), m1=args.m1, m2=args.m2, g=args.g)
    return write_and_report(ds, args, "the Spinbot", m1=args.m1, m2=args.m2, g=args.g)


def _identify(args: argparse.Namespace) -> int:
    # the same code path as ``robolearn identify --model spinbot --method sheet``
    from robolearn.identification.pipeline import identify

    found = identify("spinbot", args.data, "sheet", fmt=format_override(args.data, args.format))
    out, fit = found.summary, found.estimator
    result = dict(out["sheet"], data=str(args.data))
    for note in out["warnings"]:
        sys.stderr.write(f"warning: {note}\n")
    if args.json:
        print(dumps(result))
        return 0
    phys, ci = fit.physical_, fit.confidence_intervals()
    print(f"{args.data}: {out['samples']} samples")
    for name, value, se in zip(result["theta_names"], fit.coef_, fit.std_errors_, strict=True):
        print(f"  {name:>10} = {value:10.4f}  (std error {se:.4f})")
    for name, unit in (("m1", "kg"), ("m2", "kg"), ("g", "m/s^2")):
        interval = "no 95% CI" if ci[name] is None else "95% CI {:.4f} .. {:.4f}".format(*ci[name])
        print(f"  {name:>10} = {phys[name]:10.4f} {unit}  ({interval})")
    if fit.ci_unavailable_:
        print(f"  no confidence interval: {fit.ci_unavailable_}")
    print("  nMSE per joint: " + ", ".join(f"{v:.3e}" for v in fit.nmse_))
    print(f"  condition number {fit.condition_number_:.3g}")
    for warning in fit.violations_:
        print(f"  warning: {warning}")
    print("  plausible" if fit.plausible_ else "  IMPLAUSIBLE estimate")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from robolearn.dataset import MAX_RATE
    from robolearn.spinbot import load_dataset
    from robolearn.spinbot.evaluate import evaluate
    from robolearn.spinbot.sheet import fit_sheet_model

    # Every input is checked before the first figure is written.
    out = output_dir(args.out, "--out")  # a file, a path under a file, '.', unwritable: refused
    if args.rate is not None:
        validate.positive("--rate", args.rate, maximum=MAX_RATE)
    format_override(args.data, args.format)
    if args.test is not None:
        format_override(args.test, args.format)
    ds = load_dataset(args.data, args.format)
    start = None  # a separate test file has its own time axis
    if args.test is not None:
        train, test = ds, load_dataset(args.test, args.format)
    else:
        if not 0 < args.holdout < 1:
            raise ParameterError("--holdout", f"must be a fraction in (0, 1), got {args.holdout}")
        cut = ds.n_samples - round(args.holdout * ds.n_samples)
        if cut < 2 or ds.n_samples - cut < 2:
            raise ParameterError("--holdout", f"{args.holdout} of {ds.n_samples} samples in {args.data} "
                                 f"leaves {cut} for training and {ds.n_samples - cut} for testing; each "
                                 "part needs at least 2")
        train, test = ds.split(cut / ds.n_samples)
        start = train.n_samples
    if args.rate is not None:
        train, test = train.replace(rate=args.rate), test.replace(rate=args.rate)
    fit = fit_sheet_model(train)
    try:
        result = evaluate(train, test, fit, out, test_start=start)
    except OSError as exc:  # name the user's path, not a temporary file
        raise ParameterError("--out", f"cannot write figures into {out} ({exc.strerror or exc})") from None
    result["fit"] = fit.to_dict()
    result["files"] = result.pop("figures")  # the one JSON key for written files
    if args.json:
        print(dumps(result))
    else:
        print(f"trained on {train.n_samples} samples, tested on {test.n_samples}")
        print("  nMSE train: " + ", ".join(f"{v:.3e}" for v in result["nmse_train"]))
        print("  nMSE test:  " + ", ".join(f"{v:.3e}" for v in result["nmse_test"]))
        for path in result["files"]:
            print(f"  wrote {path}")
    return 0


def register(subparsers) -> None:
    parser = subparser(
        subparsers,
        "spinbot",
        help="Spinbot model learning: simulate torque data, identify, evaluate",
        epilog=examples(
            "robolearn spinbot simulate --samples 1000 --seed 1 --out data.txt",
            "robolearn spinbot identify robolearn/data/spinbotdata.txt --json",
            "robolearn spinbot evaluate data.txt --out figures/",
        ),
    )
    sub = parser.add_subparsers(dest="spinbot_command", metavar="COMMAND")
    sub.required = True

    sim = subparser(
        sub,
        "simulate",
        help="generate a torque data set by PD + gravity-compensation tracking in MuJoCo",
        epilog=examples(
            "robolearn spinbot simulate --samples 100 --out course_like.txt",
            "robolearn spinbot simulate --samples 5000 --noise-u 0.1 --out noisy.csv",
            "robolearn spinbot simulate --samples 5000 --viscous 0.5 --coulomb 0.2 --out f.npz",
            "robolearn spinbot simulate --samples 2000 --noise-q 1e-4 --estimate-derivatives "
            "--out enc.txt",
        ),
    )
    add_simulation_options(sim, default_samples=1000)
    sim.add_argument("--m1", type=float, default=M1,
                     help=f"mass at joint 2 in kg ({M1}; at most {MAX_PHYSICAL:g})")
    sim.add_argument("--m2", type=float, default=M2,
                     help=f"end-effector mass in kg ({M2}; at most {MAX_PHYSICAL:g})")
    sim.add_argument("--g", type=float, default=G,
                     help=f"gravity in m/s^2 ({G}; at most {MAX_PHYSICAL:g} in magnitude)")
    add_common(sim)
    option_rules(sim, {**SIMULATION_RULES, "--m1": ALWAYS, "--m2": ALWAYS, "--g": ALWAYS})
    sim.set_defaults(func=_simulate)

    ident = subparser(
        sub,
        "identify",
        help="least squares for theta = [m1+m2, m2, g(m1+m2)] with the sheet's features",
        epilog=examples(
            "robolearn spinbot identify robolearn/data/spinbotdata.txt",
            "robolearn spinbot identify data.npz --json",
        ),
    )
    ident.add_argument("data", type=Path, help="data set (course .txt, .csv or .npz)")
    ident.add_argument("--format", choices=("course", "csv", "npz"), help="override the suffix")
    add_common(ident)
    option_rules(ident, {"data": ALWAYS, "--format": FORMAT_RULE})
    ident.set_defaults(func=_identify)

    ev = subparser(
        sub,
        "evaluate",
        help="fit, then plot measured vs predicted torques (Figure 1) and residuals",
        epilog=examples(
            "robolearn spinbot evaluate data.txt --out figures/",
            "robolearn spinbot evaluate train.txt --test heldout.txt --out figures/ --json",
        ),
    )
    ev.add_argument("data", type=Path, help="training data set")
    ev.add_argument("--out", required=True, help="directory for the figures")
    ev.add_argument("--test", type=Path, help="held-out data set (default: split off the end)")
    ev.add_argument("--holdout", type=float, default=0.3,
                    help="fraction held out at the end (0.3)")
    ev.add_argument("--rate", type=float, help="sample rate in Hz for the time axis "
                    "(default: the file's; course files without a header are 500 Hz; at most "
                    "1e6)")
    ev.add_argument("--format", choices=("course", "csv", "npz"), help="override the suffix")
    add_common(ev)
    option_rules(ev, {"data": ALWAYS, "--out": ALWAYS, "--test": ALWAYS,
                      "--holdout": Rule(excludes=("--test",)), "--rate": ALWAYS,
                      "--format": FORMAT_RULE})
    ev.set_defaults(func=_evaluate)


if __name__ == "__main__":  # pragma: no cover
    sys.exit("run as: robolearn spinbot ...")
