"""Identification refuses what it cannot support and says why (issues 11, 12, 14)."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

from robolearn.cli import main
from robolearn.dataset import TorqueDataset, save_dataset
from robolearn.errors import ModelError, ParameterError
from robolearn.identification import OLS, WLS, IdentifiabilityWarning, PhysicalLS, TorqueRegressor
from robolearn.identification.truth import check_dataset, exact_dataset
from tests._cli import run_main

ARM3 = """<mujoco model="hinge3">
  <worldbody>
    <body name="a"><joint name="h1" type="hinge" axis="0 0 1" range="-1 1"/>
      <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.04"/>
      <body name="b" pos="0.5 0 0"><joint name="h2" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.04"/>
        <body name="c" pos="0.4 0 0"><joint name="h3" type="hinge" axis="0 1 0"/>
          <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
        </body></body></body>
  </worldbody>
</mujoco>"""


_run = run_main


def _one_error_line(captured, needle):
    err = captured.err
    assert err.startswith("error: ") and err.count("\n") == 1 and needle in err, err
    assert "Traceback" not in err and "DLASCL" not in captured.out


@pytest.fixture
def arm3_path(tmp_path):
    path = tmp_path / "hinge3.xml"
    path.write_text(ARM3)
    return path


def test_spinbot_data_on_a_three_hinge_arm_is_refused(arm3_path, tmp_path, capsys):
    ds = exact_dataset("spinbot", 100, seed=0)
    data = save_dataset(ds, tmp_path / "spin.npz")
    code, captured = _run(["identify", "--model", str(arm3_path), "--data", str(data)], capsys)
    assert code == 2
    _one_error_line(captured, "joint h1 is a hinge")  # the Spinbot names its joints q1..q3
    from robolearn.identification import load_robot

    robot = load_robot(str(arm3_path))
    named = TorqueDataset(ds.q, ds.dq, ds.ddq, ds.u, joint_names=("x", "h2", "h3"))
    with pytest.raises(ModelError, match="joint names differ .*'x' vs 'h1'"):
        check_dataset(robot, named)


def test_joint_count_mismatch_names_both(tmp_path, capsys):
    data = save_dataset(exact_dataset("pend2d", 50, seed=0), tmp_path / "p.npz")
    code, captured = _run(["identify", "--model", "spinbot", "--data", str(data)], capsys)
    assert code == 2
    _one_error_line(captured, "2 joints in the data but spinbot has 3 (q1, q2, q3)")


def test_references_outside_the_joint_range_warn(arm3_path, tmp_path, capsys):
    ds = exact_dataset(str(arm3_path), 300, seed=2)
    q = ds.q.copy()
    q[:40, 0] = 1.5  # h1's range is [-1, 1]
    from robolearn.identification import load_robot

    robot = load_robot(str(arm3_path))
    bad = TorqueDataset(q, ds.dq, ds.ddq, robot.mj_inverse(q, ds.dq, ds.ddq),
                        joint_names=ds.joint_names, units=ds.units)
    data = save_dataset(bad, tmp_path / "out.npz")
    code, captured = _run(["identify", "--model", str(arm3_path), "--data", str(data), "--json"],
                          capsys)
    assert code == 0
    out = json.loads(captured.out)
    assert any("joint h1: 40 of 300 samples outside its range" in w for w in out["warnings"])


def test_plausible_is_set_in_fit_and_updated_by_a_refit():
    ds = exact_dataset("menagerie/iiwa14", 400, seed=5)
    est = OLS("menagerie/iiwa14").fit(ds.X, ds.u)
    assert est.plausible_ is True and est.violations_ == []
    est.fit(ds.X, -ds.u)  # flipped torques: gravity points up, inertias negative
    assert est.plausible_ is False and est.violations_
    assert any("no physically consistent parameters" in v for v in est.violations_)
    assert "plausible_" in vars(est)  # a fitted attribute, not a lazily cached property
    spin = exact_dataset("spinbot", 300, seed=0)
    flipped = OLS("spinbot").fit(spin.X, -spin.u)
    assert "body arm: negative mass -1.5 kg (base parameter m_arm)" in flipped.violations_
    assert any(v.startswith("bodies carriage, turntable: negative total mass")
               for v in flipped.violations_)


def test_physical_violations_name_the_body():
    from robolearn.identification.plausibility import violations

    reg = TorqueRegressor("menagerie/ur5e")
    pi = reg.true_parameters()
    k = reg.robot.link_names.index("forearm_link")
    pi[10 * k] = -1.0
    assert violations(reg, reg.true_parameters()) == []
    assert violations(reg, pi) == ["body forearm_link: negative mass -1 kg"]
    pi = reg.true_parameters()
    pi[10 * k + 4] = -5.0  # Ixx about the joint frame: inertia about the COM not PD
    assert "body forearm_link: inertia about the centre of mass" in violations(reg, pi)[0]
    pi = reg.true_parameters()
    pi[10 * k + 1] = 10.0 * pi[10 * k]  # COM 10 m away
    assert any("centre of mass" in v and "outside the bound" in v for v in violations(reg, pi))


@pytest.mark.parametrize("method", ["ols", "wls", "physical", "sheet"])
def test_badly_scaled_values_are_refused_with_one_line(method, tmp_path, capsys):
    ds = exact_dataset("spinbot", 200, seed=1)
    with pytest.raises(ParameterError, match="badly scaled"):  # near 1e300, in the library
        OLS("spinbot").fit(ds.X, ds.u * 1e300)
    # torques of 1e10 N pass any reader's sanity bound but not the least squares'
    huge = TorqueDataset(ds.q, ds.dq, ds.ddq, ds.u * 1e9, joint_names=ds.joint_names,
                         units=ds.units)
    data = save_dataset(huge, tmp_path / "huge.npz")
    code, captured = _run(["identify", "--model", "spinbot", "--data", str(data), "--method",
                           method], capsys)
    assert code == 2
    _one_error_line(captured, "badly scaled")
    assert captured.out == ""


def test_unidentifiable_data_are_never_plausible():
    ds = exact_dataset("menagerie/ur5e", 300, seed=3)
    zeros = np.zeros_like(ds.X), np.zeros_like(ds.u)
    for est in (OLS("menagerie/ur5e"), WLS("menagerie/ur5e"), PhysicalLS("menagerie/ur5e")):
        for X, U in (zeros, (ds.X[:2], ds.u[:2])):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", IdentifiabilityWarning)
                est.fit(X, U)
            assert est.plausible_ is False
            assert est.violations_[0].startswith("not identifiable from these data")


def test_ols_plausibility_never_raises_solver_errors(capsys, tmp_path):
    ds = exact_dataset("pend2d", 300, seed=0)
    flipped = TorqueDataset(ds.q, ds.dq, ds.ddq, -ds.u, joint_names=ds.joint_names, units=ds.units)
    data = save_dataset(flipped, tmp_path / "f.npz")
    code, captured = _run(["identify", "--model", "pend2d", "--data", str(data), "--json"], capsys)
    assert code == 0
    out = json.loads(captured.out)
    assert out["plausible"] is False and out["violations"]
    assert "problem status" not in captured.err


def test_one_nmse_definition():
    from robolearn.identification import base, least_squares, metrics
    from robolearn.spinbot import evaluate, sheet

    assert sheet.nmse is metrics.nmse is least_squares.nmse is base.nmse is evaluate.nmse
    u = np.array([[1.0, 2.0], [1.0, 3.0]])
    np.testing.assert_array_equal(metrics.nmse(u, u), [0.0, 0.0])
    assert metrics.nmse(u, u + 1)[0] == np.inf  # zero variance, wrong prediction


def test_sheet_is_an_estimator_and_both_commands_agree(course_data_path, capsys):
    from sklearn.base import clone

    from robolearn.spinbot import SheetLS, course_dataset, fit_sheet_model

    ds = course_dataset()
    est = SheetLS().fit(ds.X, ds.u)
    assert est is not None and clone(est).get_params() == est.get_params()
    np.testing.assert_allclose(est.coef_, fit_sheet_model(ds).coef_)
    assert main(["spinbot", "identify", str(course_data_path), "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    assert main(["identify", "--model", "spinbot", "--data", str(course_data_path), "--method",
                 "sheet", "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert a["theta"] == b["sheet"]["theta"] and a["plausible"] == b["plausible"] is False
    assert b["violations"] == a["warnings"]
    assert clone(OLS("spinbot", seed=3)).get_params()["seed"] == 3


def test_regressor_flags_turn_model_columns_off(capsys, tmp_path):
    data = save_dataset(exact_dataset("menagerie/ur5e", 400, seed=0), tmp_path / "u.npz")
    assert main(["identify", "--model", "menagerie/ur5e", "--data", str(data), "--no-viscous",
                 "--json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["regressor_columns"] == {"armature": True, "viscous": False, "coulomb": False,
                                        "offsets": False}
    assert "does not explain these torques" in captured.err  # the file's damping is unexplained


def test_the_estimators_import_cvxpy_and_the_gps_where_used():
    code = ("import sys, robolearn.identification.hybrid, robolearn.identification.physical; "
            "assert 'cvxpy' not in sys.modules and 'sklearn.gaussian_process' not in sys.modules")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_every_identify_option_has_help():
    from robolearn.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    ident = sub.choices["identify"]
    missing = [a.dest for a in ident._actions if not a.help and a.dest != "help"]
    assert missing == []


def test_bad_seed_and_holdout_are_one_line_errors(capsys, course_data_path):
    for argv, needle in ((["--seed", "-1"], "--seed"), (["--holdout", "1.5"], "--holdout")):
        code, captured = _run(["identify", "--model", "spinbot", "--data", str(course_data_path),
                               *argv], capsys)
        assert code == 2
        _one_error_line(captured, needle)


def test_physical_scale_check_happens_before_the_solver():
    ds = exact_dataset("spinbot", 50, seed=0)
    with pytest.raises(ParameterError, match="badly scaled"):
        PhysicalLS("spinbot").fit(ds.X * 1e300, ds.u)


ARM2_FORCE = """<mujoco model="arm2_force">
  <worldbody>
    <body name="l1"><joint name="j1" axis="0 1 0" range="-1.5 1.5"/>
      <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.03" mass="1"/>
      <body name="l2" pos="0.5 0 0"><joint name="j2" axis="0 1 0" range="-1.5 1.5"/>
        <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.03" mass="1"/>
      </body></body>
  </worldbody>
  <actuator>
    <motor joint="j1" forcerange="-{f1} {f1}"/>
    <motor joint="j2" forcerange="-{f2} {f2}"/>
  </actuator>
