"""Identification: regressor vs MuJoCo, base parameters, estimators."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robolearn.errors import ModelError, ParameterError
from robolearn.identification import (
    OLS,
    WLS,
    IdentifiabilityWarning,
    PhysicalLS,
    TorqueRegressor,
    base_parameters,
    load_robot,
    random_states,
)
from robolearn.identification.robot import INERTIAL_PARAMETERS

# Everything the converter has to get right: a welded base with an odd pose, joint
# anchors off the body origin, a non-zero ref, a body with two joints, a welded tool,
# tilted axes, armature, damping and friction loss.
ARM3 = """
<mujoco model="arm3_test">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="base" pos="0.1 0 0.2" quat="0.9 0.1 0.2 0.3">
      <body name="link1" pos="0 0 0.1">
        <joint name="j1" type="hinge" axis="0 1 0" pos="0 0 0.05" range="-2 2" damping="0.3"
               armature="0.05" frictionloss="0.2" ref="0.3"/>
        <geom type="capsule" fromto="0 0 0 0 0 1" size="0.05" density="500"/>
        <body name="link2" pos="0 0 1" euler="0.1 0.2 0.3">
          <joint name="j2" type="hinge" axis="0.3 1 0.1" range="-2 2" damping="0.1"
                 armature="0.02" frictionloss="0.1"/>
          <joint name="j3" type="slide" axis="0 0 1" pos="0.02 0 0" range="-0.3 0.3"
                 damping="0.5" frictionloss="0.3"/>
          <geom type="box" size="0.05 0.07 0.5" pos="0.03 0.02 0.5" euler="0.2 0.1 0"/>
          <body name="tool" pos="0 0 1"><geom type="sphere" size="0.1" pos="0.05 0 0"/></body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def arm3():
    return mujoco.MjSpec.from_string(ARM3)


def _moving_states(robot, n, seed, vmin=0.05):
    q, dq, ddq = random_states(robot, n, seed)
    # Coulomb columns are exact only while the joint moves (MuJoCo's friction loss is a
    # soft constraint that is saturated away from zero velocity)
    dq = np.where(np.abs(dq) < vmin, vmin * np.sign(dq + 1e-300), dq)
    return q, dq, ddq


@pytest.mark.parametrize("which", ["spinbot", "pend2d", "arm3"])
def test_regressor_times_true_parameters_is_mj_inverse(which, arm3):
    model = arm3 if which == "arm3" else which
    reg = TorqueRegressor(model, armature=True, viscous=True, coulomb=True)
    q, dq, ddq = _moving_states(reg.robot, 300, 1)
    u = np.einsum("ijk,k->ij", reg(q, dq, ddq), reg.true_parameters())
    ref = reg.robot.mj_inverse(q, dq, ddq)
    assert np.abs(ref).max() > 1.0  # the comparison is not trivially between zeros
    np.testing.assert_allclose(u, ref, rtol=0, atol=1e-9)


def test_numpy_backend_equals_pinocchio_regressor(arm3):
    fast = TorqueRegressor(arm3)
    slow = TorqueRegressor(arm3, backend="pinocchio")
    q, dq, ddq = random_states(fast.robot, 5000, 2)  # more than one vectorised chunk
    np.testing.assert_allclose(fast(q, dq, ddq), slow(q, dq, ddq), rtol=0, atol=1e-11)


def test_converter_matches_pinocchio_mjcf_parser():
    import pinocchio as pin

    from robolearn.assets import model_path

    parsed = pin.buildModelFromMJCF(str(model_path("spinbot")))
    data = parsed.createData()
    reg = TorqueRegressor("spinbot", backend="pinocchio")
    q, dq, ddq = random_states(reg.robot, 20, 3)
    ref = np.array([pin.computeJointTorqueRegressor(parsed, data, *s) for s in zip(q, dq, ddq, strict=False)])
    np.testing.assert_allclose(reg(q, dq, ddq), ref, atol=1e-12)


def test_free_ball_is_removed_and_named():
    robot = load_robot("pend2d")
    assert robot.joint_names == ("j1", "j2") and robot.removed_bodies == ("ball",)


