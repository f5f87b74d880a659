"""One column set (issue 28 item 2) and smooth friction (issue 27 item 2): the regressor's
per-joint terms, their derivatives, passive friction simulated and identified back."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from robolearn.cli import main
from robolearn.columns import (
    TERMS,
    ColumnSet,
    Coulomb,
    PassiveFriction,
    SigmoidCoulomb,
    Stribeck,
    TanhCoulomb,
    Viscous,
)
from robolearn.dataset import save_dataset
from robolearn.errors import ParameterError
from robolearn.identification import OLS, TorqueRegressor, base_parameters, identify, random_states
from robolearn.identification.excitation import JointForces, LogCondition, _linear_maps
from robolearn.simulate import SimulationConfig, simulate

SMOOTH = [TanhCoulomb(0.05), SigmoidCoulomb(0.03), Stribeck(0.2), Stribeck(0.2, 0.02)]


def test_a_spec_reads_back_and_sorts_its_terms():
    cs = ColumnSet.parse("offsets, tanh(0.05), viscous ,armature")
    assert cs.spec() == "armature,viscous,tanh(0.05),offsets"
    assert ColumnSet.parse(cs.spec()) == cs
    assert ColumnSet.parse("stribeck(0.1, 0.01)").terms == (Stribeck(0.1, 0.01),)
    assert ColumnSet.parse("none") == ColumnSet.parse("") == ColumnSet()
    assert cs.flags() == {"armature": True, "viscous": True, "coulomb": True, "offsets": True}
    assert cs.names(["a", "b"]) == ["Ia_a", "Ia_b", "Fv_a", "Fv_b", "Fc_a", "Fc_b", "u0_a", "u0_b"]
    assert cs.with_term(Coulomb()).term("coulomb") == Coulomb()
    assert "coulomb" not in cs.without("coulomb")


@pytest.mark.parametrize("spec, match", [
    ("tanh(0.05),coulomb", "two terms fill the coulomb slot"),
    ("friction", "unknown column term"),
    ("tanh(-1)", "velocity"),
    ("tanh(0)", "velocity"),
    ("tanh(x)", "numbers"),
    ("viscous(1)", "wrong number of arguments"),
])
def test_bad_specs_are_named_errors(spec, match):
    with pytest.raises(ParameterError, match=match):
        ColumnSet.parse(spec)


def test_columns_and_the_switches_are_not_mixed():
    with pytest.raises(ParameterError, match="either columns or"):
        TorqueRegressor("pend2d", columns="viscous", coulomb=True)


@pytest.mark.parametrize("model", ["spinbot", "pend2d", "menagerie/ur5e"])
def test_the_default_flags_are_a_column_set_with_bitwise_the_same_regressor(model):
    reg = TorqueRegressor(model)
    same = TorqueRegressor(model, columns=reg.columns.spec())
    assert same.names == reg.names and same.columns == reg.columns
    q, dq, ddq = random_states(reg.robot, 50, 4)
    assert np.array_equal(same(q, dq, ddq), reg(q, dq, ddq))
    assert np.array_equal(same.true_parameters(), reg.true_parameters())


@pytest.mark.parametrize("term", [Viscous(), *SMOOTH, TERMS["armature"](), TERMS["offsets"]()],
                         ids=lambda t: t.spec())
def test_each_terms_derivatives_are_the_finite_difference_ones(term):
    rng = np.random.default_rng(0)
    dq = rng.uniform(-0.6, 0.6, (200, 3))
    dq = np.where(np.abs(dq) < 1e-3, 1e-3, dq)  # the sign forms are not differentiable at 0
    ddq = rng.standard_normal((200, 3))
    h = 1e-7
    fd = (term.feature(dq + h, ddq) - term.feature(dq - h, ddq)) / (2 * h)
    np.testing.assert_allclose(term.d_dq(dq), fd, rtol=1e-5, atol=1e-6)
    fa = (term.feature(dq, ddq + h) - term.feature(dq, ddq - h)) / (2 * h)
    np.testing.assert_allclose(term.d_ddq(dq), fa, rtol=1e-6, atol=1e-6)


def test_smooth_coulomb_forms_approach_the_sign_and_stribeck_fades():
    dq = np.array([[-5.0, -0.05, 0.0, 0.05, 5.0]])
    t = TanhCoulomb(0.05).feature(dq, dq)
    np.testing.assert_allclose(t, [[-1, -np.tanh(1), 0, np.tanh(1), 1]], atol=1e-12)
    s = SigmoidCoulomb(0.05).feature(dq, dq)
    np.testing.assert_allclose(s, [[-5 / np.hypot(5, 0.05), -1 / np.sqrt(2), 0, 1 / np.sqrt(2),
                                    5 / np.hypot(5, 0.05)]])
    st = Stribeck(0.2).feature(dq, dq)
    assert st[0, 2] == 0 and abs(st[0, 4]) < 1e-200
    assert st[0, 3] == pytest.approx(np.exp(-(0.05 / 0.2) ** 2))


def test_a_smooth_column_enters_the_regressor_on_its_joints_diagonal():
    reg = TorqueRegressor("pend2d", columns="viscous,tanh(0.1)")
    assert reg.names[-4:] == ["Fv_j1", "Fv_j2", "Fc_j1", "Fc_j2"]
    q, dq, ddq = random_states(reg.robot, 30, 1)
    Y = reg(q, dq, ddq)
    np.testing.assert_array_equal(Y[:, :, -2:], np.tanh(dq / 0.1)[:, :, None] * np.eye(2))
    assert reg.coulomb and reg.viscous and not reg.armature and reg.n_offsets == 0


def test_plausibility_names_a_negative_smooth_friction():
    from robolearn.identification.plausibility import violations

    reg = TorqueRegressor("pend2d", columns="stribeck(0.1)")
    pi = np.concatenate([reg.robot.inertial_parameters(), [0.2, -0.3]])
    assert violations(reg, pi) == ["joint j2: negative Stribeck friction -0.3"]


@pytest.mark.parametrize("passive", [
    {"tanh(0.05)": 0.4, "viscous": 0.3},
    {"sigmoid(0.03)": [0.2, 0.35]},
    {"stribeck(0.2, 0.02)": 0.5, "tanh(0.02)": 0.25},
], ids=["tanh", "sigmoid", "stribeck"])
def test_simulated_passive_friction_is_identified_back(passive):
    ds = simulate("pend2d", SimulationConfig(1500, seed=2, passive=passive))
    recorded = ds.metadata["passive_friction"]
    assert [e["term"] for e in recorded] == [PassiveFriction(passive).terms[k][0].spec()
                                             for k in range(len(passive))]
    res = identify("pend2d", ds, truth=True)
    assert res.summary["truth"]["relative_base_error"] < 1e-6
    for term, value in passive.items():
        cs = ColumnSet.parse(term)
        assert cs.terms[0].spec() in res.summary["columns"]
        for name, v in zip(cs.names(["j1", "j2"]), np.broadcast_to(value, 2), strict=True):
            assert res.summary["truth"]["estimate"][name] == pytest.approx(v, rel=1e-6)
    # without the friction's columns the same data are not explained
    res = identify("pend2d", ds, columns="none")
    assert max(res.summary["nmse"].values()) > 1e-4


def test_passive_friction_needs_a_smooth_dissipative_term():
    with pytest.raises(ParameterError, match="not a smooth function"):
        PassiveFriction({"coulomb": 0.3})
    with pytest.raises(ParameterError, match=">= 0"):
        PassiveFriction({"tanh(0.1)": -0.3})
    with pytest.raises(ParameterError, match="passive"):
        SimulationConfig(100, passive="tanh")
    with pytest.raises(ParameterError, match="3 coefficients for 2 joints"):
        simulate("pend2d", SimulationConfig(100, passive={"tanh(0.1)": [1, 2, 3]}))


def test_a_data_set_without_passive_friction_is_unchanged():
    plain = simulate("pend2d", SimulationConfig(200, seed=5))
    empty = simulate("pend2d", SimulationConfig(200, seed=5, passive={}))
    assert "passive_friction" not in plain.metadata
    for a, b in zip((plain.q, plain.dq, plain.ddq, plain.u), (empty.q, empty.dq, empty.ddq, empty.u),
                    strict=True):
        assert np.array_equal(a, b)


ARM2 = """<mujoco><compiler angle="radian"/><worldbody>
  <body name="l1"><joint name="j1" axis="0 1 0" range="-1.5 1.5" armature="0.02" damping="0.4"
    frictionloss="0.3"/><geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.03" mass="1"/>
    <body name="l2" pos="0.5 0 0"><joint name="j2" axis="0 0.6 0.8" range="-1.5 1.5" armature="0.01"
      damping="0.1" frictionloss="0.2"/><geom type="capsule" fromto="0 0 0 0.4 0.1 0" size="0.03"
      mass="0.7"/></body></body></worldbody>
