"""Options and output shared by ``robolearn simulate`` and ``robolearn spinbot simulate``."""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import numpy as np

from robolearn.dataset import FORMATS, TorqueDataset, dataset_bytes
from robolearn.io import atomic_write_bytes, dumps, output_file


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


def add_simulation_options(p: argparse.ArgumentParser, *, default_samples: int | None) -> None:
    """``--out --samples --rate --seed``, noise, friction, derivative estimation, format."""
    p.add_argument("--out", required=True, type=Path, help="output file")
    if default_samples is None:
        p.add_argument("--samples", type=int, required=True, help="number of samples")
    else:
        p.add_argument("--samples", type=int, default=default_samples,
                       help=f"number of samples (default {default_samples})")
    p.add_argument("--rate", type=float, default=500.0, help="control/sample rate in Hz (500)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    for group, unit in (("q", "m|rad"), ("dq", "per s"), ("ddq", "per s^2"), ("u", "N|Nm")):
        p.add_argument(f"--noise-{group}", type=float, default=0.0, metavar="STD",
                       help=f"measurement noise std on {group} [{unit}] (0)")
    p.add_argument("--viscous", type=floats("--viscous"), default=0.0, metavar="B",
                   help="viscous joint friction, one value or one per joint (0)")
    p.add_argument("--coulomb", type=floats("--coulomb"), default=0.0, metavar="F",
                   help="Coulomb joint friction, one value or one per joint (0)")
    p.add_argument("--estimate-derivatives", action="store_true",
                   help="replace dq, ddq by Savitzky-Golay derivatives of the recorded q")
    p.add_argument("--savgol-window", type=int, default=21, help="filter window (odd, 21)")
    p.add_argument("--integrator", choices=("RK4", "Euler"), default="RK4")
    p.add_argument("--format", choices=FORMATS,
                   help="file format (default: from the suffix; .txt is course)")


def simulation_kwargs(args: argparse.Namespace) -> dict:
    """Keyword arguments of :func:`robolearn.simulate.simulate` from the parsed options."""
    from robolearn.simulate import Noise

    output_file(args.out, "--out")  # called before the simulation: refuse a bad path first
    return {
        "rate": args.rate,
        "seed": args.seed,
        "noise": Noise(args.noise_q, args.noise_dq, args.noise_ddq, args.noise_u),
        "viscous": args.viscous,
        "coulomb": args.coulomb,
        "estimate_derivatives": args.estimate_derivatives,
        "savgol_window": args.savgol_window,
        "integrator": args.integrator,
    }


def write_and_report(ds: TorqueDataset, args: argparse.Namespace, what: str, **extra) -> int:
    """Write the data set atomically, print a line or the ``--json`` summary."""
    fmt = args.format or {".csv": "csv", ".npz": "npz"}.get(Path(args.out).suffix.lower(), "course")
    data = dataset_bytes(ds, fmt)
    atomic_write_bytes(args.out, data)
    summary = {"files": [str(args.out)], "format": fmt, "samples": ds.n_samples, "rate": ds.rate,
               "joints": list(ds.joint_names), "seed": args.seed, **extra,
               "sha256": hashlib.sha256(data).hexdigest()}
    if args.json:
        print(dumps(summary))
    else:
        print(f"wrote {ds.n_samples} samples of {what} at {ds.rate:g} Hz to {args.out} ({fmt})")
    return 0
