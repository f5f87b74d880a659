"""Measure the numbers of ``docs/identify_real_arm.md`` on the shipped Kinova Gen3 logs.

``python -m tools.doc_real_arm`` writes ``docs/data/real_arm.json``, read by ``python -m
tools.gendocs`` through ``<!-- value: data real_arm PATH FMT -->`` markers:

- ``channels``: per torque channel of the shipped logs (``u_``: ``TorqueCur``, ``torque_``:
  ``Torque``, ``torquesm_``: ``TorqueSm``), the joints whose column is dead in each file;
- ``ols`` and ``physical``: ``robolearn identify --model menagerie/gen3 --data <the three
  identification logs> --format log --validate opti_traj_testing1.csv`` with ``--method ols``
  (the default) and ``physical``: the validation nMSE of the fit and of the model file's own
  parameters, their ratio, the chosen columns, and for ``physical`` the total mass, the
  distance to the file, the prior's weight and the verdict;

Deterministic (the fits have no random part beyond seed 0 of the base parameters).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "data" / "real_arm.json"
SCRIPT = "tools/doc_real_arm.py"
CHANNELS = {"u": "TorqueCur", "torque": "Torque", "torquesm": "TorqueSm"}


def channels() -> dict:
    """Dead joints of each channel in each shipped file, by the log reader's rule
    (:func:`robolearn.logs.dead_channels`: constant, or a spread below ``DEAD_RTOL`` of the
    largest joint's)."""
    from robolearn.data import KINOVA_GEN3_IDENTIFICATION, KINOVA_GEN3_VALIDATION, kinova_gen3_path
    from robolearn.logs import DEAD_RTOL

    out: dict = {}
    for prefix, name in CHANNELS.items():
        dead = {}
        for file in (*KINOVA_GEN3_IDENTIFICATION, KINOVA_GEN3_VALIDATION):
            path = kinova_gen3_path(file)
            header = path.read_text().split("\n", 1)[0].split(",")
            table = np.loadtxt(path, delimiter=",", skiprows=1)
            cols = [header.index(f"{prefix}_joint_{k}") for k in range(1, 8)]
            x = table[:, cols]
            spread = x.std(axis=0)
            dead[file] = [k + 1 for k in range(7)
                          if np.ptp(x[:, k]) == 0 or spread[k] < DEAD_RTOL * spread.max()]
        out[name] = {"dead_joints": dead,
                     "files_alive": sum(1 for joints in dead.values() if not joints)}
    return out


def fit(method: str) -> dict:
    """The documented command's numbers with ``--method method``."""
    from robolearn.data import KINOVA_GEN3_IDENTIFICATION, KINOVA_GEN3_VALIDATION, kinova_gen3_path
    from robolearn.identification.pipeline import identify

    res = identify("menagerie/gen3", [str(kinova_gen3_path(f)) for f in KINOVA_GEN3_IDENTIFICATION],
                   method, fmt="log", validate_on=[str(kinova_gen3_path(KINOVA_GEN3_VALIDATION))]).summary
    val = res["validation"]
    out = {"mean_nmse": val["mean_nmse"], "baseline_mean_nmse": val["baseline_mean_nmse"],
           "improvement": val["improvement"], "nmse": val["nmse"], "baseline_nmse": val["baseline_nmse"],
           "samples": val["samples"], "training_samples": res["training_samples"],
           "columns": res["columns"], "plausible": res["plausible"]}
    if "column_choice" in res:
        out["column_choice"] = res["column_choice"]
    if "physical" in res:
        ph = res["physical"]
        keys = ("total_mass", "file_total_mass", "distance_to_file", "plausible", "regularization", "rule",
                "links")
        out["physical"] = {k: ph[k] for k in keys}
        out["physical"]["verdict"] = "plausible" if ph["plausible"] else "not plausible"
    return out


def measure() -> dict:
    return {"script": SCRIPT, "channels": channels(), "ols": fit("ols"), "physical": fit("physical")}


def main() -> int:
    data = measure()
    OUT.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