</mujoco>"""


@pytest.mark.parametrize("spec", ["armature,viscous,tanh(0.3)", "armature,sigmoid(0.2),stribeck(0.5, 0.1)"])
def test_the_excitation_design_knows_smooth_columns(spec):
    reg = TorqueRegressor(mujoco.MjSpec.from_string(ARM2), columns=spec)
    n, K, N = 2, 3, 24
    maps = _linear_maps(n, K, 0.5, np.arange(N) / (0.5 * N))
    x = np.random.default_rng(3).standard_normal(n + 2 * n * K) * 0.4
    forces = JointForces(reg, maps, N)
    q, dq, ddq = ((A @ x).reshape(N, n) for A in maps)
    np.testing.assert_allclose(forces.value(x).reshape(N, n), reg(q, dq, ddq) @ reg.true_parameters(),
                               atol=1e-10)
    h = 1e-6
    fd = np.column_stack([(forces.value(x + h * e) - forces.value(x - h * e)) / (2 * h)
                          for e in np.eye(x.size)])
    np.testing.assert_allclose(forces.jacobian(x), fd, atol=1e-6 * np.abs(fd).max())
    objective = LogCondition(reg, base_parameters(reg), maps, N)
    _, grad = objective(x)
    h = 1e-4
    fd = np.array([(objective(x + h * e)[0] - objective(x - h * e)[0]) / (2 * h) for e in np.eye(x.size)])
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_estimators_take_the_column_set_and_clone_it():
    from sklearn.base import clone

    ds = simulate("pend2d", SimulationConfig(600, seed=1, passive={"tanh(0.05)": 0.4}))
    est = OLS("pend2d", columns=ColumnSet.parse("tanh(0.05)")).fit(ds.X, ds.u)
    assert est.regressor_.names[-2:] == ["Fc_j1", "Fc_j2"]
    np.testing.assert_allclose(est.base_parameter_dict()["Fc_j1"], 0.4, rtol=1e-8)
    assert clone(est).get_params() == est.get_params()


def test_the_cli_takes_a_column_spec(tmp_path, capsys):
    ds = simulate("pend2d", SimulationConfig(600, seed=1, passive={"tanh(0.05)": 0.4}))
    path = save_dataset(ds, tmp_path / "d.npz")
    assert main(["identify", "--model", "pend2d", "--data", str(path), "--columns", "viscous,tanh(0.05)",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["columns"] == "viscous,tanh(0.05)"
    assert out["regressor_columns"] == {"armature": False, "viscous": True, "coulomb": True,
                                        "offsets": False}
    assert out["base_parameters"]["Fc_j2"] == pytest.approx(0.4, rel=1e-8)
    assert main(["identify", "--model", "pend2d", "--data", str(path), "--columns", "tanh(0)"]) == 2
    assert "--columns" in capsys.readouterr().err
    assert main(["identify", "--model", "pend2d", "--data", str(path), "--columns", "viscous",
                 "--coulomb"]) == 2


def test_a_model_finding_names_the_slots_the_fit_lacks():
    from robolearn.identification.diagnosis import diagnose

    def reason(columns):
        return diagnose(["j1"], np.array([0.5]), columns=columns)[0].reason

    assert "missing armature/coulomb/offsets columns" in reason(ColumnSet.parse("viscous"))
    assert "smooth Coulomb or Stribeck" in reason(ColumnSet.parse("armature,viscous,coulomb,offsets"))
    assert "missing friction/armature columns" in reason(None)


def test_the_excitation_design_conditions_the_fits_columns():
    from robolearn.identification.excitation import optimize_excitation

    spec = "viscous,tanh(0.1)"
    res = optimize_excitation("pend2d", columns=spec, harmonics=2, n_starts=1, max_iter=5, seed=0)
    reg = TorqueRegressor("pend2d", columns=spec)
    q, dq, ddq = res.trajectory.sample(100, 100 * res.trajectory.frequency)
    W = base_parameters(reg).columns(reg(q, dq, ddq)).reshape(-1, base_parameters(reg).n_base)
    assert np.isfinite(res.condition_number) and np.linalg.cond(W) < 1e6
    with pytest.raises(ParameterError, match="columns"):
        optimize_excitation(reg, columns="viscous")
