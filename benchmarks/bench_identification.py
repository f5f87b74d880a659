"""Stacking the joint-torque regressor against bare per-sample ``pinocchio.rnea``.

For 100k random Spinbot and pend2d states (20k with ``quick``), in the same run:

- ``TorqueRegressor.stacked`` with the default vectorised numpy backend;
- the same with ``backend="pinocchio"`` (one ``computeJointTorqueRegressor`` call per sample);
- the baseline: a Python loop of bare ``pinocchio.rnea`` calls (inverse dynamics only, no
  regressor), the per-sample floor of Pinocchio's Python API.

Target: stacking within 1.5x of the bare ``rnea`` loop.

Identification study on a real robot (the Franka Panda arm of MuJoCo Menagerie, 7 joints,
10 000 samples; 2 000 with ``quick``): ``robolearn.simulate`` plus an OLS fit with the
model's default columns (regressor, base parameters, least squares, plausibility SDP),
against the per-sample Pinocchio regressor cost (one ``computeJointTorqueRegressor`` call
per sample on the same states) - what stacking the regressor alone costs through
Pinocchio's Python API.

Excitation (issue 18; ``--only identification:excitation`` runs this part alone): the
CPU time of :func:`~robolearn.identification.excitation.optimize_excitation` with its
default settings on the UR5e, the iiwa 14 and the Panda arm (target < 60 s), and its
condition number against that of the default point-to-point references of
``robolearn simulate`` (target <= 0.2x); then, on the UR5e, OLS from 5000 samples
tracking the optimised trajectory with noise on q, dq, ddq and u
(:data:`UR5E_STUDY_NOISE`): the relative base-parameter error that ``identify --truth``
prints (target < 0.05), next to the same study on the default references.

Speed on a 7-joint arm (issue 27; ``--only identification:speed``): MuJoCo Menagerie's Kinova
Gen3, 20 000 exact samples (5 000 with ``quick``) with seeded torque noise, ratios in one
process: OLS against the floor (Pinocchio's regressor over all samples, one
``computeJointTorqueRegressor`` call each, plus one numpy ``lstsq``; target <= 1.5x), physical
(the SDP) and WLS against OLS (<= 3x, <= 2x), and ``--cv 5`` against five OLS fits on the
folds' training samples with the regressor built once (<= 1.5x).

Real logs (``--only identification:real_arm``): the documented command of
``docs/identify_real_arm.md`` on the shipped Kinova Gen3 logs, ``--method ols`` and
``physical``: the model file's validation mean nMSE over the fit's (target >= 2x).
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import pinocchio as pin

from benchmarks._timing import best_time, row
from robolearn.identification import TorqueRegressor, random_states


def _measure(model: str, n: int) -> list[dict]:
    reg = TorqueRegressor(model)
    slow = TorqueRegressor(model, backend="pinocchio")
    q, dq, ddq = random_states(reg.robot, n, 0)
    qp = q - reg.robot.q_offset
    pm, pd = reg.robot.pin_model, reg.robot.pin_model.createData()

    def rnea_loop():
        out = np.empty_like(q)
        for i in range(n):
            out[i] = pin.rnea(pm, pd, qp[i], dq[i], ddq[i])
        return out

    t_rnea = best_time(rnea_loop, 3)
    t_numpy = best_time(lambda: reg.stacked(q, dq, ddq), 3)
    t_pin = best_time(lambda: slow.stacked(q, dq, ddq), 2)
    case = f"{model}, {n} samples"
    return [
        row("regressor stacking (numpy backend)", case, n / t_numpy, "samples/s",
            "per-sample pinocchio.rnea loop", t_numpy / t_rnea, "<= 1.5x"),
        row("regressor stacking (pinocchio backend)", case, n / t_pin, "samples/s",
            "per-sample pinocchio.rnea loop", t_pin / t_rnea, ""),
        row("per-sample pinocchio.rnea", case, n / t_rnea, "samples/s", "", None, ""),
    ]


def _panda_study(n: int) -> list[dict]:
    from robolearn.identification import OLS
    from robolearn.simulate import SimulationConfig, simulate

    model = "menagerie/panda_nohand"
    reg = TorqueRegressor(model)
    ds = simulate(model, SimulationConfig(n, seed=0))
    OLS(model).fit(ds.X[:200], ds.u[:200])  # warm-up: cvxpy import, first compile

    def study():
        data = simulate(model, SimulationConfig(n, seed=0))
        return OLS(model).fit(data.X, data.u)

    def pinocchio_regressor():
        q = ds.q - reg.robot.q_offset
        pm, pd = reg.robot.pin_model, reg.robot.pin_model.createData()
        for i in range(n):
            pin.computeJointTorqueRegressor(pm, pd, q[i], ds.dq[i], ds.ddq[i])

    t_study = best_time(study, 2)
    t_pin = best_time(pinocchio_regressor, 2)
    case = f"Panda arm (menagerie/panda_nohand), {n} samples"
    return [
        row("simulate + identify (OLS, default columns)", case, t_study, "s",
            "per-sample pinocchio.computeJointTorqueRegressor loop", t_study / t_pin, ""),
        row("per-sample pinocchio.computeJointTorqueRegressor", case, t_pin, "s", "", None, ""),
    ]


#: The arms of the excitation rows: (model, label).
EXCITATION_ARMS = (
    ("menagerie/ur5e", "UR5e (6 DoF)"),
    ("menagerie/iiwa14", "iiwa 14 (7 DoF)"),
    ("menagerie/panda_nohand", "Panda arm (7 DoF)"),
)


def default_references(model: str, n: int, rate: float = 500.0, seed: int = 0):
    """The point-to-point references ``robolearn simulate`` tracks by default (q, dq, ddq)."""
    from robolearn.mjcf import compile_spec
    from robolearn.simulate import default_workspace, inverse_dynamics, point_to_point_reference
    from robolearn.simulate.rig import build_rig, steps_per_sample

    spec, declared = build_rig(model, rate=rate)
    m = compile_spec(spec)
    steps = steps_per_sample(m, rate)
    ws = default_workspace(m, declared["position"])
    q, dq, ddq = point_to_point_reference(
        n * steps, rate * steps, ws, np.random.default_rng(seed),
        max_velocity=np.abs(declared["velocity"]).min(axis=1),
        max_torque=np.abs(declared["torque"]).min(axis=1),
        torque=lambda q, dq, ddq: inverse_dynamics(m, q, dq, ddq))
    return q[::steps], dq[::steps], ddq[::steps]


#: Measurement noise of the UR5e study on the optimised trajectory (issue 18): the
#: identification study's q, dq and ddq noise (:data:`robolearn.identification.study.STUDY_NOISE`)
#: with 0.1 N m on the torques.
UR5E_STUDY_NOISE = {"q": 1e-4, "dq": 1e-3, "ddq": 0.05, "u": 0.1}


def _excitation(model: str, label: str, quick: bool) -> tuple[list[dict], object]:
    from robolearn.identification import base_parameters
    from robolearn.identification.excitation import condition_number, optimize_excitation

    reg = TorqueRegressor(model)
    c_ref = condition_number(reg, base_parameters(reg), *default_references(model, 5000))
    options = {"n_starts": 1, "max_iter": 5} if quick else {}
    # CPU time of this (single-threaded) process: what the wall time is on an idle machine,
    # and not inflated when the shared machine is loaded
    t0 = time.process_time()
    res = optimize_excitation(model, seed=0, **options)
    elapsed = time.process_time() - t0
    case = f"{label}, seed 0" + (", 1 start x 5 iterations" if quick else ", default settings")
    return [
        row("optimize_excitation (CPU time)", case, elapsed, "s", "", None, "< 60 s"),
        row("excitation condition number", case, res.condition_number, "",
            f"default point-to-point references, 5000 samples (cond {c_ref:.3g})",
            res.condition_number / c_ref, "<= 0.2x"),
    ], res


def _noisy_study(model: str, label: str, excitation, n: int) -> list[dict]:
    """OLS on ``n`` samples tracking the optimised trajectory, with noise on every channel:
    the relative base-parameter error against the model's own parameters (what
    ``identify --truth`` prints), next to the same study on the default references."""
    from robolearn.identification import OLS
    from robolearn.identification.excitation import track
    from robolearn.identification.truth import compare_to_truth
    from robolearn.simulate import Noise, SimulationConfig, simulate

    noise = Noise(**UR5E_STUDY_NOISE)
    ds = track(model, excitation.trajectory, n, seed=0, noise=noise)
    error = compare_to_truth(OLS(model).fit(ds.X, ds.u))["relative_base_error"]
    ref = simulate(model, SimulationConfig(n, seed=0, noise=noise))
    ref_error = compare_to_truth(OLS(model).fit(ref.X, ref.u))["relative_base_error"]
    levels = ", ".join(f"{k} {v:g}" for k, v in UR5E_STUDY_NOISE.items())
    return [row("noisy identification on the optimised excitation (base error)",
                f"{label}, {n} samples, noise std {levels}, OLS", error, "",
                f"the default point-to-point references, same noise (base error {ref_error:.3g})",
                error / ref_error, "< 0.05")]


def _speed(n: int) -> list[dict]:
    from robolearn.identification import OLS, WLS, PhysicalLS
    from robolearn.identification.cross_validation import contiguous_folds, cross_validate
    from robolearn.identification.truth import exact_dataset

    model = "menagerie/gen3"
    ds = exact_dataset(model, n, seed=0)
    U = ds.u + np.random.default_rng(1).normal(0.0, 0.1, ds.u.shape)
    reg = TorqueRegressor(model)
    q = ds.q - reg.robot.q_offset
    pm, pd = reg.robot.pin_model, reg.robot.pin_model.createData()
    OLS(model).fit(ds.X[:300], U[:300])  # warm-up: cvxpy import, first compile

    def floor():
        Y = np.empty((n, reg.n_joints, reg.n_parameters))
        for i in range(n):
            Y[i] = pin.computeJointTorqueRegressor(pm, pd, q[i], ds.dq[i], ds.ddq[i])
        return np.linalg.lstsq(Y.reshape(-1, reg.n_parameters), U.reshape(-1), rcond=None)

    def five_fits():
        Y = reg(ds.q, ds.dq, ds.ddq)  # built once
        for start, stop in contiguous_folds(n, 5):
            train = np.r_[0:start, stop:n]
            OLS(model, check_plausibility=False).fit(ds.X[train], U[train], regressor_rows=Y[train])

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t_floor = best_time(floor, 2)
        t_ols = best_time(lambda: OLS(model).fit(ds.X, U), 2)
        t_wls = best_time(lambda: WLS(model).fit(ds.X, U), 2)
        t_phys = best_time(lambda: PhysicalLS(model).fit(ds.X, U), 2)
        t_five = best_time(five_fits, 2)
        t_cv = best_time(lambda: cross_validate(OLS(model), ds.X, U, 5), 2)
    case = f"Kinova Gen3 (menagerie/gen3), {n} samples x 7 joints"
    floor_name = "Pinocchio regressor over all samples + one numpy lstsq"
    return [
        row("identify speed: OLS", case, t_ols, "s", floor_name, t_ols / t_floor, "<= 1.5x"),
        row("identify speed: physical (SDP)", case, t_phys, "s", "OLS, same samples", t_phys / t_ols,
            "<= 3x"),
        row("identify speed: WLS", case, t_wls, "s", "OLS, same samples", t_wls / t_ols, "<= 2x"),
        row("identify speed: --cv 5 (OLS)", case, t_cv, "s",
            "five OLS fits with the regressor built once", t_cv / t_five, "<= 1.5x"),
        row("identify speed: floor", case, t_floor, "s", "", None, ""),
    ]


def _real_arm() -> list[dict]:
    from robolearn.data import KINOVA_GEN3_IDENTIFICATION, KINOVA_GEN3_VALIDATION, kinova_gen3_path
    from robolearn.identification.pipeline import identify

    rows = []
    for method in ("ols", "physical"):
        res = identify("menagerie/gen3", [str(kinova_gen3_path(f)) for f in KINOVA_GEN3_IDENTIFICATION],
                       method, fmt="log", validate_on=[str(kinova_gen3_path(KINOVA_GEN3_VALIDATION))]).summary
        val = res["validation"]
        plausible = res.get("physical", {}).get("plausible", res["plausible"])
        rows.append(row("real Kinova Gen3 logs: validation mean nMSE", f"{method}, defaults "
                        f"(plausible: {'yes' if plausible else 'no'})", val["mean_nmse"], "",
                        f"the model file's parameters (mean nMSE {val['baseline_mean_nmse']:.3g}), "
                        "improvement = baseline / fit", val["baseline_mean_nmse"] / val["mean_nmse"],
                        ">= 2x"))
    return rows


#: Parts of :func:`run`, for ``python -m benchmarks --only identification:PART``.
PARTS = ("regressor", "panda_study", "excitation", "speed", "real_arm")


def run(quick: bool = False, parts=PARTS) -> list[dict]:
    n = 20_000 if quick else 100_000
    rows = []
    if "regressor" in parts:
        rows += _measure("spinbot", n) + _measure("pend2d", n)
    if "panda_study" in parts:
        rows += _panda_study(2_000 if quick else 10_000)
    if "excitation" in parts:
        arms = EXCITATION_ARMS[:1] if quick else EXCITATION_ARMS
        for model, label in arms:
            got, res = _excitation(model, label, quick)
            rows += got
            if model == "menagerie/ur5e" and not quick:
                rows += _noisy_study(model, label.split(" (")[0], res, 5000)
    if "speed" in parts:
        rows += _speed(5_000 if quick else 20_000)
    if "real_arm" in parts:
        rows += _real_arm()
    return rows
