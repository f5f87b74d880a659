"""Identification studies on the Menagerie arms (issue 12's done-when), noise-free data.

The data come from :func:`robolearn.identification.truth.exact_dataset`: MuJoCo's
``mj_inverse`` at random states inside the joint ranges (5 % margin) with MuJoCo's
constraint solver disabled, so no contact, joint-limit or equality force enters ``u``.
For the Panda with its hand that means the finger coupling (an equality constraint in
the MJCF) does not act: the fingers are identified as two independent slides, and no
sample is constrained (none is dropped). The test below shows what the coupling would
do to such data if it were left on.
"""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from robolearn.assets import model_path
from robolearn.cli import main
from robolearn.dataset import save_dataset
from robolearn.identification import OLS, PhysicalLS, TorqueRegressor, base_parameters
from robolearn.identification.truth import compare_to_truth, exact_dataset

ARMS = ("menagerie/panda_nohand", "menagerie/panda", "menagerie/ur5e", "menagerie/iiwa14", "menagerie/gen3")
SEEDS = range(5)


def _no_constraints(path) -> mujoco.MjModel:
    m = mujoco.MjModel.from_xml_path(str(path))
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return m


@pytest.mark.parametrize("name", ARMS)
def test_model_files_carry_license_and_change_note_and_match_pinocchio(name):
    path = model_path(name)
    assert (path.parent / "LICENSE").stat().st_size > 1000
    head = path.read_text()[:800]
    assert "mujoco_menagerie" in head and "Changed by robolearn" in head
    m = _no_constraints(path)
    moving = m.jnt_bodyid
    assert all(m.body_mass[moving] > 0) and not any(m.geom_type == mujoco.mjtGeom.mjGEOM_MESH)
    # Pinocchio's own MJCF parser (armature included) agrees with MuJoCo's inverse dynamics
    pm = pin.buildModelFromMJCF(str(path))
    pd, d = pm.createData(), mujoco.MjData(m)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, v, a = rng.uniform(-1, 1, m.nq), rng.normal(size=m.nv), rng.normal(size=m.nv)
        d.qpos[:], d.qvel[:], d.qacc[:] = q, v, a
        mujoco.mj_inverse(m, d)
        tau = pin.rnea(pm, pd, q, v, a) + m.dof_damping * v  # Pinocchio has no viscous term
        np.testing.assert_allclose(tau, d.qfrc_inverse, atol=1e-9)


@pytest.mark.parametrize(
    ("name", "armature", "viscous", "n_inertial", "n_default"),
    [  # Gaz et al. (RA-L 2019): the Panda arm has 43 inertial base parameters
        ("menagerie/panda_nohand", True, True, 43, 55),
        ("menagerie/panda", True, True, 51, 67),
        ("menagerie/ur5e", True, True, 36, 46),
        ("menagerie/iiwa14", False, False, 43, 43),
    ],
)
def test_regressor_columns_come_from_the_mjcf(name, armature, viscous, n_inertial, n_default):
    reg = TorqueRegressor(name)
    assert (reg.armature, reg.viscous, reg.coulomb) == (armature, viscous, False)
    assert base_parameters(reg).n_base == n_default
    bare = TorqueRegressor(name, armature=False, viscous=False)
    assert base_parameters(bare).n_base == n_inertial
    # the default columns make true_parameters() the simulated model's complete vector
    ds = exact_dataset(name, 50, seed=1)
    np.testing.assert_allclose(reg(ds.q, ds.dq, ds.ddq) @ reg.true_parameters(), ds.u,
                               rtol=0, atol=1e-10 * np.abs(ds.u).max())
    if armature:  # without the columns the file's armature is unexplained
        resid = bare(ds.q, ds.dq, ds.ddq) @ bare.true_parameters() - ds.u
        assert np.abs(resid).max() > 1e-3


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", ARMS)
def test_ols_recovers_the_ground_truth_to_1e8(name, seed):
    ds = exact_dataset(name, 1500, seed=seed)
    train, test = ds.subset(slice(0, 1000)), ds.subset(slice(1000, None))
    est = OLS(name, check_plausibility=False).fit(train.X, train.u)
    cmp = compare_to_truth(est, test.X, test.u)
    assert cmp["relative_base_error"] < 1e-8
    assert cmp["heldout_relative_error"] < 1e-8
    truth = est.base_.project(est.regressor_.true_parameters())
    np.testing.assert_allclose(est.base_parameters_, truth, rtol=0, atol=1e-8 * np.abs(truth).max())


