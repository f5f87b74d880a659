"""Spinbot data-set generation against bare stepping of the same model.

Generation (:func:`robolearn.spinbot.simulate_spinbot`) includes the reference
trajectory, the rollout, the second batched pass that recovers qacc for RK4,
and building the data set. Baselines, same model and step count, same run:
a Python loop of ``mj_step`` (what "stepping the model" costs from Python) and a
bare ``mujoco.rollout`` with the same controls (the native floor).
"""

from __future__ import annotations

import mujoco
import mujoco.rollout
import numpy as np

from benchmarks._timing import best_time, row
from robolearn.mjcf import compile_spec
from robolearn.simulate import SimulationConfig, point_to_point_reference, set_gains, tracking_spec
from robolearn.spinbot import simulate_spinbot, spinbot_spec
from robolearn.spinbot.model import WORKSPACE


def _measure(n: int, integrator: str) -> list[dict]:
    model = compile_spec(tracking_spec(spinbot_spec(), integrator=integrator))
    set_gains(model, np.full(3, 400.0), np.full(3, 40.0))
    q_ref, dq_ref, _ = point_to_point_reference(n, 500.0, WORKSPACE, np.random.default_rng(0))
    ctrl = np.concatenate([q_ref, dq_ref], axis=1)
    data = mujoco.MjData(model)

    def loop():
        mujoco.mj_resetData(model, data)
        data.qpos[:] = q_ref[0]
        for k in range(n):
            data.ctrl[:] = ctrl[k]
            mujoco.mj_step(model, data)

    x0 = np.zeros(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    data.qpos[:] = q_ref[0]
    mujoco.mj_getState(model, data, x0, mujoco.mjtState.mjSTATE_FULLPHYSICS)

    def bare_rollout():
        mujoco.rollout.rollout(model, data, x0[None], ctrl[None])

    t_loop = best_time(loop, 2)
    t_roll = best_time(bare_rollout, 3)
    t_gen = best_time(lambda: simulate_spinbot(SimulationConfig(n, seed=0, integrator=integrator)), 3)
    case = f"{n} samples, {integrator}"
    return [
        row("spinbot generation", case, n / t_gen, "samples/s", "mj_step loop",
            t_gen / t_loop, "<= 2x bare stepping"),
        row("spinbot generation", case, n / t_gen, "samples/s", "bare mujoco.rollout",
            t_gen / t_roll, ""),
        row("spinbot bare stepping", case, n / t_loop, "steps/s", "", None, ""),
    ]


def run(quick: bool = False) -> list[dict]:
    n = 20_000 if quick else 100_000
    return _measure(n, "RK4") + _measure(n, "Euler")


if __name__ == "__main__":
    from benchmarks.__main__ import format_table

    print(format_table(run()))
