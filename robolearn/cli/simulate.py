"""``robolearn simulate``: torque data for any MJCF chain (PD tracking in MuJoCo)."""

from __future__ import annotations

from robolearn.cli import add_common, examples, subparser
from robolearn.io import dumps


def register(subparsers) -> None:
    p = subparser(
        subparsers,
        "simulate",
        help="simulate a torque data set for a shipped model or an MJCF file",
        epilog=examples(
            "robolearn simulate --model spinbot --samples 2000 --seed 1 --out d.txt",
            "robolearn simulate --model pend2d --samples 5000 --viscous 0.2 --coulomb 0.3 "
            "--noise-u 0.05 --out d.npz",
        ),
    )
    p.add_argument("--model", required=True, help="spinbot, pend2d or a path to an MJCF file")
    p.add_argument("--samples", type=int, required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--rate", type=float, default=500.0, help="sample rate in Hz")
    p.add_argument("--out", required=True, help="output file")
    p.add_argument("--format", choices=("course", "csv", "npz"), default=None,
                   help="default: from the suffix of --out")
    p.add_argument("--viscous", type=float, default=0.0, help="joint damping (all joints)")
    p.add_argument("--coulomb", type=float, default=0.0, help="joint friction loss (all joints)")
    for group in ("q", "dq", "ddq", "u"):
        p.add_argument(f"--noise-{group}", type=float, default=0.0,
                       help=f"std of additive noise on {group}")
    p.add_argument("--estimate-derivatives", action="store_true",
                   help="dq, ddq from Savitzky-Golay filtering of q")
    add_common(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from robolearn.dataset import save_dataset
    from robolearn.simulate import Noise, simulate

    noise = Noise(q=args.noise_q, dq=args.noise_dq, ddq=args.noise_ddq, u=args.noise_u)
    ds = simulate(
        args.model, args.samples, rate=args.rate, seed=args.seed, noise=noise,
        viscous=args.viscous, coulomb=args.coulomb,
        estimate_derivatives=args.estimate_derivatives,
    )
    path = save_dataset(ds, args.out, args.format)
    info = {"out": str(path), "samples": ds.n_samples, "joints": list(ds.joint_names),
            "rate": ds.rate}
    print(dumps(info) if args.json else f"wrote {ds.n_samples} samples of {args.model} to {path}")
    return 0
