"""Identification on real robot logs: the shipped Kinova Gen3 logs, several files stacked,
validation on another trajectory against the model file's own parameters, column choice by
validation and the periodic hold-out check (issue 27)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robolearn.data import KINOVA_GEN3_IDENTIFICATION, KINOVA_GEN3_VALIDATION, kinova_gen3_path
from robolearn.errors import ParameterError
from robolearn.identification.column_choice import choose_columns
from robolearn.identification.pipeline import identify
from robolearn.identification.robot import load_robot
from robolearn.identification.truth import exact_dataset
from robolearn.identification.validation import baseline_prediction, periodic_holdout, stack
from robolearn.logs import load_log
from tests._cli import run_main

MODEL = "menagerie/gen3"
TRAIN = [str(kinova_gen3_path(n)) for n in KINOVA_GEN3_IDENTIFICATION]
VALID = str(kinova_gen3_path(KINOVA_GEN3_VALIDATION))


def test_shipped_logs_are_trimmed_and_name_the_model_joints():
    robot = load_robot(MODEL)
    total = 0
    for path in [*TRAIN, VALID]:
        p = kinova_gen3_path(path.rsplit("/", 1)[-1])
        total += p.stat().st_size
        header = p.read_text().split("\n", 1)[0].split(",")
        assert header[0] == "t" and len(header) == 1 + 5 * 7
        assert {f"u_{j}" for j in robot.joint_names} <= set(header)
    assert total < 4e6  # a few MB
    assert (kinova_gen3_path(KINOVA_GEN3_VALIDATION).parent / "LICENSE").read_text().startswith("Creative")
    with pytest.raises(ParameterError, match="name"):
        kinova_gen3_path("other.csv")


def test_kinova_fit_beats_the_model_file_by_2x_on_the_validation_trajectory(capsys):
    """Done-when of issue 27: no flag beyond model, data, --format log and --validate."""
    code, out = run_main(["identify", "--model", MODEL, "--data", *TRAIN, "--format", "log",
                          "--validate", VALID, "--json"], capsys)
    assert code == 0, out.err
    res = json.loads(out.out)
    val = res["validation"]
    assert val["files"] == [VALID] and val["samples"] > 4000
    assert val["baseline_mean_nmse"] >= 2 * val["mean_nmse"]
    assert val["improvement"] == pytest.approx(val["baseline_mean_nmse"] / val["mean_nmse"])
    # friction columns chosen by leave-one-file-out validation, and said so
    assert res["column_choice"]["folds"] == "leave-one-file-out"
    assert res["column_choice"]["columns"]["viscous"] and res["column_choice"]["columns"]["coulomb"]
    assert any("columns chosen by leave-one-file-out" in w for w in res["warnings"])
    assert res["samples"] == sum(f["samples"] for f in res["data_metadata"]["files"])


def test_each_file_is_filtered_on_its_own_then_stacked():
    robot = load_robot(MODEL)
    parts = [load_log(p, robot.joint_names) for p in TRAIN[:2]]
    res = identify(MODEL, [parts[0], parts[1]], fmt="log", viscous=True, coulomb=True, offsets=False)
    both = stack(parts)
    assert res.summary["samples"] == both.n_samples == parts[0].n_samples + parts[1].n_samples
    np.testing.assert_array_equal(both.ddq[: parts[0].n_samples], parts[0].ddq)
    assert "column_choice" not in res.summary  # flags given: no choice


def test_baseline_row_is_the_model_files_parameters():
    """On exact simulated data the file's own parameters predict the torques: baseline nMSE ~ 0."""
    ds = exact_dataset("menagerie/iiwa14", 400, seed=3)
    res = identify("menagerie/iiwa14", ds, holdout=0.25, validate_on=[ds.subset(slice(0, 100)),
                                                                      ds.subset(slice(100, 200))])
    assert max(res.summary["heldout_baseline_nmse"].values()) < 1e-20
    val = res.summary["validation"]
    assert max(val["baseline_nmse"].values()) < 1e-20 and len(val["per_file"]) == 2
    np.testing.assert_allclose(res.baseline, res.evaluation.u, atol=1e-9)
    np.testing.assert_allclose(baseline_prediction(res.estimator.regressor_, ds.X), ds.u, atol=1e-9)
    assert "column_choice" not in res.summary  # simulated data keep the file's columns


def test_column_choice_finds_simulated_viscous_friction():
    ds = exact_dataset("menagerie/iiwa14", 600, seed=5)
    robot = load_robot("menagerie/iiwa14")
    u = ds.u + 0.8 * ds.dq  # viscous friction the file does not declare
    choice = choose_columns(robot, ds.X, u, [300, 300])
    assert choice["columns"]["viscous"] and choice["scores"]["viscous"] < 1e-12
    assert choice["scores"]["inertial only"] > 1e-4
    single = choose_columns(robot, ds.X, u, [600])
    assert single["folds"] == "contiguous thirds" and single["columns"]["viscous"]


def test_periodic_holdout_is_found_and_an_aperiodic_one_is_not():
    rate = 100.0
    t = np.arange(0, 20, 1 / rate)
    periodic = np.column_stack([np.sin(2 * np.pi * t / 4), np.cos(2 * np.pi * t / 4 + 0.3)])
    found = periodic_holdout(periodic, int(0.7 * t.size), rate)
    assert found is not None and found["period_s"] == pytest.approx(4, abs=0.02)
    assert found["mismatch"] < 0.01
    chirp = np.column_stack([np.sin(2 * np.pi * 0.01 * t**2), np.sin(0.3 * t)])
    assert periodic_holdout(chirp, int(0.7 * t.size), rate) is None


def test_periodic_holdout_warns_in_identify():
    ds = exact_dataset("menagerie/iiwa14", 400, seed=3)
    rep = stack([ds, ds, ds]).replace(rate=100.0)
    res = identify("menagerie/iiwa14", rep, holdout=0.3)
    assert any("repeats training states" in w and "hold out whole periods" in w for w in res.warnings)


def test_payload_takes_one_data_file(capsys):
    code, out = run_main(["identify", "--model", MODEL, "--data", *TRAIN[:2], "--format", "log",
                          "--payload", "bracelet_link"], capsys)
    assert code == 2 and "--data" in out.err and "one data file" in out.err
