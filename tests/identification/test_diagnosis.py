"""The cause a fit's warning names (robolearn.identification.diagnosis), each constructed."""

from __future__ import annotations

import numpy as np
import pytest

from robolearn.identification.diagnosis import (
    COND_WARN,
    diagnose,
    metadata_noise_floor,
    residual_noise_floor,
    warnings_from,
)

JOINTS = ("a", "b")


def test_torque_noise_floor_is_sigma_squared_over_torque_variance():
    rng = np.random.default_rng(0)
    q, dq, ddq = (rng.standard_normal((4000, 2)) for _ in range(3))
    u = 3.0 * ddq
    meta = {"noise": {"q": 0.0, "dq": 0.0, "ddq": 0.0, "u": 0.1}}
    floor = metadata_noise_floor(lambda X: 3.0 * X[:, 4:], q, dq, ddq, u, meta)
    np.testing.assert_allclose(floor, 0.01 / np.var(u, axis=0), rtol=1e-12)


def test_acceleration_noise_propagates_through_the_model():
    rng = np.random.default_rng(1)
    q, dq, ddq = (rng.standard_normal((20000, 2)) for _ in range(3))
    u = 3.0 * ddq
    meta = {"noise": {"q": 0.0, "dq": 0.0, "ddq": 0.2, "u": 0.0}}
    floor = metadata_noise_floor(lambda X: 3.0 * X[:, 4:], q, dq, ddq, u, meta, seed=2)
    np.testing.assert_allclose(floor, (3.0 * 0.2) ** 2 / np.var(u, axis=0), rtol=0.03)
    assert metadata_noise_floor(lambda X: X[:, :2], q, dq, ddq, u, {}) is None


def test_residual_floor_sees_white_noise_not_a_smooth_model_error():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 20, 10000)
    u = np.column_stack([np.sin(t), np.cos(0.7 * t)])
    white = 0.05 * rng.standard_normal(u.shape)
    smooth = 0.3 * np.column_stack([np.sin(0.3 * t), np.sin(0.2 * t)])
    floor = residual_noise_floor(white + smooth, u)
    np.testing.assert_allclose(floor, 0.05**2 / np.var(u, axis=0), rtol=0.05)


def test_at_the_floor_there_is_no_warning():
    found = diagnose(JOINTS, np.array([0.478, 1e-3]), floor=np.array([0.479, 6e-4]),
                     floor_source="metadata", condition_number=10.0)
    assert [f.cause for f in found] == ["noise_floor", "noise_floor"] and warnings_from(found) == []


def test_kept_constraints_are_named():
    meta = {"constraint_contaminated": True, "constraint_samples": 40}
    found = diagnose(JOINTS, np.array([0.2, 1e-12]), floor=np.zeros(2), metadata=meta)
    assert [f.cause for f in found] == ["constraints", "noise_floor"]
    (line,) = warnings_from(found)
    assert "joints a (0.2" in line and "40 samples" in line and "constraint force" in line
    # with the constraint-force channel the constraints are accounted for
    meta["constraint_channel"] = True
    assert diagnose(JOINTS, np.array([0.2, 0.0]), floor=np.zeros(2), metadata=meta)[0].cause == "model"


def test_residual_at_low_speed_is_friction():
    rng = np.random.default_rng(4)
    dq = rng.uniform(-1, 1, (2000, 2))
    residual = 0.01 * rng.standard_normal((2000, 2))
    slow = np.abs(dq[:, 0]) < 0.03
    residual[slow, 0] += 0.5 * np.sign(rng.standard_normal(slow.sum()))
    found = diagnose(JOINTS, np.array([0.3, 1e-12]), floor=np.zeros(2), residual=residual, dq=dq,
                     condition_number=10 * COND_WARN, relative_std_errors={"m_link": 5.0})
    assert [f.cause for f in found] == ["friction", "noise_floor"]
    assert "slow samples" in found[0].reason
    meta = {"friction_samples_kept": 12}
    found = diagnose(JOINTS, np.array([0.3, 1e-12]), floor=np.zeros(2), metadata=meta)
    assert found[0].cause == "friction" and "12 samples" in found[0].reason


