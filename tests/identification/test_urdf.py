"""URDF robots: loading, package:// meshes, Pinocchio's URDF parser against the MuJoCo model,
and the example-robot-data URDFs (skipped when that optional package is absent)."""

from __future__ import annotations

import importlib.metadata
import json

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from robolearn.cli import main
from robolearn.errors import ModelError
from robolearn.identification import OLS, TorqueRegressor, load_robot
from robolearn.identification.truth import compare_to_truth, exact_dataset
from robolearn.mjcf import load_spec, resolve_model_path, spec_notes

from .arms import arm_urdf

try:
    importlib.metadata.distribution("example-robot-data")
    HAVE_ERD = True
except importlib.metadata.PackageNotFoundError:
    HAVE_ERD = False
needs_erd = pytest.mark.skipif(not HAVE_ERD, reason="optional package example-robot-data not installed")

def _stl(path) -> None:
    """A binary STL tetrahedron (MuJoCo reads binary STL only)."""
    v = np.array([(0, 0, 0), (0.05, 0, 0), (0, 0.05, 0), (0, 0, 0.05)], dtype="<f4")
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    data = bytearray(b"\0" * 80) + np.uint32(len(faces)).tobytes()
    for f in faces:
        data += np.zeros(3, "<f4").tobytes() + v[list(f)].tobytes() + b"\0\0"
    path.write_bytes(bytes(data))


def _agree_with_pinocchio_urdf(path, n_samples: int = 5) -> None:
    """Pinocchio's own URDF parser and the MuJoCo-compiled model: same inertial parameters,
    the same joint-torque regressor and ``mj_inverse == rnea + damping dq`` to 1e-9."""
    robot = load_robot(path)
    pm = pin.buildModelFromUrdf(str(resolve_model_path(path)))
    assert pm.nq == pm.nv == robot.n_joints
    assert [pm.names[j] for j in range(1, pm.njoints)] == list(robot.joint_names)
    pi_urdf = np.concatenate([pm.inertias[j].toDynamicParameters() for j in range(1, pm.njoints)])
    np.testing.assert_allclose(robot.inertial_parameters(), pi_urdf, rtol=0, atol=1e-9)
    reg = TorqueRegressor(robot, armature=False, viscous=False, coulomb=False)
    rng = np.random.default_rng(3)
    lim = robot.joint_limits()
    q = rng.uniform(lim[:, 0], lim[:, 1], (n_samples, robot.n_joints))
    dq, ddq = rng.normal(size=q.shape), rng.normal(size=q.shape)
    Y = reg(q, dq, ddq)
    m = robot.mj_model
    saved = int(m.opt.disableflags)
    m.opt.disableflags = saved | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    try:
        tau_mj = robot.mj_inverse(q, dq, ddq)
    finally:
        m.opt.disableflags = saved
    np.testing.assert_allclose(m.dof_damping, pm.damping, rtol=0, atol=0)
    pd = pm.createData()
    for i in range(n_samples):
        qi = q[i] - robot.q_offset
        np.testing.assert_allclose(Y[i], pin.computeJointTorqueRegressor(pm, pd, qi, dq[i], ddq[i]),
                                   rtol=0, atol=1e-9)
        tau = pin.rnea(pm, pd, qi, dq[i], ddq[i]) + pm.damping * dq[i]
        np.testing.assert_allclose(tau_mj[i], tau, rtol=0, atol=1e-9)


@pytest.fixture
def arm_file(tmp_path):
    path = tmp_path / "arm3.urdf"
    path.write_text(arm_urdf())
    return path


def test_mesh_free_urdf_matches_pinocchios_urdf_parser(arm_file):
    _agree_with_pinocchio_urdf(arm_file)
    robot = load_robot(arm_file)
    assert robot.joint_names == ("j1", "j2", "j3") and robot.name == "arm3"
    assert robot.mj_model.dof_damping.tolist() == [0.1, 0.2, 0.0]


def test_urdf_identifies_exactly_from_noise_free_data(arm_file):
    ds = exact_dataset(arm_file, 400, seed=1)
    est = OLS(arm_file).fit(ds.X, ds.u)
    assert compare_to_truth(est)["relative_base_error"] < 1e-10


