"""Options and output shared by ``robolearn simulate`` and ``robolearn spinbot simulate``."""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import numpy as np

from robolearn import validate
from robolearn.cli import ALWAYS, Rule
from robolearn.dataset import (
    FORMATS,
    MAX_ABS,
    MAX_RATE,
    SUFFIXES,
    TorqueDataset,
    check_readable,
    dataset_bytes,
    output_format,
)
from robolearn.errors import ParameterError
from robolearn.io import atomic_write_bytes, dumps, output_file
from robolearn.numparse import parse_float, parse_int

__all__ = [
    "MAX_PHYSICAL", "MAX_SAMPLES", "SIMULATION_RULES", "add_simulation_options", "check_output",
    "floats", "model_help", "odd_window", "seed_type", "simulation_config", "write_and_report",
]

#: Largest noise std, friction, mass or gravity an option takes: a thousandth of the
#: readers' bound on any value (:data:`robolearn.dataset.MAX_ABS`), so that what is
#: simulated stays readable; the writer refuses anything beyond that bound itself.
MAX_PHYSICAL = MAX_ABS / 1e3
#: Most samples one simulation writes.
MAX_SAMPLES = 10**8

#: When each simulation option has an effect (see robolearn.cli.Rule).
SIMULATION_RULES = {
    "--out": ALWAYS, "--samples": ALWAYS, "--rate": ALWAYS, "--seed": ALWAYS,
    "--noise-q": ALWAYS, "--noise-dq": ALWAYS, "--noise-ddq": ALWAYS, "--noise-u": ALWAYS,
    "--viscous": ALWAYS, "--coulomb": ALWAYS, "--estimate-derivatives": ALWAYS,
    "--savgol-window": Rule({"--estimate-derivatives": None}),
    "--integrator": ALWAYS, "--contact": ALWAYS, "--keep-constrained": ALWAYS, "--sticking": ALWAYS,
    "--format": Rule(text="only where the suffix of --out does not select the format"),
}


def model_help() -> str:
    """``--model`` help: the shipped models by name, or a path to an MJCF file."""
    from robolearn.assets import available_models

    return (f"a shipped model ({', '.join(available_models())}), erd:<robot> (a URDF of the "
            "optional example-robot-data package, e.g. erd:ur5) or a path to an MJCF or URDF file "
            "(a published robot file loads as it ships: missing mesh files are ignored with a note "
            "when every moving body declares its <inertial>)")


def floats(name: str):
    """argparse type: a number or a comma-separated list of numbers (one per joint)."""

    def parse(text: str):
        try:
            values = [parse_float(v) for v in text.split(",")]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: not a number list: {text!r}") from None
        if not all(np.isfinite(values)) or max(abs(v) for v in values) > MAX_PHYSICAL:
            raise argparse.ArgumentTypeError(f"{name}: values must be finite and at most "
                                             f"{MAX_PHYSICAL:g} in magnitude: {text!r}")
        values = [v + 0.0 for v in values]  # -0.0 is 0
        return values[0] if len(values) == 1 else values

    return parse


def seed_type(text: str) -> int:
    """argparse type: a seed, an integer in ``[0, robolearn.validate.SEED_MAX]``."""
    try:
        value = parse_int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    try:
        return validate.seed("--seed", value)
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(exc.message) from None


def odd_window(text: str) -> int:
    """argparse type: a Savitzky-Golay window, an odd integer > 3 (the filter's order)."""
    try:
        value = parse_int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value <= 3 or value % 2 == 0 or value > MAX_SAMPLES:
        raise argparse.ArgumentTypeError(f"must be an odd integer > 3 and at most --samples, "
                                         f"got {value}")
    return value