@pytest.mark.parametrize("name", ARMS)
def test_physical_estimate_is_plausible(name):
    ds = exact_dataset(name, 800, seed=11)
    est = PhysicalLS(name).fit(ds.X, ds.u)
    assert est.plausible_ and est.violations_ == []
    assert np.all(np.isfinite(est.parameters_)) and max(est.nmse_) < 1e-6


@pytest.mark.parametrize("name", ["menagerie/panda_nohand", "menagerie/iiwa14"])
def test_cli_study_with_truth_and_plot(name, tmp_path, capsys):
    data = save_dataset(exact_dataset(name, 1200, seed=3), tmp_path / "d.npz")
    assert main(["identify", "--model", name, "--data", str(data), "--method", "ols",
                 "--holdout", "0.3", "--truth", "--plot", str(tmp_path / "fig"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["truth"]["relative_base_error"] < 1e-8
    assert out["truth"]["heldout_relative_error"] < 1e-8
    assert max(out["heldout_nmse"].values()) < 1e-12
    assert out["plausible"] is True and out["violations"] == [] and out["warnings"] == []
    for ext in ("png", "pdf"):
        assert (tmp_path / "fig" / f"identify_torques.{ext}").stat().st_size > 5000


def test_panda_finger_coupling_is_off_in_the_data_and_would_bias_it(capsys, tmp_path):
    name = "menagerie/panda"
    ds = exact_dataset(name, 600, seed=4)
    fingers = slice(7, 9)
    assert not np.allclose(ds.q[:, 7], ds.q[:, 8])  # independent finger states: no coupling
    reg = TorqueRegressor(name)
    np.testing.assert_allclose(reg(ds.q, ds.dq, ds.ddq) @ reg.true_parameters(), ds.u, atol=1e-9)
    # the same states with MuJoCo's constraints on: the equality force enters the fingers
    m = mujoco.MjModel.from_xml_path(str(model_path(name)))
    d = mujoco.MjData(m)
    u_eq = np.empty_like(ds.u)
    for i in range(ds.n_samples):
        d.qpos[:], d.qvel[:], d.qacc[:] = ds.q[i], ds.dq[i], ds.ddq[i]
        mujoco.mj_inverse(m, d)
        u_eq[i] = d.qfrc_inverse
    assert np.abs(u_eq[:, fingers] - ds.u[:, fingers]).max() > 1.0
    # such contaminated data are not silently accepted: the fit warns on the finger joints
    from robolearn.dataset import TorqueDataset

    bad = TorqueDataset(ds.q, ds.dq, ds.ddq, u_eq, joint_names=ds.joint_names, units=ds.units)
    path = save_dataset(bad, tmp_path / "coupled.npz")
    assert main(["identify", "--model", name, "--data", str(path), "--json"]) == 0
    captured = capsys.readouterr()
    assert "finger_joint" in captured.err and "does not explain these torques" in captured.err


_FIELDS = getattr(__import__("robolearn.dataset", fromlist=["TorqueDataset"]).TorqueDataset,
                  "__dataclass_fields__", {})


@pytest.mark.skipif("metadata" not in _FIELDS, reason="needs the simulator's data-set metadata")
@pytest.mark.parametrize("name", ["menagerie/panda_nohand", "menagerie/ur5e", "menagerie/iiwa14"])
def test_simulate_then_identify_recovers_the_truth(name, tmp_path, capsys):
    data = tmp_path / "sim.npz"
    assert main(["simulate", "--model", name, "--samples", "3000", "--seed", "1", "--out",
                 str(data), "-q"]) == 0
    capsys.readouterr()
    assert main(["identify", "--model", name, "--data", str(data), "--holdout", "0.3",
                 "--truth", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["truth"]["relative_base_error"] < 1e-8
    assert out["truth"]["heldout_relative_error"] < 1e-8 and out["plausible"] is True


@pytest.mark.skipif("constraint_force" not in _FIELDS, reason="needs the constraint-force channel")
def test_panda_hand_constraint_force_channel_is_added_back(tmp_path, capsys):
    data = tmp_path / "hand.npz"
    assert main(["simulate", "--model", "menagerie/panda", "--samples", "1500", "--seed", "2",
                 "--keep-constrained", "--out", str(data), "-q"]) == 0
    capsys.readouterr()
    assert main(["identify", "--model", "menagerie/panda", "--data", str(data), "--holdout",
                 "0.3", "--truth", "--json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert "fitting u + constraint_force" in captured.err
    assert out["data_metadata"]["constraints"] == "kept"
    assert out["truth"]["relative_base_error"] < 1e-8 and out["plausible"] is True
