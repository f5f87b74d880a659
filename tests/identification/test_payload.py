"""Payload identification on the UR5e's last link (``robolearn.identification.payload``).

The payload: a rigid body of 1.3 kg fixed to ``wrist_3_link`` at a tilted pose, its centre
of mass and principal axes off that pose, principal moments 0.004 / 0.006 / 0.005 kg m^2.
Data: :func:`exact_dataset` of the arm with the payload (MuJoCo's ``mj_inverse`` at random
in-range states, constraints off), so the payload torques are exact.
"""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from robolearn.cli import main
from robolearn.dataset import save_dataset
from robolearn.errors import ModelError, ParameterError
from robolearn.identification import OLS, load_robot
from robolearn.identification.metrics import relative_error
from robolearn.identification.payload import (
    body_placement,
    consistent,
    frame_map,
    identify_payload,
    payload_parameters,
    payload_regressor,
)
from robolearn.identification.truth import exact_dataset
from robolearn.mjcf import load_spec

ARM, BODY = "menagerie/ur5e", "wrist_3_link"
POS, QUAT = [0.01, 0.12, 0.03], [0.9, 0.1, -0.2, 0.3]
IPOS, IQUAT, DIAG = [0.02, -0.01, 0.04], [0.8, 0.3, 0.1, -0.2], [0.004, 0.006, 0.005]


def _pose(pos, quat) -> pin.SE3:
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, np.asarray(quat, float) / np.linalg.norm(quat))
    return pin.SE3(rot.reshape(3, 3), np.asarray(pos, float))


def _with_payload(mass: float = 1.3, diag=DIAG):
    spec = load_spec(ARM)
    p = spec.body(BODY).add_body(name="payload", pos=POS, quat=QUAT)
    p.mass, p.ipos, p.iquat, p.inertia, p.explicitinertial = mass, IPOS, IQUAT, diag, True
    # the truth in the body frame, from the definition (Pinocchio's inertia algebra)
    truth = (_pose(POS, QUAT) * _pose(IPOS, IQUAT)).act(
        pin.Inertia(mass, np.zeros(3), np.diag(diag))).toDynamicParameters()
    return spec, truth


@pytest.fixture(scope="module")
def loaded():
    spec, truth = _with_payload()
    return exact_dataset(spec, 400, seed=0), truth


def test_frame_map_is_pinocchios_inertia_transformation():
    rng = np.random.default_rng(0)
    for _ in range(5):
        inertia = pin.Inertia.Random()
        pose = pin.SE3.Random()
        np.testing.assert_allclose(frame_map(pose) @ inertia.toDynamicParameters(),
                                   pose.act(inertia).toDynamicParameters(), rtol=0, atol=1e-12)
    phi = payload_parameters(2.0, rng.normal(size=3), np.diag([0.1, 0.2, 0.25]))
    assert consistent(phi) and not consistent(phi * np.r_[1, 1, 1, 1, -1, 1, 1, 1, 1, 1])


def test_payload_regressor_is_the_torque_of_the_payload(loaded):
    ds, truth = loaded
    arm = load_robot(ARM)
    m = arm.mj_model
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    u_arm = arm.mj_inverse(ds.q, ds.dq, ds.ddq)
    Y = payload_regressor(arm, BODY, ds.q, ds.dq, ds.ddq)
    np.testing.assert_allclose(Y @ truth, ds.u - u_arm, rtol=0, atol=1e-9)
    joint, _ = body_placement(arm, BODY)
    assert joint == 6


@pytest.mark.parametrize("method", ["ols", "physical"])
def test_payload_recovered_exactly_with_the_arm_from_its_file(loaded, method):
    ds, truth = loaded
    fit = identify_payload(ARM, BODY, ds.X, ds.u, method=method)
    np.testing.assert_allclose(fit.parameters, truth, rtol=0, atol=1e-8)
    assert fit.identified.all() and fit.arm == "model"
    assert fit.mass == pytest.approx(1.3, abs=1e-8)
    out = fit.to_dict()
    assert out["unidentified"] == [] and json.loads(json.dumps(out))["body"] == BODY
    np.testing.assert_allclose(out["com"], truth[1:4] / 1.3, atol=1e-8)