def add_simulation_options(p: argparse.ArgumentParser, *, default_samples: int | None) -> None:
    """``--out --samples --rate --seed``, noise, friction, derivative estimation, format."""
    p.add_argument("--out", required=True, type=Path,
                   help="output file; its suffix picks the format (.txt/.dat course, .csv, .npz)")
    if default_samples is None:
        p.add_argument("--samples", type=int, required=True,
                       help=f"number of samples simulated (at most {MAX_SAMPLES:.0e}, and the "
                       "memory budget)")
    else:
        p.add_argument("--samples", type=int, default=default_samples,
                       help=f"number of samples simulated (default {default_samples}, at most "
                       f"{MAX_SAMPLES:.0e}, and the memory budget)")
    p.add_argument("--rate", type=float, default=500.0,
                   help=f"control/sample rate in Hz (500; at most {MAX_RATE:g}), independent of the "
                   "physics time step")
    p.add_argument("--seed", type=seed_type, default=0,
                   help=f"random seed, an integer 0 .. {validate.SEED_MAX} (default 0)")
    for group, unit in (("q", "m|rad"), ("dq", "per s"), ("ddq", "per s^2"), ("u", "N|Nm")):
        p.add_argument(f"--noise-{group}", type=float, default=0.0, metavar="STD",
                       help=f"measurement noise std on {group} [{unit}] (0; at most "
                       f"{MAX_PHYSICAL:g})")
    p.add_argument("--viscous", type=floats("--viscous"), default=0.0, metavar="B",
                   help="viscous joint friction ADDED to the file's damping, one value or one per "
                   f"joint (0; at most {MAX_PHYSICAL:g} in magnitude)")
    p.add_argument("--coulomb", type=floats("--coulomb"), default=0.0, metavar="F",
                   help="Coulomb joint friction ADDED to the file's frictionloss, one value or one per "
                   f"joint (0; at most {MAX_PHYSICAL:g} in magnitude)")
    p.add_argument("--estimate-derivatives", action="store_true",
                   help="replace dq, ddq by Savitzky-Golay derivatives of the recorded q")
    p.add_argument("--savgol-window", type=odd_window, default=21,
                   help="Savitzky-Golay window in samples, odd (21)")
    p.add_argument("--integrator", choices=("model", "Euler", "RK4", "implicit", "implicitfast"),
                   default="model",
                   help="MuJoCo integrator of the simulation: the file's own (model, default, with "
                   "its time step) or another in its place")
    p.add_argument("--contact", action="store_true",
                   help="keep the model's contacts (default: disabled for identification data)")
    p.add_argument("--keep-constrained", action="store_true",
                   help="keep samples in which a joint limit, equality constraint or contact acts "
                   "(default: drop them), with their constraint force as channel uc; the data set is "
                   "then flagged constraint_contaminated (.npz or .csv only)")
    p.add_argument("--sticking", choices=("auto", "drop", "keep"), default="auto",
                   help="samples in which a joint's dry friction (frictionloss) is not saturated "
                   "against its velocity (sticking or reversing): drop them (counted in the "
                   "metadata), keep them with the friction's departure from Fc sign(dq) in channel "
                   "uc (.npz or .csv only), or auto (default): drop them while they are at most "
                   "25%% of the samples, else keep them")
    p.add_argument("--format", choices=FORMATS,
                   help="file format (default: from the suffix; .txt is course)")


def check_output(args: argparse.Namespace) -> str:
    """The output format; refuses, before anything runs, an output no reader would accept."""
    out = Path(args.out)
    fmt = output_format(out, args.format)
    output_file(out, "--out")  # a folder, under a file, unwritable, a symbolic-link loop
    if getattr(args, "keep_constrained", False) and fmt == "course":
        raise ParameterError("--keep-constrained", "records the constraint force, which the course "
                             "layout cannot hold; write .npz or .csv")
    if getattr(args, "sticking", "auto") == "keep" and fmt == "course":
        raise ParameterError("--sticking", "keep records the dry friction's departure from "
                             "Fc sign(dq) in channel uc, which the course layout cannot hold; "
                             "write .npz or .csv")
    if args.format is not None and SUFFIXES.get(out.suffix.lower()) == args.format:
        raise ParameterError("--format", f"has no effect here: the suffix {out.suffix!r} already "
                             f"selects {args.format}")
    validate.positive_int("--samples", args.samples, maximum=MAX_SAMPLES)
    validate.positive("--rate", args.rate, maximum=MAX_RATE)
    for group in ("q", "dq", "ddq", "u"):
        validate.non_negative(f"--noise-{group}", getattr(args, f"noise_{group}"),
                              maximum=MAX_PHYSICAL)
    if args.estimate_derivatives and args.savgol_window > args.samples:
        raise ParameterError("--savgol-window", f"{args.savgol_window} is longer than the "
                             f"{args.samples} samples")
    return fmt


def simulation_config(args: argparse.Namespace):
    """The :class:`robolearn.simulate.SimulationConfig` of the parsed options."""
    from robolearn.simulate import Noise, SimulationConfig

    return SimulationConfig(
        args.samples,
        rate=args.rate,
        seed=args.seed,
        noise=Noise(args.noise_q, args.noise_dq, args.noise_ddq, args.noise_u),
        viscous=args.viscous,
        coulomb=args.coulomb,
        estimate_derivatives=args.estimate_derivatives,
        savgol_window=args.savgol_window,
        integrator=args.integrator,
        contact=args.contact,
        constraints="keep" if args.keep_constrained else "drop",
        friction=getattr(args, "sticking", "auto"),
    )


def write_and_report(ds: TorqueDataset, args: argparse.Namespace, what: str, **extra) -> int:
    """Write the data set atomically, print a line or the ``--json`` summary."""
    fmt = check_output(args)
    check_readable(ds, args.out)  # never write what the readers refuse (issue 20)
    data = dataset_bytes(ds, fmt)
    try:
        atomic_write_bytes(args.out, data)
    except OSError as exc:  # name the user's path, not the temporary file
        raise ParameterError("--out", f"cannot write {args.out} ({exc.strerror or exc})") from None
    summary = {"files": [str(args.out)], "format": fmt, "samples": ds.n_samples, "rate": ds.rate,
               "joints": list(ds.joint_names), "seed": args.seed, **extra,
               "metadata": dict(ds.metadata), "sha256": hashlib.sha256(data).hexdigest()}
    if args.json:
        print(dumps(summary))
    else:
        print(f"wrote {ds.n_samples} samples of {what} at {ds.rate:g} Hz to {args.out} ({fmt})")
        meta = ds.metadata
        if meta.get("constraint_samples"):
            done = "dropped" if meta.get("dropped_samples") else "kept and flagged"
            print(f"  {meta['constraint_samples']} samples had an active joint-limit, equality or "
                  f"contact constraint: {done}")
        if meta.get("torque_saturated_samples"):
            print(f"  {meta['torque_saturated_samples']} samples hit the file's actuator force limits")
    return 0
