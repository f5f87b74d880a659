"""The file's own physics (issue 18): integrators, time step vs sample rate, dry friction."""

from __future__ import annotations

import numpy as np
import pytest
from test_simulate import chain_xml, inverse_dynamics, spec_of

from robolearn.identification import TorqueRegressor
from robolearn.simulate import SimulationConfig, simulate


def _with_option(xml: str, option: str) -> str:
    return xml.replace("<worldbody>", f"<option {option}/><worldbody>", 1)


@pytest.mark.parametrize("integrator", ["Euler", "implicit", "implicitfast", "RK4"])
def test_recorded_ddq_is_inverse_dynamics_consistent_under_every_integrator(integrator):
    # heavy damping: integrated implicitly by Euler / implicit / implicitfast
    xml = _with_option(chain_xml(3, mass=1.0, length=0.3, joint='damping="3" armature="0.01"'),
                       f'integrator="{integrator}"')
    ds = simulate(spec_of(xml), SimulationConfig(400, seed=1))
    assert ds.metadata["integrator"] == integrator
    # mj_inverse with the recorded qacc on the pre-step state gives the applied force
    np.testing.assert_allclose(inverse_dynamics(xml, ds), ds.u, atol=1e-9 * np.abs(ds.u).max())
    if integrator != "RK4":
        # the recorded ddq is qacc, not the velocity change of the step: with implicit damping
        # they differ (the test would not notice a finite-difference ddq otherwise)
        step = np.diff(ds.dq, axis=0) * ds.rate
        assert np.abs(step - ds.ddq[:-1]).max() > 1e-3 * np.abs(ds.ddq).max()


def test_sample_rate_is_independent_of_the_physics_step():
    xml = _with_option(chain_xml(2, mass=0.5, length=0.2), 'timestep="0.001" integrator="implicitfast"')
    ds = simulate(spec_of(xml), SimulationConfig(300, rate=250.0))
    meta = ds.metadata
    assert ds.rate == 250.0 and meta["timestep"] == 0.001 and meta["physics_steps_per_sample"] == 4
    np.testing.assert_allclose(inverse_dynamics(xml, ds), ds.u, atol=1e-9 * np.abs(ds.u).max())
    # a rate that the file's step does not divide: the largest step below it that does
    odd = simulate(spec_of(xml), SimulationConfig(300, rate=300.0))
    assert odd.metadata["physics_steps_per_sample"] == 4
    assert odd.metadata["timestep"] == pytest.approx(1 / 1200)


FRICTION = 'frictionloss="{fc}" damping="0.2"'


def _exact(ds, xml, *, channel: bool):
    reg = TorqueRegressor(spec_of(xml))
    u = reg(ds.q, ds.dq, ds.ddq) @ reg.true_parameters()
    explained = ds.u + (ds.constraint_force if channel else 0.0)
    return np.abs(explained - u).max() / np.abs(u).max()


def test_sticking_samples_are_dropped_and_coulomb_is_exact_on_the_rest():
    xml = chain_xml(2, mass=1.0, length=0.3, joint=FRICTION.format(fc=0.05))
    ds = simulate(spec_of(xml), SimulationConfig(2000, seed=2, friction="drop"))
    meta = ds.metadata
    assert 0 < meta["friction_samples"] == meta["dropped_samples"] < 2000
    assert ds.n_samples == 2000 - meta["dropped_samples"] and ds.constraint_force is None
    assert _exact(ds, xml, channel=False) < 1e-12  # Fc sign(dq) holds on every kept sample
    # what dropping avoids: kept without the channel, the sticking samples are not Coulomb's
    kept = simulate(spec_of(xml), SimulationConfig(2000, seed=2, friction="keep"))
    assert kept.n_samples == 2000 and kept.metadata["friction_channel"]
    assert _exact(kept, xml, channel=True) < 1e-12
    assert _exact(kept, xml, channel=False) > 1e-3


def test_noise_free_recovery_with_the_files_frictionloss():
    from robolearn.identification import identify

    xml = chain_xml(3, mass=1.0, length=0.3, joint=FRICTION.format(fc=0.3))
    ds = simulate(spec_of(xml), SimulationConfig(3000, seed=0))
    res = identify(spec_of(xml), ds, holdout=0.3, truth=True).summary
    assert res["truth"]["relative_base_error"] <= 1e-8
    assert max(res["heldout_nmse"].values()) < 1e-8
    assert res["regressor_columns"]["coulomb"]


@pytest.mark.parametrize("rate", [1e-308, 5e-324])
def test_a_rate_too_low_for_any_whole_step_count_is_refused_as_rate(rate):
    """1 / (rate dt) overflows to inf: refused naming the rate, not an OverflowError."""
    import mujoco

    from robolearn.errors import ParameterError
    from robolearn.simulate.rig import steps_per_sample

    model = mujoco.MjModel.from_xml_string(chain_xml(2))
    with pytest.raises(ParameterError, match="rate"):
        steps_per_sample(model, rate)
    assert steps_per_sample(model, 1.0 / (4 * model.opt.timestep)) == 4