def test_unsupported_joint_is_a_model_error():
    spec = mujoco.MjSpec.from_string(
        '<mujoco><worldbody><body><joint type="ball"/><geom size="0.1"/></body></worldbody></mujoco>'
    )
    with pytest.raises(ModelError, match="hinge and slide"):
        load_robot(spec)


def test_spinbot_base_parameters():
    base = base_parameters(TorqueRegressor("spinbot"))
    assert base.n_standard == 30 and base.n_base == 5
    assert base.names == (
        "m_carriage + m_turntable",
        "Izz_turntable + Izz_arm",
        "m_arm",
        "mx_arm",
        "my_arm",
    )
    # rotation about z cannot see the x/y inertias of the bodies it carries
    assert "Ixx_arm" in base.unidentifiable and "m_turntable" in base.dependent


def test_pendulum_base_parameters_and_projection():
    reg = TorqueRegressor("pend2d")
    base = base_parameters(reg)
    assert base.n_standard == 20 and base.n_base == 6
    assert "mz_link1 + m_link2" in base.names and "Iyy_link1 + m_link2" in base.names
    # the base regressor reproduces Y pi exactly through the projection
    q, dq, ddq = random_states(reg.robot, 50, 4)
    Y = reg(q, dq, ddq)
    pi = reg.true_parameters()
    np.testing.assert_allclose(base.columns(Y) @ base.project(pi), Y @ pi, atol=1e-10)


def _exact_data(model, n, seed, **flags):
    reg = TorqueRegressor(model, **flags)
    q, dq, ddq = _moving_states(reg.robot, n, seed)
    return reg, np.hstack([q, dq, ddq]), reg.robot.mj_inverse(q, dq, ddq)


@pytest.mark.parametrize("Estimator", [OLS, WLS, PhysicalLS])
def test_estimators_recover_exact_base_parameters(Estimator, arm3):
    reg, X, U = _exact_data(arm3, 400, 5, armature=True, viscous=True, coulomb=True)
    extra, tol = ({"regularization": 1e-10}, 1e-3) if Estimator is PhysicalLS else ({}, 1e-7)
    est = Estimator(arm3, armature=True, viscous=True, coulomb=True, **extra).fit(X, U)
    truth = est.base_.project(reg.true_parameters())
    np.testing.assert_allclose(est.base_parameters_, truth, rtol=tol, atol=tol)
    assert est.nmse_.max() < 1e-8 and est.plausible_


def test_noisy_ols_standard_errors_are_calibrated():
    reg, X, U = _exact_data("pend2d", 2000, 6)
    truth = base_parameters(reg).project(reg.true_parameters())
    rng = np.random.default_rng(0)
    z = []
    for _ in range(20):
        est = OLS("pend2d").fit(X, U + rng.normal(0, 0.5, U.shape))
        z.append((est.base_parameters_ - truth) / est.std_errors_)
    z = np.array(z)
    assert 0.6 < z.std() < 1.4 and abs(z.mean()) < 0.5


def test_joint_that_never_moves_warns_with_parameter_names():
    reg = TorqueRegressor("spinbot")
    q, dq, ddq = random_states(reg.robot, 300, 7)
    q[:, 2], dq[:, 2], ddq[:, 2] = 0.4, 0.0, 0.0  # the radial slide never moves
    U = reg.robot.mj_inverse(q, dq, ddq)
    with pytest.warns(IdentifiabilityWarning, match=r"m_arm|mx_arm"):
        est = OLS("spinbot").fit(np.hstack([q, dq, ddq]), U)
    assert np.isnan(est.base_parameters_[list(est.base_.names).index("m_arm")])
    assert est.unidentified_ == ["m_carriage + m_turntable", "Izz_turntable + Izz_arm", "m_arm",
                                 "mx_arm"]  # fmt: skip
    assert est.base_parameters_[-1] == pytest.approx(0.0, abs=1e-9)  # my_arm: still identified
    np.testing.assert_allclose(est.predict(np.hstack([q, dq, ddq])), U, atol=1e-8)


