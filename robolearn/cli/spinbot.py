"""``robolearn spinbot``: simulate data sets, identify the sheet's model, plot the fit."""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

import numpy as np

from robolearn.cli import add_common, examples, subparser
from robolearn.errors import ParameterError
from robolearn.io import dumps


def _floats(name: str):
    """argparse type: a number or a comma-separated list of numbers (one per joint)."""

    def parse(text: str):
        try:
            values = [float(v) for v in text.split(",")]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: not a number list: {text!r}") from None
        if not all(np.isfinite(values)):
            raise argparse.ArgumentTypeError(f"{name}: values must be finite: {text!r}")
        return values[0] if len(values) == 1 else values

    return parse


def _simulate(args: argparse.Namespace) -> int:
    from robolearn.dataset import dataset_bytes
    from robolearn.io import atomic_write_bytes
    from robolearn.simulate import Noise
    from robolearn.spinbot import simulate_spinbot

    fmt = args.format or {".csv": "csv", ".npz": "npz"}.get(Path(args.out).suffix.lower(), "course")
    ds = simulate_spinbot(
        args.samples,
        rate=args.rate,
        seed=args.seed,
        m1=args.m1,
        m2=args.m2,
        g=args.g,
        noise=Noise(args.noise_q, args.noise_dq, args.noise_ddq, args.noise_u),
        viscous=args.viscous,
        coulomb=args.coulomb,
        estimate_derivatives=args.estimate_derivatives,
        savgol_window=args.savgol_window,
        integrator=args.integrator,
    )
    data = dataset_bytes(ds, fmt)
    atomic_write_bytes(args.out, data)
    summary = {
        "path": str(args.out),
        "format": fmt,
        "samples": ds.n_samples,
        "rate": ds.rate,
        "seed": args.seed,
        "m1": args.m1,
        "m2": args.m2,
        "g": args.g,
        "sha256": hashlib.sha256(data).hexdigest(),
    }
    if args.json:
        print(dumps(summary))
    else:
        print(f"wrote {ds.n_samples} samples at {ds.rate:g} Hz to {args.out} ({fmt})")
    return 0


def _identify(args: argparse.Namespace) -> int:
    from robolearn.spinbot import fit_sheet_model, load_dataset

    ds = load_dataset(args.data, args.format)
    fit = fit_sheet_model(ds)
    result = fit.to_dict()
    result["data"] = str(args.data)
    if args.json:
        print(dumps(result))
        return 0
    phys, ci = fit.physical, fit.confidence_intervals()
    print(f"{args.data}: {ds.n_samples} samples")
    for name, value, se in zip(result["theta_names"], fit.theta, fit.std_errors, strict=True):
        print(f"  {name:>10} = {value:10.4f}  (std error {se:.4f})")
    for name, unit in (("m1", "kg"), ("m2", "kg"), ("g", "m/s^2")):
        lo, hi = ci[name]
        print(f"  {name:>10} = {phys[name]:10.4f} {unit}  (95% CI {lo:.4f} .. {hi:.4f})")
    print("  nMSE per joint: " + ", ".join(f"{v:.3e}" for v in fit.nmse))
    print(f"  condition number {fit.condition_number:.3g}")
    for warning in fit.warnings:
        print(f"  warning: {warning}")
    print("  plausible" if fit.plausible else "  IMPLAUSIBLE estimate")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from robolearn.dataset import TorqueDataset
    from robolearn.spinbot import fit_sheet_model, load_dataset
    from robolearn.spinbot.evaluate import evaluate

    ds = load_dataset(args.data, args.format)
    if args.test is not None:
        train, test = ds, load_dataset(args.test, args.format)
    else:
        if not 0 < args.holdout < 1:
            raise ParameterError("--holdout", f"must be a fraction in (0, 1), got {args.holdout}")
        split = round(ds.n_samples * (1 - args.holdout))
        if split < 2 or split >= ds.n_samples:
            raise ParameterError("--holdout", f"leaves no train or test samples of {ds.n_samples}")
        train, test = ds.subset(slice(0, split)), ds.subset(slice(split, None))
    if args.rate is not None and (not np.isfinite(args.rate) or args.rate <= 0):
        raise ParameterError("--rate", f"must be a positive number of Hz, got {args.rate}")
    rate = args.rate or ds.rate or 500.0  # the course recorded at 500 Hz
    train, test = (TorqueDataset(d.q, d.dq, d.ddq, d.u, rate, d.joint_names, d.units)
                   for d in (train, test))
    fit = fit_sheet_model(train)
    result = evaluate(train, test, fit, Path(args.out))
    result["fit"] = fit.to_dict()
    if args.json:
        print(dumps(result))
    else:
        print(f"trained on {train.n_samples} samples, tested on {test.n_samples}")
        print("  nMSE train: " + ", ".join(f"{v:.3e}" for v in result["nmse_train"]))
        print("  nMSE test:  " + ", ".join(f"{v:.3e}" for v in result["nmse_test"]))
        for path in result["figures"]:
            print(f"  wrote {path}")
    return 0


