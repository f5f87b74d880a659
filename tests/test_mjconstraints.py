"""Dry friction read from MuJoCo's constraint rows (robolearn.mjconstraints)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robolearn.mjconstraints import constraint_forces, friction_rows

FC = 0.5
HINGE = f"""<mujoco><option integrator="implicitfast"/><worldbody><body>
  <joint name="j" type="hinge" axis="0 1 0" frictionloss="{FC}" damping="0.3" armature="0.01"/>
  <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/>
  <body pos="0.3 0 0"><joint name="k" type="hinge" axis="0 1 0" range="-0.5 0.5"/>
  <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" mass="0.5"/></body>
</body></worldbody><actuator><motor joint="j"/><motor joint="k"/></actuator></mujoco>"""


@pytest.fixture(scope="module")
def model():
    m = mujoco.MjModel.from_xml_string(HINGE)
    m.opt.gravity[:] = 0.0  # only the applied torque and friction act
    return m


def _forward(model, qvel, ctrl, qpos=(0.0, 0.0)):
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:], data.ctrl[:] = qpos, qvel, ctrl
    mujoco.mj_forward(model, data)
    return data


def test_sliding_joint_feels_exactly_minus_fc_sign_dq(model):
    for v in (0.8, -2.0):
        data = _forward(model, (v, 0.0), (0.1, 0.0))
        force, sliding = friction_rows(model, data)
        assert sliding[0] and force[0] == pytest.approx(-FC * np.sign(v), rel=1e-12)
        # the joint without frictionloss has no row: no force, counted as sliding
        assert force[1] == 0.0 and sliding[1]


def test_joint_at_rest_under_a_small_torque_sticks(model):
    data = _forward(model, (0.0, 0.0), (0.2, 0.0))  # 0.2 < Fc: friction holds it (softly)
    force, sliding = friction_rows(model, data)
    assert not sliding[0] and 0 < -force[0] < FC


def test_large_torque_against_a_slow_motion_saturates_along_it(model):
    # moving at +1e-3 rad/s, a torque of -5 N m reverses it within the step: the solver's
    # constraint velocity is negative, so the saturated force points along +dq
    data = _forward(model, (1e-3, 0.0), (-5.0, 0.0))
    force, sliding = friction_rows(model, data)
    assert force[0] == pytest.approx(FC, rel=1e-9) and not sliding[0]


def test_constraint_forces_split_friction_from_limits(model):
    qpos = np.array([[0.0, 0.0], [0.0, 0.6]])  # the second sample sits beyond k's range
    qvel = np.array([[1.0, 0.0], [1.0, 0.0]])
    spec = int(mujoco.mjtState.mjSTATE_QPOS | mujoco.mjtState.mjSTATE_QVEL)
    out = constraint_forces(model, np.hstack([qpos, qvel]), np.zeros((2, 2)), spec=spec)
    np.testing.assert_array_equal(out.sliding, [[True, True], [True, True]])
    np.testing.assert_allclose(out.friction[:, 0], -FC, rtol=1e-12)
    assert out.other[0].tolist() == [0.0, 0.0] and out.other[1, 1] < 0  # the limit pushes k back
    assert out.sticking.tolist() == [False, False]
    # qacc is mj_forward's: mj_inverse with it returns the applied (zero) forces exactly
    data = mujoco.MjData(model)
    for k in range(2):
        data.qpos[:], data.qvel[:], data.qacc[:] = qpos[k], qvel[k], out.qacc[k]
        mujoco.mj_inverse(model, data)
        np.testing.assert_allclose(data.qfrc_inverse, 0.0, atol=1e-10)