def test_wrong_shapes_name_the_argument():
    est = OLS("spinbot")
    with pytest.raises(ParameterError, match=r"^X: .*\(N, 9\)"):
        est.fit(np.zeros((10, 6)), np.zeros((10, 2)))
    with pytest.raises(ParameterError, match=r"^U: "):
        est.fit(np.zeros((10, 9)), np.zeros((10, 2)))
    with pytest.raises(ParameterError, match="solver"):
        PhysicalLS("spinbot", solver="MOSEK").fit(np.zeros((10, 9)), np.zeros((10, 3)))


SHEET_FIXED = {
    f"{p}_{b}": 0.0 for b in ("carriage", "turntable", "arm") for p in INERTIAL_PARAMETERS[1:]
} | {"m_turntable": 0.0}


def test_course_data_physical_estimate_has_non_negative_masses(course_data_path):
    from robolearn.dataset import load_dataset

    ds = load_dataset(course_data_path)
    ols = OLS("spinbot", fixed=SHEET_FIXED).fit(ds.X, ds.u)
    masses = ols.base_parameter_dict()
    assert masses["m_carriage"] < 0 and not ols.plausible_  # the course's negative m1
    assert masses["m_arm"] == pytest.approx(1.6497, abs=2e-3)
    for solver in ("CLARABEL", "SCS"):
        phys = PhysicalLS("spinbot", fixed=SHEET_FIXED, solver=solver).fit(ds.X, ds.u)
        params = phys.parameter_dict()
        assert params["m_carriage"] >= -1e-6 and params["m_arm"] > 1.0
        # the price: a worse (but bounded) fit than the implausible unconstrained one
        assert phys.rss_ >= ols.rss_ * (1 - 1e-6)
        assert phys.rss_ < 1.5 * ols.rss_
    # the full regressor (free first moments and Izz) is plausible without constraints
    full = OLS("spinbot").fit(ds.X, ds.u)
    assert full.plausible_ and full.nmse_.max() < 0.01


