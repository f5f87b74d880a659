"""Options and output shared by ``robolearn simulate`` and ``robolearn spinbot simulate``."""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import numpy as np

from robolearn.dataset import FORMATS, TorqueDataset, dataset_bytes, output_format
from robolearn.errors import ParameterError
from robolearn.io import atomic_write_bytes, dumps


def model_help() -> str:
    """``--model`` help: the shipped models by name, or a path to an MJCF file."""
    from robolearn.assets import available_models

    return (f"a shipped model ({', '.join(available_models())}) or a path to an MJCF file (a "
            "published robot file loads as it ships: missing mesh files are ignored with a note "
            "when every moving body declares its <inertial>)")


def floats(name: str):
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


def seed_type(text: str) -> int:
    """argparse type: a seed, an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def odd_window(text: str) -> int:
    """argparse type: a Savitzky-Golay window, an odd integer > 3 (the filter's order)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value <= 3 or value % 2 == 0:
        raise argparse.ArgumentTypeError(f"must be an odd integer > 3, got {value}")
    return value


def add_simulation_options(p: argparse.ArgumentParser, *, default_samples: int | None) -> None:
    """``--out --samples --rate --seed``, noise, friction, derivative estimation, format."""
    p.add_argument("--out", required=True, type=Path,
                   help="output file; its suffix picks the format (.txt/.dat course, .csv, .npz)")
    if default_samples is None:
        p.add_argument("--samples", type=int, required=True, help="number of samples simulated")
    else:
        p.add_argument("--samples", type=int, default=default_samples,
                       help=f"number of samples simulated (default {default_samples})")
    p.add_argument("--rate", type=float, default=500.0,
                   help="control/sample rate in Hz (500), independent of the physics time step")
    p.add_argument("--seed", type=seed_type, default=0, help="random seed, an integer >= 0 (default 0)")
    for group, unit in (("q", "m|rad"), ("dq", "per s"), ("ddq", "per s^2"), ("u", "N|Nm")):
        p.add_argument(f"--noise-{group}", type=float, default=0.0, metavar="STD",
                       help=f"measurement noise std on {group} [{unit}] (0)")
    p.add_argument("--viscous", type=floats("--viscous"), default=0.0, metavar="B",
                   help="viscous joint friction ADDED to the file's damping, one value or one per "
                   "joint (0)")
    p.add_argument("--coulomb", type=floats("--coulomb"), default=0.0, metavar="F",
                   help="Coulomb joint friction ADDED to the file's frictionloss, one value or one per "
                   "joint (0)")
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
    if out.is_dir():
        raise ParameterError("--out", f"{out} is a directory; give a file name")
    if out.parent.exists() and not out.parent.is_dir():
        raise ParameterError("--out", f"{out}: {out.parent} is not a directory")
    if getattr(args, "keep_constrained", False) and fmt == "course":
        raise ParameterError("--keep-constrained", "records the constraint force, which the course "
                             "layout cannot hold; write .npz or .csv")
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
