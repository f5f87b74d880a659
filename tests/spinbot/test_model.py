"""The Spinbot MJCF equals the sheet's closed form, in MuJoCo and in Pinocchio."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robolearn.assets import model_path
from robolearn.spinbot import closed_form_torques, pinocchio_model, spinbot_model, spinbot_spec
from robolearn.spinbot.model import M1, M2, G

finite = st.floats(-3.0, 3.0, allow_nan=False)
state = st.tuples(
    st.floats(-1.0, 1.0), st.floats(-np.pi, np.pi), st.floats(0.1, 1.5),  # q (q3 off the axis)
    finite, finite, finite,  # dq
    st.floats(-20, 20), st.floats(-20, 20), st.floats(-20, 20),  # ddq
)
params = st.tuples(st.floats(0.1, 5.0), st.floats(0.1, 5.0), st.floats(0.0, 20.0))


def _rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


@settings(max_examples=60, deadline=None)
@given(s=state, p=params)
def test_mujoco_pinocchio_and_closed_form_agree(s, p):
    q, dq, ddq = (np.array(s[i:i + 3]) for i in (0, 3, 6))
    m1, m2, g = p
    model = spinbot_model(m1, m2, g)
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:], data.qacc[:] = q, dq, ddq
    mujoco.mj_inverse(model, data)
    assert data.nefc == 0  # no limit or other constraint enters the inverse dynamics
    pm = pinocchio_model(m1, m2, g)
    tau_pin = pin.rnea(pm, pm.createData(), q, dq, ddq)
    tau_cf = closed_form_torques(q, dq, ddq, m1, m2, g)
    assert _rel_err(data.qfrc_inverse, tau_cf) <= 1e-6
    assert _rel_err(tau_pin, tau_cf) <= 1e-6
    assert _rel_err(data.qfrc_inverse, tau_pin) <= 1e-9


def test_default_parameters_are_those_of_the_xml():
    model = mujoco.MjModel.from_xml_path(str(model_path("spinbot")))
    assert model.body("carriage").mass[0] == M1
    assert model.body("arm").mass[0] == M2
    assert model.opt.gravity[2] == -G
    # The first joint sits on a direct child of worldbody (Pinocchio ignores a joint-less root).
    assert model.body_parentid[model.jnt_bodyid[0]] == 0


def test_tiny_inertia_bound_holds():
    """The documented deviation from the closed form: below 1e-10 for |ddq| <= 20."""
    model = spinbot_model()
    data = mujoco.MjData(model)
    data.qpos[:] = [0.1, 0.3, 0.5]
    data.qacc[:] = [20.0, 20.0, 20.0]
    mujoco.mj_inverse(model, data)
    cf = closed_form_torques(data.qpos, data.qvel, data.qacc)
    assert np.max(np.abs(data.qfrc_inverse - cf)) < 1e-10


def test_variant_without_editing_xml(tmp_path):
    spec = spinbot_spec(m1=2.0, m2=0.25, g=3.7)
    xml = tmp_path / "variant.xml"
    xml.write_text(spec.to_xml())
    model = mujoco.MjModel.from_xml_path(str(xml))
    assert model.body("carriage").mass[0] == 2.0 and model.body("arm").mass[0] == 0.25
    pm = pin.buildModelFromMJCF(str(xml))
    pm.gravity.linear = np.array([0, 0, -3.7])
    tau = pin.rnea(pm, pm.createData(), np.array([0, 0, 0.5]), np.zeros(3), np.zeros(3))
    assert tau[0] == pytest.approx(2.25 * 3.7, rel=1e-9)


@pytest.mark.parametrize("kwargs", [{"m1": 0.0}, {"m2": -1.0}, {"g": float("nan")}])
def test_invalid_parameters_are_named(kwargs):
    name = next(iter(kwargs))
    with pytest.raises(ValueError, match=f"^{name}: "):
        spinbot_model(**kwargs)