</mujoco>"""


def test_excitation_respects_joint_ranges_and_force_limits():
    import mujoco

    from robolearn.identification.excitation import default_limits, optimize_excitation, torque_limits

    small = {"harmonics": 2, "n_starts": 1, "max_iter": 10, "n_grid": 30, "n_constraint_grid": 60}
    reg = TorqueRegressor(mujoco.MjSpec.from_string(ARM2_FORCE.format(f1=16, f2=5)))
    np.testing.assert_array_equal(torque_limits(reg.robot), [16.0, 5.0])
    lim = default_limits(reg)
    assert np.all(lim.q[:, 0] >= -1.5 + 0.15 - 1e-12) and np.all(lim.q[:, 1] <= 1.5 - 0.15 + 1e-12)
    res = optimize_excitation(reg, seed=1, **small)
    assert 0 < res.max_force_ratio <= 1.0
    q, dq, ddq = res.trajectory(np.linspace(0, 2, 300))
    assert np.all(np.abs(q) <= 1.35 + 1e-9)
    assert np.all(np.abs(reg(q, dq, ddq) @ reg.true_parameters()).max(axis=0) <= [16.0, 5.0])
    # a horizontal arm: gravity alone (9.81 N m at joint 1 near q = 0) exceeds 3 N m
    weak = TorqueRegressor(mujoco.MjSpec.from_string(ARM2_FORCE.format(f1=3, f2=4)))
    with pytest.raises(ParameterError, match="force limits"):
        optimize_excitation(weak, seed=1, **small)


def test_plot_dir_that_is_a_file_is_refused_before_any_work(tmp_path, capsys, course_data_path):
    target = tmp_path / "taken"
    target.write_text("x")
    code, captured = _run(["identify", "--model", "spinbot", "--data", str(course_data_path),
                           "--plot", str(target)], capsys)
    assert code == 2
    _one_error_line(captured, "is a file, not a folder")
    assert target.read_text() == "x" and sorted(p.name for p in tmp_path.iterdir()) == ["taken"]


def test_cli_physical_on_zero_data_is_not_plausible(tmp_path, capsys):
    ds = exact_dataset("pend2d", 50, seed=0)
    zero = TorqueDataset(np.zeros_like(ds.q), np.zeros_like(ds.dq), np.zeros_like(ds.ddq),
                         np.zeros_like(ds.u), joint_names=ds.joint_names, units=ds.units)
    data = save_dataset(zero, tmp_path / "zero.npz")
    code, captured = _run(["identify", "--model", "pend2d", "--data", str(data), "--method",
                           "physical", "--json"], capsys)
    assert code == 0
    out = json.loads(captured.out)
    assert out["plausible"] is False and out["violations"][0].startswith("not identifiable")
    assert "RuntimeWarning" not in captured.err


def test_default_columns_follow_the_file_for_friction_loss_too():
    import mujoco

    from robolearn.identification import random_states

    xml = ARM3.replace('<joint name="h2" type="hinge" axis="0 1 0"/>',
                       '<joint name="h2" type="hinge" axis="0 1 0" frictionloss="0.4" damping="0.2"/>')
    reg = TorqueRegressor(mujoco.MjSpec.from_string(xml))
    assert (reg.armature, reg.viscous, reg.coulomb) == (False, True, True)
    q, dq, ddq = random_states(reg.robot, 200, 3)
    dq = np.where(np.abs(dq) < 0.1, 0.1 * np.sign(dq + 1e-300), dq)  # saturated friction
    m = reg.robot.mj_model  # friction loss stays a constraint; contacts and limits go
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT)
    np.testing.assert_allclose(reg(q, dq, ddq) @ reg.true_parameters(),
                               reg.robot.mj_inverse(q, dq, ddq), atol=1e-9)
    with pytest.raises(ParameterError, match="coulomb"):
        TorqueRegressor("spinbot", coulomb="yes")


def test_complex_or_object_inputs_are_errors_not_truncated():
    ds = exact_dataset("spinbot", 30, seed=0)
    with pytest.raises(ParameterError, match="complex"):
        OLS("spinbot").fit(ds.X + 0j, ds.u)
    with pytest.raises(ParameterError, match="real numeric"):
        OLS("spinbot").fit(ds.X, np.array([["a"] * 3] * 30, dtype=object))


def _random_body(rng) -> np.ndarray:
    """Pinocchio's 10 parameters of a random physical body (point masses in a box)."""
    import pinocchio as pin

    m = rng.uniform(0.1, 5.0)
    c = rng.uniform(-0.3, 0.3, 3)
    L = rng.normal(size=(3, 3)) * 0.1
    I_c = L @ L.T + 1e-4 * np.eye(3)  # PD; a PD inertia from masses satisfies the triangle law
    w, V = np.linalg.eigh(I_c)
    if w[0] + w[1] < w[2]:  # keep it physical: clip the largest principal moment
        w[2] = w[0] + w[1]
    return pin.Inertia(m, c, V @ np.diag(w) @ V.T).toDynamicParameters()


