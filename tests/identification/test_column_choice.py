"""Real data choose their columns by validation; ``--torque-side`` (issue 27 item 1)."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from robolearn.cli import main
from robolearn.dataset import save_dataset
from robolearn.errors import ParameterError
from robolearn.identification import identify
from robolearn.identification.column_choice import MIN_GAIN, choose_columns
from robolearn.simulate import Noise, SimulationConfig, simulate

ARM2 = """<mujoco><compiler angle="radian"/><worldbody>
  <body name="l1"><joint name="j1" axis="0 1 0" range="-2 2" armature="0.3"/>
    <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.03" mass="1"/>
    <body name="l2" pos="0.5 0 0"><joint name="j2" axis="0 1 0" range="-2 2" armature="0.2"/>
      <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03" mass="0.7"/>
    </body></body></worldbody>
</mujoco>"""


@pytest.fixture(scope="module")
def rough():
    """A 'robot' log: smooth Coulomb friction and torque offsets the file does not declare."""
    ds = simulate("pend2d", SimulationConfig(2000, seed=4, passive={"tanh(0.05)": 0.4},
                                             noise=Noise(u=0.01)))
    return ds.replace(metadata={"source": "robot"}, u=ds.u + np.array([0.3, -0.2]))


def test_real_data_get_the_columns_that_validate(rough):
    found = identify("pend2d", rough, holdout=0.3)
    choice = found.summary["column_choice"]
    assert found.summary["columns"] == choice["columns"] == "tanh(0.05),offsets"
    assert "columns chosen by validation" in choice["reason"] and "tanh(0.05)" in choice["reason"]
    assert not any("columns chosen" in w for w in found.warnings)  # information, not a warning
    # every step paid for itself, and the fit beats the file's own columns on held-out data
    assert all(s["after"] <= (1 - MIN_GAIN) * s["before"] for s in choice["steps"])
    plain = identify("pend2d", rough, holdout=0.3, viscous=False)  # a switch: no choice
    assert "column_choice" not in plain.summary
    assert np.mean(list(found.summary["heldout_nmse"].values())) < \
        0.01 * np.mean(list(plain.summary["heldout_nmse"].values()))
    assert found.summary["base_parameters"]["u0_j1"] == pytest.approx(0.3, abs=0.01)


def test_simulated_data_keep_the_files_columns(rough):
    sim = rough.replace(metadata={"source": "simulation"})
    found = identify("pend2d", sim)
    assert "column_choice" not in found.summary and found.summary["columns"] == "none"


def test_a_link_side_sensor_never_gets_armature():
    spec = mujoco.MjSpec.from_string(ARM2)
    ds = simulate(spec, SimulationConfig(1500, seed=3))
    real = ds.replace(metadata={"source": "robot"})
    motor = identify(mujoco.MjSpec.from_string(ARM2), real)
    assert motor.summary["regressor_columns"]["armature"]  # the rotor inertia is in these torques
    link = identify(mujoco.MjSpec.from_string(ARM2), real, torque_side="link")
    assert not link.summary["regressor_columns"]["armature"]
    assert "armature not tried (link-side torque)" in link.summary["column_choice"]["reason"]
    # simulated data: the file's armature columns, unless the sensor is on the link side
    assert identify(mujoco.MjSpec.from_string(ARM2), ds).summary["regressor_columns"]["armature"]
    assert not identify(mujoco.MjSpec.from_string(ARM2), ds,
                        torque_side="link").summary["regressor_columns"]["armature"]
    with pytest.raises(ParameterError, match="torque_side"):
        identify("pend2d", ds, torque_side="wrist")


def test_pure_noise_adds_no_column():
    rng = np.random.default_rng(0)
    ds = simulate("pend2d", SimulationConfig(1500, seed=6))
    choice = choose_columns("pend2d", ds.X, ds.u + rng.normal(0, 0.05, ds.u.shape))
    assert choice.columns.spec() == "none" and not choice.steps
    assert "none beyond the inertial ones" in choice.reason


def test_the_cli_takes_the_torque_side(tmp_path, capsys):
    spec = mujoco.MjSpec.from_string(ARM2)
    ds = simulate(spec, SimulationConfig(600, seed=1))
    model = tmp_path / "arm2.xml"
    model.write_text(ARM2)
    path = save_dataset(ds, tmp_path / "d.npz")
    assert main(["identify", "--model", str(model), "--data", str(path), "--torque-side", "link",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["regressor_columns"]["armature"] is False
    real = save_dataset(ds.replace(metadata={"source": "robot"}), tmp_path / "r.npz")
    assert main(["identify", "--model", str(model), "--data", str(real), "--json"]) == 0
    captured = capsys.readouterr()
    assert "note: columns chosen by validation" in captured.err
    assert json.loads(captured.out)["column_choice"]["columns"] == "armature"
