"""Identification on real robot logs: the shipped Kinova Gen3 logs, several files stacked,
validation on another trajectory against the model file's own parameters, column choice by
validation and the periodic hold-out check (issue 27)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robolearn.data import KINOVA_GEN3_IDENTIFICATION, KINOVA_GEN3_VALIDATION, kinova_gen3_path
from robolearn.errors import ParameterError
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
    assert val["files"] == [VALID] and val["samples"] > 3000
    assert val["baseline_mean_nmse"] >= 2 * val["mean_nmse"]
    assert val["improvement"] == pytest.approx(val["baseline_mean_nmse"] / val["mean_nmse"])
    # friction columns chosen by validation (column_choice.py), and said so
    assert res["column_choice"]["columns"] != "none"  # a real arm has friction the file lacks
    assert "columns chosen by validation" in res["column_choice"]["reason"]
    assert "note: columns chosen" in out.err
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


def test_file_prior_keeps_exact_data_at_the_file_and_states_its_rule():
    from robolearn.identification.physical import PhysicalLS

    ds = exact_dataset("menagerie/iiwa14", 300, seed=2)
    est = PhysicalLS("menagerie/iiwa14", prior="file", regularization="validate",
                     fold_lengths=[150, 150]).fit(ds.X, ds.u)
    pl = est.plausibility_
    assert est.plausible_ and pl["plausible"] and est.violations_ == []
    assert pl["distance_to_file"] < 1e-3 and max(est.nmse_) < 1e-6
    assert pl["total_mass"] == pytest.approx(pl["file_total_mass"], rel=1e-4)
    assert "factor 3" in pl["rule"] and "25%" in pl["rule"] and len(pl["links"]) == 7
    assert set(est.validation_scores_) == {0.0, 1e-4, 1e-3, 1e-2, 1e-1, 1.0}


def test_file_prior_flags_a_link_outside_its_bounds():
    from robolearn.identification.prior import FilePrior
    from robolearn.identification.regressor import TorqueRegressor

    reg = TorqueRegressor("menagerie/iiwa14")
    fp = FilePrior(reg)
    pi = reg.true_parameters().copy()
    assert fp.plausibility(pi)["plausible"] and fp.distance(pi) == 0
    heavy = pi.copy()
    heavy[10 * 6: 10 * 7] *= 4  # the last link 4x heavier (same centre of mass)
    verdict = fp.plausibility(heavy)
    assert not verdict["plausible"]
    assert [r["link"] for r in verdict["links"] if not r["mass_ok"]] == [fp.links[6]]
    shifted = pi.copy()
    shifted[10 * 2 + 1] += pi[10 * 2] * 1.0  # centre of mass 1 m off along x
    assert [r["link"] for r in fp.plausibility(shifted)["links"] if not r["com_ok"]] == [fp.links[2]]


def test_physical_prior_is_refused_without_physical_and_a_bad_value():
    ds = exact_dataset("menagerie/iiwa14", 100, seed=2)
    with pytest.raises(ParameterError, match="prior"):
        identify("menagerie/iiwa14", ds, "ols", prior="file")
    with pytest.raises(ParameterError, match="prior"):
        identify("menagerie/iiwa14", ds, "physical", prior="cad")


@pytest.mark.slow
def test_kinova_physical_estimate_is_plausible_and_beats_the_file(capsys):
    code, out = run_main(["identify", "--model", MODEL, "--data", *TRAIN, "--format", "log",
                          "--validate", VALID, "--method", "physical", "--json"], capsys)
    assert code == 0, out.err
    res = json.loads(out.out)
    assert res["plausible"] and res["physical"]["plausible"]
    assert res["validation"]["baseline_mean_nmse"] >= 2 * res["validation"]["mean_nmse"]


def test_kinova_physical_on_one_file_is_plausible():
    """The faster variant of the slow test: one identification file, validated on the other motion."""
    res = identify(MODEL, TRAIN[0], "physical", fmt="log", validate_on=VALID, viscous=True, coulomb=True,
                   offsets=False, armature=True)
    assert res.summary["plausible"] and res.summary["physical"]["plausible"]
    assert all(r["mass_ok"] and r["com_ok"] for r in res.summary["physical"]["links"])
    val = res.summary["validation"]
    assert val["baseline_mean_nmse"] >= 2 * val["mean_nmse"]


def test_validation_figure_has_a_panel_per_joint_and_the_parameter_table():
    from robolearn.identification.validation_plot import validation_figure

    rng = np.random.default_rng(0)
    u = rng.normal(size=(50, 2))
    physical = {"links": [{"link": "a", "mass": 1.0, "file_mass": 1.1, "plausible": True}],
                "total_mass": 1.0, "file_total_mass": 1.1, "total_mass_ok": True, "distance_to_file": 0.1}
    fig = validation_figure(u, u * 0.9, u * 0.0, ["j1", "j2"], ["hinge", "slide"], rate=100.0,
                            physical=physical)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0] == "j1: nMSE fit 0.01, file 1" and titles[1].startswith("j2:")
    assert any("distance to the file 0.1" in t for t in titles)
    assert fig.axes[1].get_ylabel() == "force [N]"
    with pytest.raises(ParameterError, match="fit"):
        validation_figure(u, u[:10], u, ["j1", "j2"], ["hinge", "hinge"])


def test_cli_plot_writes_the_validation_figure(tmp_path, capsys):
    code, out = run_main(["identify", "--model", MODEL, "--data", TRAIN[0], "--format", "log",
                          "--validate", VALID, "--viscous", "--coulomb", "--no-armature", "--no-offsets",
                          "--plot", str(tmp_path), "--json"], capsys)
    assert code == 0, out.err
    figures = json.loads(out.out)["figures"]
    assert str(tmp_path / "identify_validation.png") in figures
    assert (tmp_path / "identify_validation.png").stat().st_size > 10_000