def test_violations_accept_physical_and_name_broken_bodies():
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from robolearn.identification.plausibility import violations

    reg = TorqueRegressor("menagerie/iiwa14")
    n = reg.n_joints

    @settings(max_examples=40, deadline=None)
    @given(st.integers(0, 2**32 - 1), st.integers(0, n - 1))
    def check(seed, k):
        rng = np.random.default_rng(seed)
        pi = np.concatenate([_random_body(rng) for _ in range(n)])
        assert violations(reg, pi) == []
        bad = pi.copy()
        bad[10 * k] = -bad[10 * k]
        name = reg.robot.link_names[k]
        assert violations(reg, bad) == [f"body {name}: negative mass {bad[10 * k]:.6g} kg"]

    check()


def test_identify_is_one_library_call_and_the_cli_prints_it(course_data_path, capsys):
    from robolearn.cli.identify import METHODS as CLI_METHODS
    from robolearn.errors import ParameterError
    from robolearn.identification import ESTIMATORS, IdentificationResult, identify
    from robolearn.spinbot import course_dataset

    assert CLI_METHODS == tuple(ESTIMATORS)  # the CLI's choices are the registry's
    found = identify("spinbot", course_dataset(), "wls", holdout=0.25)
    assert isinstance(found, IdentificationResult) and found.estimator.n_iter_ >= 1
    assert found.evaluation.n_samples == 25 and found.predicted.shape == (25, 3)
    assert found.summary["data"] == str(course_data_path)  # a data set names its own source
    assert main(["identify", "--model", "spinbot", "--data", str(course_data_path), "--method", "wls",
                 "--holdout", "0.25", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["heldout_nmse"] == found.summary["heldout_nmse"]
    assert printed["base_parameters"] == found.summary["base_parameters"]
    with pytest.raises(ParameterError, match=r"^holdout: must be a fraction in \[0, 1\)"):
        identify("spinbot", course_dataset(), holdout=1.0)  # the library names its argument
    with pytest.raises(ParameterError, match="^method: unknown 'lasso'"):
        identify("spinbot", course_dataset(), "lasso")
