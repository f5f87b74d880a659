"""``robolearn identify``: rigid-body identification of any MJCF chain from torque data."""

from __future__ import annotations

import warnings

import numpy as np

from robolearn.cli import add_common, examples, subparser
from robolearn.errors import ModelError
from robolearn.io import dumps

METHODS = ("ols", "wls", "physical", "hybrid")


def register(subparsers) -> None:
    p = subparser(
        subparsers,
        "identify",
        help="identify inertial and friction parameters from torque data",
        epilog=examples(
            "robolearn identify --model spinbot --data robolearn/data/spinbotdata.txt --json",
            "robolearn identify --model pend2d --data d.npz --method physical --viscous --coulomb",
            "robolearn identify --model arm.xml --data d.csv --method hybrid",
        ),
    )
    p.add_argument("--model", required=True, help="spinbot, pend2d or a path to an MJCF file")
    p.add_argument("--data", required=True, help="torque data set (course .txt, .csv or .npz)")
    p.add_argument("--format", choices=("course", "csv", "npz"), default=None)
    p.add_argument("--method", choices=METHODS, default="ols")
    p.add_argument("--armature", action="store_true", help="identify rotor inertia per joint")
    p.add_argument("--viscous", action="store_true", help="identify viscous friction per joint")
    p.add_argument("--coulomb", action="store_true", help="identify Coulomb friction per joint")
    p.add_argument("--solver", choices=("CLARABEL", "SCS"), default="CLARABEL",
                   help="cvxpy solver of --method physical")
    p.add_argument("--seed", type=int, default=0)
    add_common(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from robolearn.dataset import load_dataset
    from robolearn.identification import ESTIMATORS, IdentifiabilityWarning, load_robot

    robot = load_robot(args.model)
    ds = load_dataset(args.data, args.format)
    if ds.n_joints != robot.n_joints:
        raise ModelError(
            f"{args.data}: {ds.n_joints} joints in the data but the model {args.model} has "
            f"{robot.n_joints} ({', '.join(robot.joint_names)})"
        )
    flags = {"armature": args.armature, "viscous": args.viscous, "coulomb": args.coulomb}
    kwargs = dict(flags, seed=args.seed)
    if args.method == "physical":
        kwargs["solver"] = args.solver
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IdentifiabilityWarning)
        est = ESTIMATORS[args.method](robot, **kwargs).fit(ds.X, ds.u)
    notes = [str(w.message) for w in caught if issubclass(w.category, IdentifiabilityWarning)]
    rbd = est.rbd_ if args.method == "hybrid" else est
    nmse = est.nmse_
    out = {
        "model": str(args.model),
        "data": str(args.data),
        "method": args.method,
        "samples": ds.n_samples,
        "parameters": rbd.parameter_dict(),
        "std_errors": rbd.std_error_dict(),
        "base_parameters": rbd.base_parameter_dict(),
        "unidentifiable": list(rbd.base_.unidentifiable),
        "unidentified_by_data": list(rbd.unidentified_),
        "nmse": dict(zip(robot.joint_names, np.asarray(nmse).tolist(), strict=True)),
        "condition_number": rbd.condition_number_,
        "plausible": bool(rbd.plausible_),
        "warnings": notes,
    }
    for note in notes:
        import sys

        sys.stderr.write(f"warning: {note}\n")
    if args.json:
        print(dumps(out))
        return 0
    print(f"{args.method} identification of {args.model} from {ds.n_samples} samples")
    width = max(len(k) for k in out["base_parameters"])
    for name, value in out["base_parameters"].items():
        print(f"  {name:<{width}}  {value: .6g}  +- {out['std_errors'][name]:.3g}")
    print("  nMSE: " + ", ".join(f"{k} {v:.3g}" for k, v in out["nmse"].items()))
    print(f"  condition number {out['condition_number']:.4g}, plausible: {out['plausible']}")
    return 0
