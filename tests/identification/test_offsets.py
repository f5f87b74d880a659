"""Joint-torque offsets: one constant column per joint (``offsets=True``, ``--offsets``)."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from robolearn.cli import main
from robolearn.dataset import save_dataset
from robolearn.errors import ParameterError
from robolearn.identification import OLS, PhysicalLS, TorqueRegressor, base_parameters, load_robot
from robolearn.identification.truth import compare_to_truth, exact_dataset

OFFSETS = np.array([0.3, -0.2])

_LIFT = """<mujoco model="lift">
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="carriage">
      <joint name="lift" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="2" diaginertia="0.01 0.01 0.01"/>
      <body name="arm" pos="0 0 0.1">
        <joint name="turn" type="hinge" axis="0 0 1"/>
        <inertial pos="0.2 0 0" mass="1" diaginertia="0.001 0.01 0.01"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_offset_columns_are_ones_and_true_value_zero():
    reg = TorqueRegressor("pend2d", offsets=True)
    assert reg.names[-2:] == ["u0_j1", "u0_j2"] and reg.n_offsets == 2
    assert TorqueRegressor("pend2d").n_offsets == 0
    robot = load_robot("pend2d")
    ds = exact_dataset("pend2d", 50, seed=0)
    Y = reg(ds.q, ds.dq, ds.ddq)
    np.testing.assert_array_equal(Y[:, :, -2:], np.broadcast_to(np.eye(2), (50, 2, 2)))
    pi = reg.true_parameters()
    assert np.all(pi[-2:] == 0)
    m = robot.mj_model
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    pi[-2:] = OFFSETS
    np.testing.assert_allclose(Y @ pi, robot.mj_inverse(ds.q, ds.dq, ds.ddq) + OFFSETS, atol=1e-10)
    with pytest.raises(ParameterError, match="offsets"):
        TorqueRegressor("pend2d", offsets="yes")


def test_offsets_in_the_base_parameters():
    """An offset is a base parameter of its own (UR5e: 46 -> 52 base parameters), also on a
    vertical slide whose weight is a constant torque too: its mass column carries the
    acceleration as well, ``m (ddq + g)``, so the two separate on moving data, and only there."""
    assert base_parameters(TorqueRegressor("menagerie/ur5e", offsets=True)).n_base == \
        base_parameters(TorqueRegressor("menagerie/ur5e")).n_base + 6
    spec = mujoco.MjSpec.from_string(_LIFT)
    reg = TorqueRegressor(spec, offsets=True)
    base = base_parameters(reg)
    assert {"u0_lift", "u0_turn"} <= set(base.names)
    static = np.zeros((200, 2))
    q = np.column_stack([np.linspace(-1, 1, 200), np.linspace(-3, 3, 200)])
    W = reg.stacked(q, static, static)  # at rest: the lift's weight and its offset coincide
    from robolearn.identification.base_params import base_parameters_from_matrix

    at_rest = base_parameters_from_matrix(W, reg.names)
    assert "u0_lift" in at_rest.dependent and any(n.startswith("m_carriage") and "u0_lift" in n
                                                  for n in at_rest.names)


@pytest.fixture(scope="module")
def offset_data():
    ds = exact_dataset("pend2d", 400, seed=1)
    return ds.replace(u=ds.u + OFFSETS, metadata={"offset_added": OFFSETS.tolist()})


def test_estimators_recover_offsets(offset_data):
    ds = offset_data
    ols = OLS("pend2d", offsets=True).fit(ds.X, ds.u)
    theta = ols.base_parameter_dict()
    assert theta["u0_j1"] == pytest.approx(0.3, abs=1e-9) and theta["u0_j2"] == pytest.approx(-0.2, abs=1e-9)
    truth = ols.regressor_.true_parameters()
    truth[-2:] = OFFSETS
    assert compare_to_truth(ols, true_parameters=truth)["relative_base_error"] < 1e-9
    # physically consistent fit: friction and armature stay >= 0, an offset may be negative
    phys = PhysicalLS("pend2d", offsets=True).fit(ds.X, ds.u)
    assert phys.parameter_dict()["u0_j2"] == pytest.approx(-0.2, abs=1e-5)
    without = OLS("pend2d").fit(ds.X, ds.u)
    assert max(without.nmse_) > 1e-6 > max(ols.nmse_)


def test_identify_offsets_cli_with_truth(offset_data, tmp_path, capsys):
    save_dataset(offset_data, tmp_path / "d.npz")
    assert main(["identify", "--model", "pend2d", "--data", str(tmp_path / "d.npz"), "--offsets",
                 "--truth", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["regressor_columns"]["offsets"] is True
    assert out["truth"]["relative_base_error"] < 1e-9  # the metadata's offset_added is the truth
    assert out["base_parameters"]["u0_j1"] == pytest.approx(0.3, abs=1e-9)
