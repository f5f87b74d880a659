"""``robolearn simulate``: torque data for any MJCF chain (PD tracking in MuJoCo)."""

from __future__ import annotations

from robolearn.cli import ALWAYS, add_common, examples, option_rules, subparser
from robolearn.cli._simulation import (
    SIMULATION_RULES,
    add_simulation_options,
    check_output,
    model_help,
    simulation_config,
    write_and_report,
)

__all__ = ["register", "run"]


def register(subparsers) -> None:
    p = subparser(
        subparsers,
        "simulate",
        help="simulate a torque data set for a shipped model or an MJCF file",
        epilog=examples(
            "robolearn simulate --model spinbot --samples 2000 --seed 1 --out d.txt",
            "robolearn simulate --model pend2d --samples 5000 --viscous 0.2 --coulomb 0.3 "
            "--noise-u 0.05 --out d.npz",
            "robolearn simulate --model arm.xml --samples 5000 --keep-constrained --out d.npz",
        ),
    )
    p.add_argument("--model", required=True, help=model_help())
    add_simulation_options(p, default_samples=None)
    add_common(p)
    option_rules(p, {"--model": ALWAYS, **SIMULATION_RULES})
    p.set_defaults(func=run)


#: From this many joints on, ``simulate`` states the cost of its gain analysis first.
LARGE_MODEL_JOINTS = 100
#: Generalised eigenvalue problems the default-gain search solves at most (2 masses x
#: (2 + 40 bisection steps) stability checks, probed at up to 17 configurations).
_GAIN_EIGH = 85


def _gain_seconds(n: int) -> float:
    """Seconds the default-gain search's eigenvalue problems take for ``n`` joints, timed on
    a smaller problem here and scaled by n^3."""
    import time

    import numpy as np
    from scipy.linalg import eigh

    k = min(n, 120)
    a = np.eye(k) + np.full((k, k), 0.01)
    t = time.perf_counter()
    for _ in range(3):
        eigh(np.eye(k), a, eigvals_only=True)
    return (time.perf_counter() - t) / 3 * (n / k) ** 3 * _GAIN_EIGH


def run(args) -> int:
    import sys

    from robolearn.mjcf import load_spec, spec_notes
    from robolearn.simulate import simulate

    check_output(args)
    config = simulation_config(args)
    spec = load_spec(args.model)
    for note in spec_notes(spec):  # the notes identify prints: dropped meshes, URDF
        sys.stderr.write(f"warning: {note}\n")
    n = sum(int(j.type) != 0 for j in spec.joints)  # free joints are stripped
    if n >= LARGE_MODEL_JOINTS:  # minutes of gain analysis with no other output: say so first
        sys.stderr.write(f"note: {n} joints: choosing stable default gains takes about "
                         f"{_gain_seconds(n):.0f} s here before the simulation starts\n")
        sys.stderr.flush()
    ds = simulate(args.model, config)
    return write_and_report(ds, args, args.model, model=args.model)
