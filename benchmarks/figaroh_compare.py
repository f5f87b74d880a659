"""robolearn and FIGAROH side by side on the same URDF robots and the same simulated data.

For each robot (URDFs of the optional ``example-robot-data`` package) both tools build the
joint-torque regressor with viscous and Coulomb friction columns (FIGAROH's
``has_friction``), reduce it to base parameters and fit them by ordinary least squares, on the
same data: :func:`robolearn.identification.truth.exact_dataset` (MuJoCo's ``mj_inverse`` at
random in-range states, constraints off), noise-free and with Gaussian torque noise.

Reported per robot and tool: the number of base parameters, the relative error of the
recovered base parameters against the URDF's own (each tool's base parameters projected from
the URDF's standard parameters with its own regressor), the relative torque error on fresh
noise-free states, and the wall time of the whole identification (regressor, base
parameters, least squares) after one untimed warm-up run of each (imports, first calls), on
a shared machine: one run each, so the times are indicative. FIGAROH's pipeline is the one
of its identification examples:
``build_regressor_basic``, ``get_index_eliminate``, ``build_regressor_reduced``,
``get_baseParams``, then ``numpy.linalg.lstsq``.

Usage (needs ``pip install 'robolearn[robots,figaroh]'``)::

    python -m benchmarks.figaroh_compare            # writes benchmarks/figaroh_results.json
    python -m benchmarks.figaroh_compare --quick    # a smoke run, printed only

``render_table(results)`` is the table ``docs/urdf.md`` quotes; ``tests/test_docs.py``-style
checks in ``tests/identification/test_figaroh.py`` keep the page equal to the results file.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "figaroh_results.json"
ROBOTS = ("erd:ur5", "erd:panda")
SAMPLES, TEST_SAMPLES, NOISE_U, SEED = 2000, 500, 0.5, 0


def _robolearn(name: str, X, U, X_test, U_test) -> dict:
    from robolearn.identification import OLS
    from robolearn.identification.metrics import relative_error
    from robolearn.identification.truth import compare_to_truth

    start = time.perf_counter()
    est = OLS(name, armature=False, viscous=True, coulomb=True).fit(X, U)
    seconds = time.perf_counter() - start
    return {"base_parameters": int(est.base_.n_base), "seconds": seconds,
            "relative_base_error": compare_to_truth(est)["relative_base_error"],
            "heldout_torque_error": relative_error(est.predict(X_test), U_test)}


def _figaroh(name: str, ds, ds_test, U) -> dict:
    from figaroh.identification.parameter import (
        add_standard_additional_parameters,
        get_standard_parameters,
    )
    from figaroh.tools.qrdecomposition import get_baseParams
    from figaroh.tools.regressor import build_regressor_basic, build_regressor_reduced, get_index_eliminate
    from figaroh.tools.robot import Robot

    from robolearn.identification.metrics import relative_error
    from robolearn.identification.robot import load_robot
    from robolearn.mjcf import resolve_model_path
    from robolearn.urdf import erd_root

    robot = Robot(str(resolve_model_path(name)), package_dirs=str(erd_root().parent))
    nv = robot.model.nv
    cfg = {"has_friction": True, "has_actuator_inertia": False, "has_joint_offset": False,
           "is_joint_torques": True, "is_external_wrench": False, "act_idxv": list(range(nv)),
           "fv": list(load_robot(name).mj_model.dof_damping), "fs": [0.0] * nv}
    start = time.perf_counter()
    W = build_regressor_basic(robot, ds.q, ds.dq, ds.ddq, cfg)
    params_std = {**get_standard_parameters(robot.model, cfg),
                  **add_standard_additional_parameters(robot.model, cfg)}
    idx_e, params_r = get_index_eliminate(W, params_std, tol_e=1e-6)
    W_e = build_regressor_reduced(W, idx_e)
    W_b, params_base, idx_base = get_baseParams(W_e, params_r, params_std)
    phi_b = np.linalg.lstsq(W_b, U.T.ravel(), rcond=None)[0]  # FIGAROH stacks rows joint by joint
    seconds = time.perf_counter() - start
    # the URDF's standard parameters (friction: MuJoCo's damping, no Coulomb) in FIGAROH's base
    phi_r = np.array([params_std[p] for p in params_r])
    truth = np.linalg.lstsq(W_b, W_e @ phi_r, rcond=None)[0]
    W_test = build_regressor_reduced(build_regressor_basic(robot, ds_test.q, ds_test.dq, ds_test.ddq, cfg),
                                     idx_e)[:, list(idx_base)]
    u_hat = (W_test @ phi_b).reshape(nv, -1).T
    return {"base_parameters": len(params_base), "seconds": seconds,
            "relative_base_error": relative_error(phi_b, truth),
            "heldout_torque_error": relative_error(u_hat, ds_test.u)}


def compare(robots=ROBOTS, *, samples: int = SAMPLES, noise: float = NOISE_U, seed: int = SEED,
            warm_up: bool = True) -> dict:
    """Both tools on each robot, noise-free and with torque noise of std ``noise`` (N m);
    ``warm_up=False`` skips the untimed first run (for tests that do not read the times)."""
    from figaroh import __version__ as figaroh_version

    from benchmarks.__main__ import machine
    from robolearn.identification.robot import load_robot
    from robolearn.identification.truth import exact_dataset

    rows = []
    for name in robots:
        robot = load_robot(name)
        ds = exact_dataset(name, samples, seed=seed)
        ds_test = exact_dataset(name, TEST_SAMPLES, seed=seed + 1)
        if warm_up:  # imports and first calls, untimed
            warm = exact_dataset(name, 50, seed=seed + 3)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                _robolearn(name, warm.X, warm.u, warm.X, warm.u)
                _figaroh(name, warm, warm, warm.u)
        noisy = ds.u + np.random.default_rng(seed + 2).normal(0.0, noise, ds.u.shape)
        for label, U in (("noise-free", ds.u), (f"torque noise {noise:g} N m", noisy)):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ours = _robolearn(name, ds.X, U, ds_test.X, ds_test.u)
                theirs = _figaroh(name, ds, ds_test, U)
            rows.append({"robot": name, "joints": robot.n_joints, "data": label,
                         "robolearn": ours, "figaroh": theirs})
    return {"samples": samples, "test_samples": TEST_SAMPLES, "seed": seed, "noise_u": noise,
            "figaroh_version": figaroh_version, "machine": machine(), "rows": rows}


def _fmt(x: float) -> str:
    return f"{x:.1e}"


def render_table(results: dict) -> str:
    """The markdown table of a results dict (what ``docs/urdf.md`` shows)."""
    lines = ["| robot | joints | data | base parameters (robolearn / FIGAROH) | base-parameter error "
             "(robolearn / FIGAROH) | held-out torque error (robolearn / FIGAROH) | time, s "
             "(robolearn / FIGAROH) |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in results["rows"]:
        a, b = r["robolearn"], r["figaroh"]
        lines.append(f"| `{r['robot']}` | {r['joints']} | {r['data']} | {a['base_parameters']} / "
                     f"{b['base_parameters']} | {_fmt(a['relative_base_error'])} / "
                     f"{_fmt(b['relative_base_error'])} | {_fmt(a['heldout_torque_error'])} / "
                     f"{_fmt(b['heldout_torque_error'])} | {a['seconds']:.2f} / {b['seconds']:.2f} |")
    m = results["machine"]
    lines.append("")
    lines.append(f"{results['samples']} samples ({results['test_samples']} fresh ones for the held-out "
                 f"error), FIGAROH {results['figaroh_version']}, measured on {m['cpu']} "
                 f"({m['cores']} cores).")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="300 samples on the UR5, printed only")
    args = parser.parse_args(argv)
    if args.quick:
        print(render_table(compare(("erd:ur5",), samples=300)))
        return 0
    results = compare()
    from robolearn.io import write_json

    write_json(RESULTS, json.loads(json.dumps(results)))
    print(render_table(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