def test_urdf_simulate_and_identify_truth_cli(arm_file, tmp_path, capsys):
    out = tmp_path / "d.npz"
    assert main(["simulate", "--model", str(arm_file), "--samples", "1500", "--seed", "2",
                 "--out", str(out), "-q"]) == 0
    capsys.readouterr()
    assert main(["identify", "--model", str(arm_file), "--data", str(out), "--truth",
                 "--holdout", "0.3", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["truth"]["relative_base_error"] < 1e-8
    assert res["regressor_columns"]["viscous"] is True  # the URDF's <dynamics damping>


def test_urdf_excitation_design_and_tracking(arm_file):
    from robolearn.identification.excitation import optimize_excitation, track

    exc = optimize_excitation(arm_file, harmonics=2, n_grid=30, n_constraint_grid=40, n_starts=1,
                              max_iter=5, seed=0)
    ds = track(arm_file, exc.trajectory, 600, seed=0)
    assert ds.n_joints == 3 and np.all(np.isfinite(ds.u))
    est = OLS(arm_file).fit(ds.X, ds.u)
    assert np.max(est.nmse_) < 1e-6  # tracked in MuJoCo, explained by the URDF's own regressor


def test_package_uris_resolve_against_the_robot_package(tmp_path):
    pkg = tmp_path / "src" / "my_robot_description"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    (pkg / "package.xml").write_text("<package><name>my_robot_description</name></package>")
    _stl(pkg / "meshes" / "tet.stl")
    geometry = ('<collision><geometry><mesh filename="package://my_robot_description/meshes/tet.stl"/>'
                "</geometry></collision>")
    path = pkg / "urdf" / "arm3.urdf"
    path.write_text(arm_urdf(geometry))
    spec = load_spec(path)
    assert spec_notes(spec) == ()
    assert {m.file for m in spec.meshes} == {str(pkg / "meshes" / "tet.stl")}
    robot = load_robot(path)
    assert robot.mj_model.ngeom == 4  # the meshes are there (for contacts) ...
    _agree_with_pinocchio_urdf(path)  # ... and the masses are the <inertial>s all the same


def test_unreadable_meshes_are_dropped_and_reported(tmp_path):
    geometry = ('<collision><geometry><mesh filename="package://nowhere/meshes/x.stl"/></geometry>'
                '</collision><collision><geometry><mesh filename="../meshes/y.dae"/></geometry></collision>')
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "y.dae").write_text("<COLLADA/>")
    (tmp_path / "urdf").mkdir()
    path = tmp_path / "urdf" / "arm3.urdf"
    path.write_text(arm_urdf(geometry))
    spec = load_spec(path)
    notes = spec_notes(spec)
    assert len(notes) == 2
    assert "package://nowhere/meshes/x.stl" in notes[0] and "not found" in notes[0]
    assert ".dae" in notes[1] and "does not read" in notes[1]
    assert load_robot(path).mj_model.ngeom == 0
    _agree_with_pinocchio_urdf(path)


def test_link_without_inertial_is_massless_as_in_the_urdf(tmp_path):
    geometry = '<collision><geometry><box size="0.3 0.3 0.3"/></geometry></collision>'
    text = arm_urdf().replace('<link name="hand">', '<link name="tool"><collision><geometry>'
                              f'{geometry[len("<collision><geometry>"):-len("</geometry></collision>")]}'
                              '</geometry></collision></link>\n  <link name="hand">')
    text = text.replace("</robot>", '  <joint name="tool_weld" type="fixed"><parent link="hand"/>'
                        '<child link="tool"/><origin xyz="0 0 0.1"/></joint>\n</robot>')
    path = tmp_path / "tool.urdf"
    path.write_text(text)
    robot = load_robot(path)
    # MuJoCo's default would give the 0.3 m box a mass of 27 kg (water density)
    assert robot.mj_model.body_mass.sum() == pytest.approx(1.5 + 1.0 + 0.5)
    _agree_with_pinocchio_urdf(path)


def test_urdf_errors_are_one_line(tmp_path, capsys):
    assert main(["identify", "--model", str(tmp_path / "none.urdf"), "--data", "x.npz"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "none.urdf: URDF file not found" in err
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(ModelError, match="bad.urdf"):
        load_robot(bad)


def test_erd_missing_package_says_how_to_install(monkeypatch):
    import robolearn.urdf as urdf

    def absent(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(urdf.metadata, "distribution", absent)
    with pytest.raises(ModelError, match=r"pip install 'robolearn\[robots\]'"):
        load_robot("erd:panda")


@needs_erd
@pytest.mark.parametrize("name", ["erd:panda", "erd:ur5"])
def test_erd_urdfs_match_pinocchios_urdf_parser(name):
    _agree_with_pinocchio_urdf(name)


@needs_erd
def test_erd_names_and_errors():
    from robolearn.urdf import erd_models, erd_path

    names = erd_models()
    assert "panda" in names and "ur5_robot" in names
    assert erd_path("ur5") == erd_path("erd:ur_description/ur5_robot")
    with pytest.raises(ModelError, match="ambiguous: erd:anymal_b_simple_description/anymal"):
        erd_path("anymal")
    with pytest.raises(ModelError, match="no URDF erd:nosuch"):
        erd_path("erd:nosuch")


@needs_erd
def test_erd_ur5_simulate_and_identify_truth_cli(tmp_path, capsys):
    out = tmp_path / "ur5.npz"
    assert main(["simulate", "--model", "erd:ur5", "--samples", "1500", "--seed", "1",
                 "--out", str(out), "-q"]) == 0
    capsys.readouterr()
    assert main(["identify", "--model", "erd:ur5", "--data", str(out), "--truth", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["truth"]["relative_base_error"] < 1e-8
    assert len(res["base_parameters"]) == 36  # the UR5's inertial base parameters (FIGAROH: 36)
