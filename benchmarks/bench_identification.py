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
"""

from __future__ import annotations

import time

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
    from robolearn.simulate.rig import rig, steps_per_sample

    spec, declared = rig(model, rate=rate)
    m = compile_spec(spec)
    steps = steps_per_sample(m, rate)
    ws = default_workspace(m, declared["position"])
    q, dq, ddq = point_to_point_reference(
        n * steps, rate * steps, ws, np.random.default_rng(seed),
        max_velocity=np.abs(declared["velocity"]).min(axis=1),
        max_torque=np.abs(declared["torque"]).min(axis=1),
        torque=lambda q, dq, ddq: inverse_dynamics(m, q, dq, ddq))
    return q[::steps], dq[::steps], ddq[::steps]


def _excitation(model: str, label: str, quick: bool) -> list[dict]:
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
    ]


def run(quick: bool = False) -> list[dict]:
    n = 20_000 if quick else 100_000
    arms = EXCITATION_ARMS[:1] if quick else EXCITATION_ARMS
    excitation = [r for model, label in arms for r in _excitation(model, label, quick)]
    return (_measure("spinbot", n) + _measure("pend2d", n) + _panda_study(2_000 if quick else 10_000)
            + excitation)
