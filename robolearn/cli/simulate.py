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


def run(args) -> int:
    from robolearn.simulate import simulate

    check_output(args)
    ds = simulate(args.model, simulation_config(args))
    return write_and_report(ds, args, args.model, model=args.model)