def test_cli_identify_json_keys_and_joint_mismatch(course_data_path, tmp_path, capsys):
    import json

    from robolearn.cli import main

    assert main(["identify", "--model", "spinbot", "--data", str(course_data_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("parameters", "std_errors", "base_parameters", "nmse", "condition_number",
                "plausible"):
        assert key in out
    assert set(out["nmse"]) == {"q1", "q2", "q3"}
    assert main(["identify", "--model", "pend2d", "--data", str(course_data_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "3 joints in the data" in err and err.count("\n") == 1


# --- excitation design ----------------------------------------------------------------------


def test_fourier_trajectory_derivatives_are_consistent():
    from robolearn.identification.excitation import FourierTrajectory

    rng = np.random.default_rng(0)
    traj = FourierTrajectory(rng.normal(size=2), rng.normal(size=(2, 4)), rng.normal(size=(2, 4)), 0.5)
    t = np.linspace(0, 2, 201)
    h = 1e-5
    q, dq, ddq = traj(t)
    qp, dqp, _ = traj(t + h)
    qm, dqm, _ = traj(t - h)
    np.testing.assert_allclose((qp - qm) / (2 * h), dq, atol=1e-6)
    np.testing.assert_allclose((dqp - dqm) / (2 * h), ddq, atol=1e-5)
    np.testing.assert_allclose(traj(t + traj.period)[0], q, atol=1e-12)  # periodic
    again = FourierTrajectory.from_vector(traj.vector(), 2, 4, 0.5)
    np.testing.assert_array_equal(again(t)[2], ddq)


@pytest.fixture(scope="module")
def pend2d_excitation():
    from robolearn.identification.excitation import optimize_excitation

    return optimize_excitation("pend2d", seed=0, n_starts=1, max_iter=40)


def test_optimised_excitation_lowers_condition_within_limits(pend2d_excitation):
    from robolearn.identification.excitation import condition_number

    res = pend2d_excitation
    assert res.condition_number < 0.5 * res.initial_condition_number
    assert res.condition_number < 6.0
    lim = res.limits
    np.testing.assert_allclose(lim.q, [[-1, 1], [-1, 1]])  # pend2d: default workspace
    np.testing.assert_allclose(lim.dq, [4, 4]) and np.testing.assert_allclose(lim.ddq, [40, 40])
    q, dq, ddq = res.trajectory(np.linspace(0, res.trajectory.period, 4001))  # finer than the grid
    tol = 0.02
    assert np.all(q >= lim.q[:, 0] - tol) and np.all(q <= lim.q[:, 1] + tol)
    assert np.all(np.abs(dq) <= lim.dq * (1 + tol)) and np.all(np.abs(ddq) <= lim.ddq * (1 + tol))
    reg = TorqueRegressor("pend2d")
    period = res.trajectory.period
    c = condition_number(reg, base_parameters(reg), *res.trajectory.sample(100, 100 / period))
    assert c == pytest.approx(res.condition_number, rel=1e-6)  # 100 points per period


def test_tracked_excitation_is_consistent_rigid_body_data(pend2d_excitation):
    from robolearn.identification.excitation import track

    traj = pend2d_excitation.trajectory
    ds = track("pend2d", traj, 1000)
    reg = TorqueRegressor("pend2d")
    u = reg(ds.q, ds.dq, ds.ddq) @ reg.true_parameters()
    np.testing.assert_allclose(u, ds.u, atol=1e-6 * np.abs(ds.u).max())
    q_ref = traj.sample(1000, 500.0)[0]
    assert np.abs(ds.q - q_ref).max() < 0.1  # the PD loop follows the reference
    with pytest.raises(ParameterError, match="trajectory"):
        track("spinbot", traj, 100)


def test_excitation_beats_random_data_on_parameter_error(pend2d_excitation):
    from robolearn.identification.study import sample_size_study

    res = sample_size_study("pend2d", (250, 1000), repeats=2, n_test=500,
                            excitation=pend2d_excitation)
    err_r, err_e = (np.median(res.param_error[d], axis=0) for d in ("random", "excitation"))
    assert np.all(err_e < err_r)
    assert np.all(np.median(res.condition["excitation"], 0) < np.median(res.condition["random"], 0))
    table = res.table()
    assert len(table["rows"]) == 2 and len(table["header"]) == len(table["rows"][0])


# --- hybrid model ---------------------------------------------------------------------------


def test_hybrid_beats_parametric_models_with_friction_on_10k_samples():
    from robolearn.identification import HybridGP, nmse
    from robolearn.simulate import Noise, SimulationConfig, simulate

    friction = {"viscous": 0.5, "coulomb": 0.3}
    train = simulate("pend2d", SimulationConfig(10_000, seed=1, noise=Noise(u=0.05), **friction))
    test = simulate("pend2d", SimulationConfig(2000, seed=2, **friction))  # another held-out trajectory
    hybrid = HybridGP("pend2d", n_subset=300, n_inducing=500).fit(train.X, train.u)
    assert hybrid.inducing_.shape == (500, 6)  # sparse predictor over all 10k samples
    score = nmse(test.u, hybrid.predict(test.X))
    for Estimator in (OLS, WLS, PhysicalLS):
        parametric = Estimator("pend2d").fit(train.X, train.u)
        ref = nmse(test.u, parametric.predict(test.X))
        assert np.all(score < 0.2 * ref), (Estimator.__name__, score, ref)


def test_hybrid_rejects_bad_sizes():
    from robolearn.identification import HybridGP

    X, U = np.zeros((10, 9)), np.zeros((10, 3))
    with pytest.raises(ParameterError, match="n_inducing"):
        HybridGP("spinbot", n_inducing=-1).fit(X, U)
    with pytest.raises(ParameterError, match="n_subset"):
        HybridGP("spinbot", n_subset=1).fit(X, U)


# --- CLI ------------------------------------------------------------------------------------


def test_cli_simulate_then_identify_round_trip(tmp_path, capsys):
    import json

    from robolearn.cli import main

    data = tmp_path / "pend.npz"
    assert main(["simulate", "--model", "pend2d", "--samples", "2000", "--seed", "3",
                 "--viscous", "0.2", "--out", str(data), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["samples"] == 2000 and info["joints"] == ["j1", "j2"]
    assert main(["identify", "--model", "pend2d", "--data", str(data), "--method", "wls",
                 "--viscous", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    base = base_parameters(TorqueRegressor("pend2d", viscous=True))
    expected = dict(zip(base.names, base.project(_pend2d_truth()), strict=True))
    for name, value in expected.items():
        assert out["base_parameters"][name] == pytest.approx(value, abs=1e-5)
    assert out["plausible"] and max(out["nmse"].values()) < 1e-8


def _pend2d_truth() -> np.ndarray:
    """pend2d's parameters with the simulated damping 0.2 on both joints."""
    reg = TorqueRegressor("pend2d", viscous=True)
    pi = reg.true_parameters()
    pi[-2:] = 0.2
    return pi


def test_cli_identify_warns_about_a_joint_that_never_moves(tmp_path, capsys):
    import json

    from robolearn.cli import main
    from robolearn.dataset import TorqueDataset, save_dataset

    reg = TorqueRegressor("spinbot")
    q, dq, ddq = random_states(reg.robot, 300, 8)
    q[:, 2], dq[:, 2], ddq[:, 2] = 0.4, 0.0, 0.0  # the radial slide never moves
    ds = TorqueDataset(q, dq, ddq, reg.robot.mj_inverse(q, dq, ddq))
    path = save_dataset(ds, tmp_path / "still.npz")
    assert main(["identify", "--model", "spinbot", "--data", str(path), "--json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert captured.err.startswith("warning: ") and "m_arm, mx_arm" in captured.err
    assert "m_arm" in out["unidentified_by_data"] and "my_arm" not in out["unidentified_by_data"]
    assert out["base_parameters"]["m_arm"] is None and out["warnings"]


def test_numpy_fast_paths_for_coordinate_axes_match_pinocchio():
    # negative coordinate axes, identity and rotated placements: the special-cased rotations
    spec = mujoco.MjSpec.from_string("""
<mujoco><worldbody>
  <body name="a"><joint name="a" type="hinge" axis="0 -1 0"/>
    <geom type="capsule" fromto="0 0 0 0.3 0 0.5" size="0.05"/>
    <body name="b" pos="0 0.1 0.5" euler="0.3 0 0.2"><joint name="b" type="hinge" axis="-1 0 0"/>
      <geom type="box" size="0.05 0.1 0.3" pos="0.1 0 0.2"/>
      <body name="c" pos="0 0 0.4"><joint name="c" type="hinge" axis="0 0 1"/>
        <geom type="sphere" size="0.1" pos="0.1 0.05 0"/></body></body></body>
</worldbody></mujoco>""")
    fast, slow = TorqueRegressor(spec), TorqueRegressor(spec, backend="pinocchio")
    assert fast._coordinate[0] == (1, -1.0) and not fast._identity[1]
    q, dq, ddq = random_states(fast.robot, 200, 9)
    np.testing.assert_allclose(fast(q, dq, ddq), slow(q, dq, ddq), rtol=0, atol=1e-11)


def test_reproduce_quick_returns_figures_tables_and_numbers(tmp_path):
    import json
    from pathlib import Path

    from robolearn.identification.report import identify_all as reproduce
    from robolearn.io import dumps

    res = reproduce(tmp_path, quick=True, course_data=None)
    json.loads(dumps(res))  # JSON-able
    png = Path(res["figures"][0]["path"])
    assert png.is_file() and png.with_suffix(".pdf").is_file()
    titles = [t["title"] for t in res["tables"]]
    assert len(titles) == 3 and all(len(r) == len(t["header"]) for t in res["tables"] for r in t["rows"])
    clean = res["results"]["simulated, noise-free"]
    for method in ("sheet", "ols", "wls", "physical"):  # exact data: the true masses
        assert clean[method]["m1"] == pytest.approx(0.5, abs=2e-3)
        assert clean[method]["m2"] == pytest.approx(1.5, abs=2e-3)
    friction = res["results"]["simulated, friction"]
    hybrid = np.mean(friction["hybrid"]["nmse_test"])
    assert all(hybrid < np.mean(friction[m]["nmse_test"]) for m in ("ols", "wls", "physical"))
    assert len(res["summary"]) >= 3