@pytest.mark.parametrize("cond", [10.0, 10 * COND_WARN])
def test_poor_excitation_needs_both_conditioning_and_weak_parameters(cond):
    weak = {"m_link2": 0.8, "Izz_link1 + m_link2": 0.3, "mx_link2": 0.01}
    found = diagnose(JOINTS, np.array([11.3, 0.5]), floor=np.array([0.01, 0.01]),
                     floor_source="metadata", condition_number=cond, relative_std_errors=weak)
    if cond < COND_WARN:
        assert {f.cause for f in found} == {"model"}
        assert "does not explain" in warnings_from(found)[0]
        return
    assert {f.cause for f in found} == {"excitation"}
    (line,) = warnings_from(found)
    assert f"{cond:.3g}" in line and "m_link2 (0.8)" in line and "Izz_link1 + m_link2 (0.3)" in line
    assert "mx_link2" not in line and "noise floor from the metadata" in line


# --- the same causes, end to end: simulate, then identify ----------------------------------------


def _identify(model, ds):
    from robolearn.identification import identify

    return identify(model, ds, holdout=0.3).summary


def test_torque_noise_alone_raises_no_warning():
    from robolearn.simulate import Noise, SimulationConfig, simulate

    ds = simulate("menagerie/iiwa14", SimulationConfig(3000, noise=Noise(u=0.1)))
    out = _identify("menagerie/iiwa14", ds)
    assert {f["cause"] for f in out["diagnosis"]} == {"noise_floor"} and out["warnings"] == []
    # joint 7 is light: its nMSE is large, and it is its floor
    assert out["diagnosis"][6]["nmse"] > 0.1


def test_poorly_excited_noisy_data_name_the_excitation():
    from robolearn.simulate import Noise, SimulationConfig, simulate

    ds = simulate("menagerie/ur5e", SimulationConfig(3000, noise=Noise(0.001, 0.01, 0.1, 0.1)))
    out = _identify("menagerie/ur5e", ds)
    causes = {f["cause"] for f in out["diagnosis"]}
    assert "excitation" in causes and "model" not in causes
    assert any("condition number" in w and "poorly determined" in w for w in out["warnings"])


def _chain(joint: str) -> str:
    body, close = "", ""
    for i in range(2):
        body += (f'<body name="l{i}" pos="0 0 {0.3 if i else 0}"><joint name="j{i}" axis="0 1 0" '
                 f'{joint}/><inertial pos="0 0 0.15" mass="1" diaginertia="1e-2 1e-2 1e-3"/>')
        close += "</body>"
    return f'<mujoco><compiler angle="radian"/><worldbody>{body}{close}</worldbody></mujoco>'


def test_kept_constraints_without_their_channel_are_named():
    import mujoco

    from robolearn.simulate import SimulationConfig, simulate

    xml = _chain('range="-0.5 0.5" margin="0.4"')
    ds = simulate(mujoco.MjSpec.from_string(xml), SimulationConfig(1500, constraints="keep"))
    stripped = ds.replace(constraint_force=None, metadata={**ds.metadata, "constraint_channel": False})
    out = _identify(mujoco.MjSpec.from_string(xml), stripped)
    assert "constraints" in {f["cause"] for f in out["diagnosis"]}
    with_channel = _identify(mujoco.MjSpec.from_string(xml), ds)
    assert {f["cause"] for f in with_channel["diagnosis"]} == {"noise_floor"}


def test_kept_sticking_without_the_friction_channel_is_named():
    import mujoco

    from robolearn.simulate import SimulationConfig, simulate

    xml = _chain('frictionloss="0.4"')
    ds = simulate(mujoco.MjSpec.from_string(xml), SimulationConfig(1500, friction="keep"))
    stripped = ds.replace(constraint_force=None, metadata={**ds.metadata, "friction_channel": False})
    out = _identify(mujoco.MjSpec.from_string(xml), stripped)
    assert {f["cause"] for f in out["diagnosis"]} <= {"friction", "noise_floor"}
    assert "friction" in {f["cause"] for f in out["diagnosis"]}
    assert {f["cause"] for f in _identify(mujoco.MjSpec.from_string(xml), ds)["diagnosis"]} == {"noise_floor"}