def register(subparsers) -> None:
    parser = subparser(
        subparsers,
        "spinbot",
        help="Spinbot model learning: simulate torque data, identify, evaluate",
        epilog=examples(
            "robolearn spinbot simulate --samples 1000 --seed 1 --out data.txt",
            "robolearn spinbot identify ../shared/data/spinbotdata.txt --json",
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
    sim.add_argument("--out", required=True, type=Path, help="output file")
    sim.add_argument("--samples", type=int, default=1000, help="number of samples (default 1000)")
    sim.add_argument("--rate", type=float, default=500.0, help="control/sample rate in Hz (500)")
    sim.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    sim.add_argument("--m1", type=float, default=0.5, help="mass at joint 2 in kg (0.5)")
    sim.add_argument("--m2", type=float, default=1.5, help="end-effector mass in kg (1.5)")
    sim.add_argument("--g", type=float, default=9.81, help="gravity in m/s^2 (9.81)")
    for group, unit in (("q", "m|rad"), ("dq", "per s"), ("ddq", "per s^2"), ("u", "N|Nm")):
        sim.add_argument(f"--noise-{group}", type=float, default=0.0, metavar="STD",
                         help=f"measurement noise std on {group} [{unit}] (0)")
    sim.add_argument("--viscous", type=_floats("--viscous"), default=0.0, metavar="B",
                     help="viscous joint friction, one value or b1,b2,b3 (0)")
    sim.add_argument("--coulomb", type=_floats("--coulomb"), default=0.0, metavar="F",
                     help="Coulomb joint friction, one value or f1,f2,f3 (0)")
    sim.add_argument("--estimate-derivatives", action="store_true",
                     help="replace dq, ddq by Savitzky-Golay derivatives of the recorded q")
    sim.add_argument("--savgol-window", type=int, default=21, help="filter window (odd, 21)")
    sim.add_argument("--integrator", choices=("RK4", "Euler"), default="RK4")
    sim.add_argument("--format", choices=("course", "csv", "npz"),
                     help="file format (default: from the suffix; .txt is course)")
    add_common(sim)
    sim.set_defaults(func=_simulate)

    ident = subparser(
        sub,
        "identify",
        help="least squares for theta = [m1+m2, m2, g(m1+m2)] with the sheet's features",
        epilog=examples(
            "robolearn spinbot identify ../shared/data/spinbotdata.txt",
            "robolearn spinbot identify data.npz --json",
        ),
    )
    ident.add_argument("data", type=Path, help="data set (course .txt, .csv or .npz)")
    ident.add_argument("--format", choices=("course", "csv", "npz"), help="override the suffix")
    add_common(ident)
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
    ev.add_argument("--out", required=True, type=Path, help="directory for the figures")
    ev.add_argument("--test", type=Path, help="held-out data set (default: split off the end)")
    ev.add_argument("--holdout", type=float, default=0.3,
                    help="fraction held out at the end when --test is not given (0.3)")
    ev.add_argument("--rate", type=float, help="sample rate in Hz for the time axis "
                    "(default: the file's, else 500 as in the course recording)")
    ev.add_argument("--format", choices=("course", "csv", "npz"), help="override the suffix")
    add_common(ev)
    ev.set_defaults(func=_evaluate)


if __name__ == "__main__":  # pragma: no cover
    sys.exit("run as: robolearn spinbot ...")
