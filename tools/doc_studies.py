"""Measure the identification numbers the docs state that no reproduce run makes.

``python -m tools.doc_studies`` writes ``docs/data/identification_studies.json``, which
``python -m tools.gendocs`` reads through ``<!-- value: data identification_studies PATH FMT -->``
markers (``docs/identification_studies.md``, ``docs/identification.md``). Each study is the
set-up of the test that bounds it, with the same seeds, so the page states what that
test measures:

- ``payload``: ``tests/identification/test_payload.py::test_payload_with_noise_within_the_stated_error``
  (a 1.3 kg payload on the UR5e's ``wrist_3_link``, 2000 exact samples, torque noise 1 N m);
- ``log``: ``tests/identification/test_logs.py`` (the 3R URDF arm of ``tests/identification/arms.py``,
  a 0.2 Hz Fourier trajectory at 500 Hz with jittered timestamps and noise): the
  ``joint_states`` log with velocities (at 10 Hz and at the default cutoff, from the
  excitation's spectrum) and the plain layout with positions and torques only;
- ``pend2d_condition``: the condition number of the pend2d base regressor on the optimised
  excitation (as designed, seed 0, default limits) and on random point-to-point data at the
  study's sample counts (:func:`robolearn.identification.study.sample_size_study`'s
  first repeat: seed 1, 500 Hz, the study's noise).

Deterministic (seeded; the numbers change only with the code or the libraries).
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "data" / "identification_studies.json"
SCRIPT = "tools/doc_studies.py"


def payload() -> dict:
    """Relative parameter error and mass error of the noisy UR5e payload fit."""
    from robolearn.identification.metrics import relative_error
    from robolearn.identification.payload import identify_payload
    from robolearn.identification.truth import exact_dataset
    from tests.identification.test_payload import ARM, BODY, _with_payload

    spec, truth = _with_payload()
    ds = exact_dataset(spec, 2000, seed=0)
    U = ds.u + np.random.default_rng(3).normal(0.0, 1.0, ds.u.shape)
    fit = identify_payload(ARM, BODY, ds.X, U)
    return {"samples": 2000, "torque_noise": 1.0, "mass": 1.3,
            "relative_error": float(relative_error(fit.parameters, truth)),
            "mass_error": float(abs(fit.mass - 1.3))}


def log() -> dict:
    """Base-parameter and fresh-state torque errors from the two simulated logs."""
    from robolearn.logs import load_log, log_text
    from tests.identification.arms import arm_urdf
    from tests.identification.test_logs import _identify, _run

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        arm = Path(tmp) / "arm3.urdf"
        arm.write_text(arm_urdf())
        robot, t, _, rec = _run(arm, jitter=0.25, noise=True, seed=1)
        path = Path(tmp) / "js.csv"
        path.write_text(log_text(rec, times=t, channels=("q", "dq", "u")))
        base, torque = _identify(arm, load_log(path, robot.joint_names, cutoff=10.0))
        out["joint_states"] = {"base_error": float(base), "torque_error": float(torque)}
        default = load_log(path, robot.joint_names)  # the cutoff from the excitation's spectrum
        base, torque = _identify(arm, default)
        out["joint_states_default"] = {"base_error": float(base), "torque_error": float(torque),
                                       "cutoff_hz": float(default.metadata["log"]["filter"]["cutoff_hz"])}
        robot, t, _, rec = _run(arm, jitter=0.25, noise=True, seed=2)
        path = Path(tmp) / "plain.csv"
        path.write_text(log_text(rec, layout="plain", times=t, channels=("q", "u")))
        base, torque = _identify(arm, load_log(path, robot.joint_names, cutoff=10.0))
        out["plain"] = {"base_error": float(base), "torque_error": float(torque)}
    out["cutoff_hz"] = 10.0
    return out


def pend2d_condition() -> dict:
    """Condition numbers of pend2d's base regressor: designed excitation and random data."""
    import warnings

    from robolearn.identification.base import IdentifiabilityWarning
    from robolearn.identification.excitation import optimize_excitation
    from robolearn.identification.least_squares import OLS
    from robolearn.identification.regressor import TorqueRegressor
    from robolearn.identification.study import STUDY_NOISE
    from robolearn.simulate import SimulationConfig, simulate

    counts = [250, 500, 1000, 2000, 5000]
    excitation = optimize_excitation(TorqueRegressor("pend2d"), seed=0)
    data = simulate("pend2d", SimulationConfig(max(counts), rate=500.0, seed=1, noise=STUDY_NOISE))
    random = []
    for n in counts:
        part = data.subset(slice(0, n))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdentifiabilityWarning)
            fit = OLS("pend2d", check_plausibility=False).fit(part.X, part.u)
        random.append(float(fit.condition_number_))
    return {"excitation": float(excitation.condition_number), "sample_counts": counts,
            "random": random}


def measure() -> dict:
    return {"script": SCRIPT, "payload": payload(), "log": log(), "pend2d_condition": pend2d_condition()}


def main() -> int:
    data = measure()
    OUT.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
