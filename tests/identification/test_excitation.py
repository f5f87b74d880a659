"""The excitation design (issue 18: excitation that finishes): exact gradients, exact limits,
the UR5e study on the optimised trajectory."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from robolearn.cli import main
from robolearn.dataset import save_dataset
from robolearn.identification import TorqueRegressor, base_parameters
from robolearn.identification.excitation import (
    FourierTrajectory,
    JointForces,
    LogCondition,
    _linear_maps,
    extrema,
    optimize_excitation,
    torque_limits,
    track,
)

#: Two links with armature, damping and a force limit: every column kind the design uses.
ARM2 = """<mujoco><compiler angle="radian"/><worldbody>
  <body name="l1"><joint name="j1" axis="0 1 0" range="-1.5 1.5" armature="0.02" damping="0.4"/>
    <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.03" mass="1"/>
    <body name="l2" pos="0.5 0 0"><joint name="j2" axis="0 0.6 0.8" range="-1.5 1.5" armature="0.01"
      damping="0.1"/><geom type="capsule" fromto="0 0 0 0.4 0.1 0" size="0.03" mass="0.7"/>
    </body></body></worldbody>
  <actuator><motor joint="j1" forcerange="-20 20"/><motor joint="j2" forcerange="-6 6"/></actuator>
</mujoco>"""


def _setup(model, K=3, N=24):
    reg = TorqueRegressor(model)
    n = reg.n_joints
    maps = _linear_maps(n, K, 0.5, np.arange(N) / (0.5 * N))
    x = np.random.default_rng(3).standard_normal(n + 2 * n * K) * 0.4
    return reg, maps, N, x


@pytest.mark.parametrize("model", ["pend2d", "spinbot", "arm2"])
def test_log_condition_gradient_is_the_finite_difference_one(model):
    reg, maps, N, x = _setup(mujoco.MjSpec.from_string(ARM2) if model == "arm2" else model)
    objective = LogCondition(reg, base_parameters(reg), maps, N)
    f, grad = objective(x)
    h = 1e-4  # the value comes from the Gram matrix's eigenvalues: round-off ~ 1e-16 cond^2
    fd = np.array([(objective(x + h * e)[0] - objective(x - h * e)[0]) / (2 * h) for e in np.eye(x.size)])
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    # and the value is the log condition number of the stacked base regressor
    q, dq, ddq = objective.states(x)
    W = base_parameters(reg).columns(reg(q, dq, ddq)).reshape(-1, objective.base.n_base)
    assert f == pytest.approx(np.log(np.linalg.cond(W)), rel=1e-8)


def test_joint_forces_and_their_jacobian():
    reg, maps, N, x = _setup(mujoco.MjSpec.from_string(ARM2))
    forces = JointForces(reg, maps, N)
    q, dq, ddq = ((A @ x).reshape(N, 2) for A in maps)
    reg.robot.mj_model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)  # no limits
    np.testing.assert_allclose(forces.value(x), reg.robot.mj_inverse(q, dq, ddq).ravel(), atol=1e-10)
    h = 1e-6
    fd = np.column_stack([(forces.value(x + h * e) - forces.value(x - h * e)) / (2 * h)
                          for e in np.eye(x.size)])
    np.testing.assert_allclose(forces.jacobian(x), fd, atol=1e-6 * np.abs(fd).max())


def test_design_keeps_every_limit_between_grid_points():
    reg = TorqueRegressor(mujoco.MjSpec.from_string(ARM2))
    res = optimize_excitation(reg, seed=0, harmonics=3, n_starts=1, max_iter=30)
    assert res.condition_number < res.initial_condition_number
    t = np.linspace(0, res.trajectory.period, 5001)  # far finer than the optimiser's grid
    q, dq, ddq = res.trajectory(t)
    lim = res.limits
    assert np.all(q >= lim.q[:, 0] - 1e-9) and np.all(q <= lim.q[:, 1] + 1e-9)
    assert np.all(np.abs(dq) <= lim.dq + 1e-9) and np.all(np.abs(ddq) <= lim.ddq + 1e-9)
    u = reg(q, dq, ddq) @ reg.true_parameters()
    assert np.all(np.abs(u).max(axis=0) <= torque_limits(reg.robot) * (1 + 1e-3))
    assert 0.5 < res.max_force_ratio <= 1.0  # the forces are used, not left idle


def test_extrema_are_those_of_the_continuous_trajectory():
    n, K, f = 3, 6, 0.25
    x = np.random.default_rng(5).standard_normal(n + 2 * n * K)
    traj = FourierTrajectory.from_vector(x, n, K, f)
    dense = traj(np.linspace(0, traj.period, 200_001))  # spacing 2e-5 s
    for order, v in enumerate((dense[0] - traj.q0, dense[1], dense[2])):
        lo, hi = extrema(x, n, K, f, order, 50)  # from a grid of 96 instants
        # never inside the dense samples' range, and no further out than their spacing allows
        assert np.all(lo <= v.min(0) + 1e-12) and np.all(hi >= v.max(0) - 1e-12)
        np.testing.assert_allclose(lo, v.min(0), rtol=0, atol=1e-8 * np.abs(v).max())
        np.testing.assert_allclose(hi, v.max(0), rtol=0, atol=1e-8 * np.abs(v).max())


@pytest.mark.slow
def test_ur5e_study_on_the_optimised_excitation_reaches_base_error_5e2(tmp_path, capsys):
    """Issue 18: the UR5e, 5000 samples tracking the default design, noise on q, dq, ddq
    (the identification study's levels) and 0.1 N m on u; ``identify --truth``."""
    from benchmarks.bench_identification import UR5E_STUDY_NOISE
    from robolearn.simulate import Noise

    reg = TorqueRegressor("menagerie/ur5e")
    res = optimize_excitation(reg, seed=0)
    q, dq, ddq = res.trajectory(np.linspace(0, res.trajectory.period, 20_001))
    lim = res.limits
    assert np.all(q >= lim.q[:, 0] - 1e-9) and np.all(q <= lim.q[:, 1] + 1e-9)
    assert np.all(np.abs(dq) <= lim.dq + 1e-9) and np.all(np.abs(ddq) <= lim.ddq + 1e-9)
    u = reg(q, dq, ddq) @ reg.true_parameters()
    assert np.all(np.abs(u).max(axis=0) <= torque_limits(reg.robot) * (1 + 1e-3))
    ds = track("menagerie/ur5e", res.trajectory, 5000, seed=0, noise=Noise(**UR5E_STUDY_NOISE))
    save_dataset(ds, tmp_path / "ur5e.npz")
    assert main(["identify", "--model", "menagerie/ur5e", "--data", str(tmp_path / "ur5e.npz"),
                 "--truth", "--json", "-q"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["truth"]["relative_base_error"] < 0.05