def test_payload_recovered_exactly_with_the_arm_identified(loaded):
    ds, truth = loaded
    without = exact_dataset(ARM, 600, seed=1)
    arm = OLS(ARM).fit(without.X, without.u)
    fit = identify_payload(arm, BODY, ds.X, ds.u)
    np.testing.assert_allclose(fit.parameters, truth, rtol=0, atol=1e-8)
    assert fit.arm == "OLS"


def test_payload_with_noise_within_the_stated_error():
    """Torque noise sigma 1 N m (0.4 % / 6 % of the joints' torque spread of ~227 / ~17 N m),
    2000 samples: parameters within 1.5 % (measured 0.69 %), mass within 10 g (measured 4.7 g),
    and the standard errors of the right size."""
    spec, truth = _with_payload()
    ds = exact_dataset(spec, 2000, seed=0)
    U = ds.u + np.random.default_rng(3).normal(0.0, 1.0, ds.u.shape)
    fit = identify_payload(ARM, BODY, ds.X, U)
    assert relative_error(fit.parameters, truth) < 0.015
    assert abs(fit.mass - 1.3) < 0.01
    assert np.all(np.abs(fit.parameters - truth) < 5 * fit.std_errors)


def test_physical_variant_is_consistent_where_least_squares_is_not():
    """A light, small payload (50 g, 1e-6 kg m^2) under heavy noise: least squares returns a
    non-physical inertia; the SDP a consistent one, at a slightly larger residual."""
    spec, _ = _with_payload(mass=0.05, diag=[1e-6, 1e-6, 1e-6])
    ds = exact_dataset(spec, 300, seed=0)
    U = ds.u + np.random.default_rng(4).normal(0.0, 2.0, ds.u.shape)
    ols = identify_payload(ARM, BODY, ds.X, U)
    phys = identify_payload(ARM, BODY, ds.X, U, method="physical")
    assert not consistent(ols.parameters) and consistent(phys.parameters, tol=1e-9)
    assert np.mean(phys.nmse) >= np.mean(ols.nmse) - 1e-12
    assert phys.mass >= 0


def test_payload_errors(loaded):
    ds, _ = loaded
    with pytest.raises(ModelError, match="no body 'gripper'"):
        identify_payload(ARM, "gripper", ds.X, ds.u)
    with pytest.raises(ModelError, match="fixed to the world"):
        identify_payload(ARM, "base", ds.X, ds.u)
    with pytest.raises(ParameterError, match="method: unknown 'wls'"):
        identify_payload(ARM, BODY, ds.X, ds.u, method="wls")
    with pytest.raises(ParameterError, match="not fitted"):
        identify_payload(OLS(ARM), BODY, ds.X, ds.u)
    with pytest.raises(ParameterError, match="X: expected shape"):
        identify_payload(ARM, BODY, ds.X[:, :5], ds.u)


def test_identify_payload_cli(loaded, tmp_path, capsys):
    ds, truth = loaded
    save_dataset(ds, tmp_path / "with.npz")
    assert main(["identify", "--model", ARM, "--data", str(tmp_path / "with.npz"),
                 "--payload", BODY, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(list(out["payload"]["parameters"].values()), truth, atol=1e-8)
    save_dataset(exact_dataset(ARM, 600, seed=1), tmp_path / "without.npz")
    assert main(["identify", "--model", ARM, "--data", str(tmp_path / "with.npz"), "--payload", BODY,
                 "--arm-data", str(tmp_path / "without.npz")]) == 0
    text = capsys.readouterr().out
    assert "payload on wrist_3_link" in text and "mass 1.3" in text
