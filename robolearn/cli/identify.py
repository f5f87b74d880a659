"""``robolearn identify``: rigid-body identification of any MJCF chain from torque data."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

from robolearn.cli import add_common, examples, subparser
from robolearn.errors import ModelError, ParameterError
from robolearn.io import dumps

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
    p.add_argument("--model", required=True,
                   help="spinbot, pend2d, menagerie/<robot> (panda, panda_nohand, ur5e, iiwa14) "
                        "or a path to an MJCF file")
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
                        "GP subsets of --method hybrid); an integer >= 0")
    p.add_argument("--holdout", type=float, default=0.0,
                   help="fraction of samples (the last ones) held out to report held-out nMSE; "
                        "0 (default) fits on all")
    p.add_argument("--truth", action="store_true",
                   help="compare with the MJCF's own parameters: relative base-parameter error "
                        "and per-joint held-out nMSE (for simulated data)")
    p.add_argument("--plot", type=Path, default=None, metavar="DIR",
                   help="write measured vs predicted forces (identify_torques.png/.pdf) to DIR")
    add_common(p)
    p.set_defaults(func=run)


def _check_out_dir(path: Path | None) -> None:
    if path is None:
        return
    if str(path) == "":
        raise ParameterError("--plot", "empty directory name")
    if path.exists() and not path.is_dir():
        raise ParameterError("--plot", f"{path} exists and is not a directory")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ParameterError("--plot", f"{path}: {parent} is not a directory")
            break


def _is_spinbot(robot) -> bool:
    return robot.n_joints == 3 and tuple(robot.joint_types) == ("slide", "hinge", "slide")


def _apply_metadata(robot, ds):
    """What a simulated data set's metadata says the fit must account for.

    Returns ``(data set to fit, added friction per kind, notes)``: a recorded constraint
    force channel is added back to ``u`` (``u + constraint_force`` is what the rigid-body
    model explains); friction added by the simulator on top of the file's (``viscous_added``,
    ``coulomb_added``) switches its columns on; constraint-contaminated data are noted.
    """
    from robolearn.dataset import TorqueDataset

    meta = dict(getattr(ds, "metadata", None) or {})
    notes, added = [], {}
    for key, flag in (("viscous_added", "viscous"), ("coulomb_added", "coulomb")):
        vals = np.asarray(meta.get(key, []), dtype=float).ravel()
        if vals.size == robot.n_joints and np.all(np.isfinite(vals)) and np.any(vals != 0):
            added[flag] = vals
    fc = getattr(ds, "constraint_force", None)
    if fc is not None:
        fc = np.asarray(fc, dtype=float)
        active = int(np.any(fc != 0, axis=1).sum())
        notes.append(f"{active} of {ds.n_samples} samples carry a recorded constraint force "
                     "(contact, joint limit or equality); fitting u + constraint_force")
        ds = TorqueDataset(ds.q, ds.dq, ds.ddq, ds.u + fc, ds.rate, ds.joint_names, ds.units)
    elif meta.get("constraint_contaminated"):
        notes.append("the data set's metadata flags constraint-contaminated samples without a "
                     "constraint force channel: their torques are not explained by the model")
    return ds, added, notes


def identify(model, data, *, fmt=None, method="ols", armature=None, viscous=None, coulomb=None,
             solver="CLARABEL", seed=0, holdout=0.0, truth=False) -> tuple[dict, object, object]:
    """The whole ``identify`` pipeline: returns ``(result dict, estimator, evaluation data)``.

    ``robolearn spinbot identify`` runs it with ``model="spinbot", method="sheet"``.
    """
    from robolearn.dataset import load_dataset
    from robolearn.identification import ESTIMATORS, IdentifiabilityWarning, load_robot
    from robolearn.identification.metrics import nmse
    from robolearn.identification.sheet import SheetLS
    from robolearn.identification.truth import (
        check_dataset,
        compare_to_truth,
        fit_warnings,
        range_warnings,
    )

    if method not in METHODS:
        raise ParameterError("--method", f"unknown {method!r} (choose from {', '.join(METHODS)})")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError("--seed", f"must be an integer >= 0, got {seed!r}")
    if not (np.isfinite(holdout) and 0 <= holdout < 1):
        raise ParameterError("--holdout", f"must be a fraction in [0, 1), got {holdout}")
    robot = load_robot(model)
    if method == "sheet" and not _is_spinbot(robot):
        raise ModelError(f"--method sheet: the sheet's features are the Spinbot's (slide, hinge, "
                         f"slide); {model} has {', '.join(robot.joint_types)}")
    if method in ("sheet",) and truth:
        raise ParameterError("--truth", "needs a rigid-body method (ols, wls, physical, hybrid)")
    # the sheet's 12-channel layout is checked by the loader (it names the file and the count);
    # any other model by check_dataset, which names the model's joints
    ds = load_dataset(data, fmt, n_joints=3 if method == "sheet" else None)
    check_dataset(robot, ds, source=str(data), model=str(model))
    notes = range_warnings(robot, ds.q)
    meta = {str(k): v for k, v in dict(getattr(ds, "metadata", None) or {}).items()}
    ds, added, more = _apply_metadata(robot, ds)
    notes += more
    if "viscous" in added and viscous is None:
        viscous = True  # friction simulated on top of the file's: its columns are needed
    if "coulomb" in added and coulomb is None:
        coulomb = True
    train, test = ds, None
    if holdout > 0:
        split = round(ds.n_samples * (1 - holdout))
        if split < 2 or split >= ds.n_samples:
            raise ParameterError("--holdout", f"leaves no training or held-out samples of {ds.n_samples}")
        train, test = ds.subset(slice(0, split)), ds.subset(slice(split, None))
    if method == "sheet":
        est = SheetLS()
    else:
        kwargs = {"armature": armature, "viscous": viscous, "coulomb": coulomb, "seed": seed}
        if method == "physical":
            kwargs["solver"] = solver
        est = ESTIMATORS[method](robot, **kwargs)
    with warnings.catch_warnings(record=True) as caught, np.errstate(all="ignore"):
        warnings.simplefilter("always", IdentifiabilityWarning)
        est.fit(train.X, train.u)
    notes += [str(w.message) for w in caught if issubclass(w.category, IdentifiabilityWarning)]
    rbd = getattr(est, "rbd_", est)
    out = {
        "model": str(model),
        "data": str(data),
        "method": method,
        "samples": ds.n_samples,
        "training_samples": train.n_samples,
        "parameters": rbd.parameter_dict(),
        "std_errors": rbd.std_error_dict(),
        "base_parameters": rbd.base_parameter_dict(),
        "nmse": dict(zip(robot.joint_names, np.asarray(est.nmse_).tolist(), strict=True)),
        "condition_number": rbd.condition_number_,
        "plausible": bool(rbd.plausible_),
        "violations": list(rbd.violations_),
    }
    if method != "sheet":
        out["regressor_columns"] = {"armature": rbd.regressor_.armature,
                                    "viscous": rbd.regressor_.viscous,
                                    "coulomb": rbd.regressor_.coulomb}
        out["unidentifiable"] = list(rbd.base_.unidentifiable)
        out["unidentified_by_data"] = list(rbd.unidentified_)
    else:
        out["sheet"] = est.to_dict()
    evaluation = test if test is not None else train
    u_hat = est.predict(evaluation.X)
    if test is not None:
        held = nmse(test.u, u_hat)
        out["heldout_nmse"] = dict(zip(robot.joint_names, held.tolist(), strict=True))
        notes += fit_warnings(robot.joint_names, held, what="held-out nMSE")
    else:
        notes += fit_warnings(robot.joint_names, np.asarray(est.nmse_), what="training nMSE")
    if truth:
        pi = None
        if added:  # the simulated model: the file's parameters plus the recorded friction
            reg = rbd.regressor_
            pi = reg.true_parameters()
            for flag, prefix in (("viscous", "Fv"), ("coulomb", "Fc")):
                if flag in added and f"{prefix}_{robot.joint_names[0]}" in reg.names:
                    for j, name in enumerate(robot.joint_names):
                        pi[reg.names.index(f"{prefix}_{name}")] += added[flag][j]
        cmp = compare_to_truth(est, None if test is None else test.X, None if test is None else test.u,
                               true_parameters=pi)
        out["truth"] = cmp
    if meta:
        out["data_metadata"] = meta
    out["warnings"] = notes
    return out, est, (evaluation, u_hat, robot)


def run(args) -> int:
    _check_out_dir(args.plot)
    out, _est, (evaluation, u_hat, robot) = identify(
        args.model, args.data, fmt=args.format, method=args.method, armature=args.armature,
        viscous=args.viscous, coulomb=args.coulomb, solver=args.solver, seed=args.seed,
        holdout=args.holdout, truth=args.truth,
    )
    if args.plot is not None:
        from robolearn.identification.plots import save_figure, torque_figure

        which = "held-out" if "heldout_nmse" in out else "training"
        fig = torque_figure(evaluation.u, u_hat, robot.joint_names, robot.joint_types,
                            rate=evaluation.rate,
                            title=f"{args.method} on {Path(str(args.model)).name}: {which} data")
        out["figures"] = [str(p) for p in save_figure(fig, args.plot, "identify_torques")]
    for note in out["warnings"]:
        sys.stderr.write(f"warning: {note}\n")
    if args.json:
        print(dumps(out))
        return 0
    print(f"{args.method} identification of {args.model} from {out['training_samples']} samples")
    width = max(len(k) for k in out["base_parameters"])
    for name, value in out["base_parameters"].items():
        print(f"  {name:<{width}}  {value: .6g}  +- {out['std_errors'].get(name, float('nan')):.3g}")
    print("  nMSE: " + ", ".join(f"{k} {v:.3g}" for k, v in out["nmse"].items()))
    if "heldout_nmse" in out:
        print("  held-out nMSE: " + ", ".join(f"{k} {v:.3g}" for k, v in out["heldout_nmse"].items()))
    if "truth" in out:
        t = out["truth"]
        line = f"  relative base-parameter error vs the MJCF: {t['relative_base_error']:.3g}"
        if "heldout_relative_error" in t:
            line += f", held-out torque error {t['heldout_relative_error']:.3g}"
        print(line)
    print(f"  condition number {out['condition_number']:.4g}, plausible: {out['plausible']}")
    for reason in out["violations"]:
        print(f"    - {reason}")
    for path in out.get("figures", []):
        print(f"  wrote {path}")
    return 0
