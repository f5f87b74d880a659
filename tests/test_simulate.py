"""Simulated identification data: stable, honest about constraints, refused when it explodes."""

from __future__ import annotations

import json
import os

import mujoco
import numpy as np
import pytest

from robolearn.cli import main
from robolearn.errors import ModelError, ParameterError, SimulationError
from robolearn.mjcf import compile_spec
from robolearn.simulate import RANGE_MARGIN, SimulationConfig, simulate, tracking_spec
from robolearn.spinbot import simulate_spinbot
from tests._cli import run_main


def chain_xml(n, *, mass=0.1, length=0.1, kind="hinge", joint="", world="", extra="", motor=""):
    """An n-link planar chain of light capsules (no contacts between them)."""
    body, close = "", ""
    axis = "0 1 0" if kind == "hinge" else "1 0 0"
    for i in range(n):
        body += (f'<body name="l{i}" pos="0 0 {length if i else 0}">'
                 f'<joint name="j{i}" type="{kind}" axis="{axis}" {joint}/>'
                 f'<inertial pos="0 0 {length / 2}" mass="{mass}" diaginertia="1e-4 1e-4 1e-5"/>'
                 f'<geom type="capsule" fromto="0 0 0 0 0 {length}" size="0.01" mass="0"/>')
        close += "</body>"
    return (f'<mujoco><compiler angle="radian"/><worldbody>{world}{body}{close}</worldbody>{extra}'
            f'{motor}</mujoco>')


def spec_of(xml: str) -> mujoco.MjSpec:
    return mujoco.MjSpec.from_string(xml)


def inverse_dynamics(xml: str, ds) -> np.ndarray:
    """MuJoCo's inverse dynamics of the plain model (no rig, contacts off) at every sample."""
    model = mujoco.MjModel.from_xml_string(xml)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    data = mujoco.MjData(model)
    out = np.empty_like(ds.u)
    for i in range(ds.n_samples):
        data.qpos[:], data.qvel[:], data.qacc[:] = ds.q[i], ds.dq[i], ds.ddq[i]
        mujoco.mj_inverse(model, data)
        out[i] = data.qfrc_inverse
    return out


# --- divergence --------------------------------------------------------------------------------


@pytest.mark.parametrize(("n", "kind"), [(5, "hinge"), (15, "hinge"), (30, "hinge"), (20, "slide")])
def test_light_long_chains_stay_stable_and_exact(n, kind):
    """Chains that used to explode (|dq| 1e7 from sample 3) track and satisfy the dynamics."""
    xml = chain_xml(n, kind=kind)
    ds = simulate(spec_of(xml), SimulationConfig(1000, seed=0))
    assert ds.n_samples == 1000 and np.abs(ds.dq).max() < 50 and np.abs(ds.ddq).max() < 1e3
    tau = inverse_dynamics(xml, ds)
    np.testing.assert_allclose(ds.u, tau, atol=1e-9 * (1 + np.abs(tau).max()))


@pytest.mark.parametrize("rate", [5.0, 20.0])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_spinbot_at_low_rates_is_stable(rate, seed):
    """--rate 5 used to give |q3| 1.8e21; the gains now adapt to the rate."""
    ds = simulate_spinbot(SimulationConfig(300, rate=rate, seed=seed))
    assert np.all(np.abs(ds.q) < 10) and np.abs(ds.ddq).max() < 1e3
    assert ds.rate == rate


def test_a_rate_below_two_samples_per_movement_is_refused():
    with pytest.raises(ParameterError, match=r"^rate: 1 Hz samples the shortest movement \(0.4 s\) 0.4"):
        simulate_spinbot(SimulationConfig(300, rate=1.0))


def test_unstable_gains_are_refused_with_the_reason(capfd, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SimulationError, match="simulation diverged: .*0.002 s physics step"):
        simulate(spec_of(chain_xml(5)), SimulationConfig(500, kp=1e7, kd=0.0))
    assert "unstable" not in capfd.readouterr().err and not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_default_gains_unchanged_where_already_stable():
    """The Spinbot's gains (diagonal mass matrix, 500 Hz) are the closed-loop formula's."""
    from robolearn.simulate import default_gains

    model = compile_spec(tracking_spec("spinbot"))
    q0 = np.array([0.1, 0.0, 0.5])
    kp, kd = default_gains(model, q0)
    omega = 2 * np.pi * 4.0
    inertia = np.array([2.0, 1.5 * 0.25, 1.5])
    np.testing.assert_allclose(kp, inertia * omega**2, rtol=1e-9)
    np.testing.assert_allclose(kd, 2 * inertia * omega, rtol=1e-9)


# --- constraints, contacts, limits -------------------------------------------------------------


LIMITED = 'range="-1.5 1.5" limited="true"'


def test_limit_samples_are_dropped_and_counted_or_kept_and_flagged():
    # A limit margin of 1 rad makes the limit act inside the target box.
    xml = chain_xml(3, length=0.3, joint=f'{LIMITED} margin="1.0"')
    ds = simulate(spec_of(xml), SimulationConfig(1500, seed=1))
    meta = ds.metadata
    assert meta["constraint_samples"] > 0 and meta["dropped_samples"] == meta["constraint_samples"]
    assert ds.n_samples == 1500 - meta["dropped_samples"] and meta["constraint_contaminated"] is False
    # What remains is exactly rigid-body dynamics.
    plain = xml.replace(' margin="1.0"', "")
    np.testing.assert_allclose(ds.u, inverse_dynamics(plain, ds), atol=1e-9)
    kept = simulate(spec_of(xml), SimulationConfig(1500, seed=1, constraints="keep"))
    assert kept.n_samples == 1500 and kept.metadata["constraint_contaminated"] is True
    assert kept.metadata["constraints"] == "kept"
    # The kept samples carry their constraint force: u + force is rigid-body dynamics.
    tau = inverse_dynamics(plain, kept)
    assert np.abs(kept.u - tau).max() > 0.1
    np.testing.assert_allclose(kept.u + kept.constraint_force, tau, atol=1e-9)
    assert np.count_nonzero(np.any(kept.constraint_force != 0, axis=1)) == meta["constraint_samples"]


def test_contacts_are_off_by_default_and_said_so():
    ground = '<geom type="plane" size="5 5 .1" pos="0 0 0.35"/>'
    xml = chain_xml(3, length=0.3, world=ground)
    ds = simulate(spec_of(xml), SimulationConfig(500, seed=1))
    assert ds.metadata["contact"] == "disabled" and ds.metadata["constraint_samples"] == 0
    with pytest.raises(SimulationError, match="500 of 500 samples have an active"):
        simulate(spec_of(xml), SimulationConfig(500, seed=1, contact=True))
    kept = simulate(spec_of(xml), SimulationConfig(500, seed=1, contact=True, constraints="keep"))
    assert kept.metadata["contact"] == "enabled" and kept.metadata["constraint_contaminated"]


def test_an_always_active_equality_is_a_coupling_recorded_as_a_channel():
    """A coupling that acts in every sample is part of the mechanism (issue 18): no sample is
    dropped, its force is the constraint-force channel, and u + channel is rigid-body dynamics."""
    xml = chain_xml(3, extra='<equality><joint joint1="j1" joint2="j0"/></equality>')
    ds = simulate(spec_of(xml), SimulationConfig(200))
    assert ds.n_samples == 200 and ds.metadata["dropped_samples"] == 0
    assert ds.metadata["coupling"] and ds.metadata["constraint_channel"]
    assert not ds.metadata["constraint_contaminated"]
    from robolearn.identification import TorqueRegressor

    reg = TorqueRegressor(spec_of(xml))
    u = reg(ds.q, ds.dq, ds.ddq) @ reg.true_parameters()
    np.testing.assert_allclose(ds.u + ds.constraint_force, u, atol=1e-9 * np.abs(u).max())
    # the equality acts on j0 and j1 in every sample, never on j2
    assert np.all(ds.constraint_force[:, :2] != 0) and np.all(ds.constraint_force[:, 2] == 0)


def test_targets_keep_a_margin_inside_the_joint_ranges():
    xml = chain_xml(2, joint=LIMITED)
    ds = simulate(spec_of(xml), SimulationConfig(2000, seed=3))
    assert np.abs(ds.q).max() < 1.5 * (1 - 2 * RANGE_MARGIN)
    with pytest.raises(ParameterError, match="joint j0: targets .* leave its range"):
        simulate(spec_of(xml), SimulationConfig(100, workspace=[[-1.45, 1.0], [-1, 1]]))


def test_friction_flags_add_to_what_the_file_declares():
    xml = chain_xml(2, mass=1.0, length=0.5, joint='damping="0.3" frictionloss="0.1"')
    model = compile_spec(tracking_spec(spec_of(xml), viscous=[0.2, 0.0], coulomb=0.05))
    np.testing.assert_allclose(model.dof_damping, [0.5, 0.3])
    np.testing.assert_allclose(model.dof_frictionloss, [0.15, 0.15])
    ds = simulate(spec_of(xml), SimulationConfig(100, viscous=0.2))
    assert ds.metadata["viscous_added"] == [0.2, 0.2] and ds.metadata["coulomb_added"] == [0.0, 0.0]


def test_the_files_torque_limits_bound_the_controller():
    motors = ('<actuator><motor joint="j0" ctrlrange="-0.02 0.02" ctrllimited="true"/>'
              '<motor joint="j1" gear="2" forcerange="-0.5 0.5" forcelimited="true"/></actuator>')
    xml = chain_xml(2, mass=0.5, length=0.3, motor=motors)
    model = compile_spec(tracking_spec(spec_of(xml)))
    np.testing.assert_allclose(model.jnt_actfrcrange, [[-0.02, 0.02], [-1.0, 1.0]])
    ds = simulate(spec_of(xml), SimulationConfig(500, seed=0))
    assert np.abs(ds.u[:, 0]).max() <= 0.02 + 1e-12
    assert ds.metadata["torque_saturated_samples"] > 0


def test_a_run_beyond_the_machines_memory_is_refused_before_allocating():
    with pytest.raises(ParameterError, match=r"^samples: 10000000000000 samples need about .* GiB"):
        simulate("spinbot", SimulationConfig(10**13))


@pytest.mark.parametrize("seed", [-1, 1.5, True])
def test_bad_seeds_are_refused(seed):
    with pytest.raises(ParameterError, match="^seed"):
        simulate("spinbot", SimulationConfig(10, seed=seed))


# --- model errors: one line naming the file ------------------------------------------------------


@pytest.mark.parametrize(
    ("xml", "needle"),
    [
        ("<mujoco><worldbody><body></worldbody></mujoco>", "line 1: invalid XML (mismatched element"),
        ('<mujoco><include file="nope.xml"/><worldbody/></mujoco>', "cannot open the included file"),
        ('<mujoco><worldbody><body><joint type="hinge"/><inertial pos="0 0 0" mass="0" '
         'diaginertia="0 0 0"/></body></worldbody></mujoco>', "MuJoCo cannot compile it: mass and inertia"),
        ('<mujoco><worldbody><body><joint type="hinge"/><inertial pos="0 0 0" mass="nan" '
         'diaginertia="1 1 1"/></body></worldbody></mujoco>', "contains a NaN value"),
        ('<mujoco><worldbody><body><freejoint/><geom size=".1"/><body><joint name="h" type="hinge"/>'
         '<geom size=".1"/></body></body></worldbody></mujoco>', "every hinge/slide joint (h) sits under"),
        ('<mujoco><worldbody><body><geom size=".1"/></body></worldbody></mujoco>', "no hinge or slide"),
        ("", "not a valid MJCF model"),
    ],
)
def test_model_errors_are_one_line_naming_the_file(tmp_path, capfd, xml, needle):
    path = tmp_path / "m.xml"
    path.write_text(xml)
    with pytest.raises(ModelError) as info:
        simulate(str(path), SimulationConfig(10))
    message = str(info.value)
    assert message.startswith(str(path)) and needle in message and "\n" not in message
    assert main(["simulate", "--model", str(path), "--samples", "10", "--out",
                 str(tmp_path / "d.npz")]) == 2
    err = capfd.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and not (tmp_path / "d.npz").exists()


# --- CLI ---------------------------------------------------------------------------------------


_run = run_main


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["spinbot", "simulate", "--seed", "-1"], "--seed: must be an integer in [0, "),
        (["simulate", "--model", "spinbot", "--samples", "10", "--seed", "-1"],
         "--seed: must be an integer in [0, "),
        (["simulate", "--model", "spinbot", "--samples", "10", "--out", "d.json"], "d.json: cannot tell"),
        (["spinbot", "simulate", "--out", "."], "not a file name"),
        (["spinbot", "simulate", "--out", "sub"], "cannot tell the format"),
    ],
)
def test_cli_refuses_before_simulating(tmp_path, monkeypatch, capsys, argv, needle):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    if "--out" not in argv:
        argv = [*argv, "--out", "d.txt"]
    code, cap = _run(argv, capsys)
    assert code == 2 and cap.err.startswith("error: ") and cap.err.count("\n") == 1
    assert needle in cap.err and "Traceback" not in cap.err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sub"]


def test_cli_out_under_a_file_or_a_directory_is_refused(tmp_path, capsys):
    (tmp_path / "f.txt").write_text("x")
    (tmp_path / "dir.txt").mkdir()
    for out, needle in ((tmp_path / "f.txt" / "d.txt", "is a file, not a folder"),
                        (tmp_path / "dir.txt", "is a folder")):
        code, cap = _run(["spinbot", "simulate", "--samples", "10", "--out", str(out)], capsys)
        assert code == 2 and needle in cap.err and cap.err.count("\n") == 1


def test_cli_keep_constrained_writes_the_force_channel(tmp_path, capsys):
    # a joint limit that the targets reach now and then: intermittent, dropped by default
    xml = tmp_path / "limit.xml"
    xml.write_text(chain_xml(3, joint='range="-0.5 0.5" margin="0.4"'))
    base = ["simulate", "--model", str(xml), "--samples", "300"]
    code, cap = _run([*base, "--out", str(tmp_path / "d.npz")], capsys)
    assert code == 0
    from robolearn.dataset import load_dataset

    dropped = load_dataset(tmp_path / "d.npz")
    assert 0 < dropped.metadata["dropped_samples"] < 300 and dropped.constraint_force is None
    code, cap = _run([*base, "--keep-constrained", "--out", str(tmp_path / "d.txt")], capsys)
    assert code == 2 and "--keep-constrained" in cap.err and not (tmp_path / "d.txt").exists()
    for suffix in ("npz", "csv"):
        out = tmp_path / f"d.{suffix}"
        code, cap = _run([*base, "--keep-constrained", "--out", str(out)], capsys)
        assert code == 0 and "samples had an active" in cap.out
        ds = load_dataset(out)
        assert ds.metadata["constraint_contaminated"] and ds.constraint_force.shape == (300, 3)
        assert np.abs(ds.constraint_force).max() > 0


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux /proc")
def test_cli_unwritable_output_names_the_users_path(capsys):
    out = "/proc/self/robolearn-d.txt"  # no file can be created there, even by root
    code, cap = _run(["spinbot", "simulate", "--samples", "10", "--out", out], capsys)
    assert code == 2 and str(out) in cap.err and ".tmp" not in cap.err
    assert "cannot write" in cap.err or "not writable" in cap.err  # refused before simulating
    assert cap.err.count("\n") == 1


def test_cli_metadata_reaches_the_file_and_the_summary(tmp_path, capsys):
    out = tmp_path / "d.npz"
    code, cap = _run(["spinbot", "simulate", "--samples", "50", "--rate", "5", "--viscous", "0.1",
                      "--out", str(out), "--json"], capsys)
    assert code == 0
    summary = json.loads(cap.out)
    assert summary["metadata"]["contact"] == "disabled" and summary["metadata"]["viscous_added"] == [0.1] * 3
    from robolearn.dataset import load_dataset

    ds = load_dataset(out)
    assert ds.rate == 5.0 and ds.metadata["dropped_samples"] == 0 and np.all(np.abs(ds.q) < 10)


def _subparsers(parser):
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            yield from action.choices.items()


def test_every_option_of_simulate_and_spinbot_has_help():
    from robolearn.cli import build_parser

    top = dict(_subparsers(build_parser()))
    parsers = {"simulate": top["simulate"], **{f"spinbot {k}": v for k, v in _subparsers(top["spinbot"])}}
    assert {"simulate", "spinbot simulate", "spinbot evaluate"} <= set(parsers)
    for name, parser in parsers.items():
        for action in parser._actions:
            if action.option_strings:
                assert action.help and action.help.strip(), f"{name} {action.option_strings} has no help"


def test_evaluate_with_a_bad_test_set_writes_nothing(tmp_path, capsys, course_data_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("\n".join(" ".join(["1e300"] * 5) for _ in range(12)))
    fig = tmp_path / "fig"
    code, cap = _run(["spinbot", "evaluate", str(course_data_path), "--test", str(bad), "--out", str(fig)],
                     capsys)
    assert code == 2 and "bad.txt, line 1, column 1: absurd magnitude" in cap.err
    assert not fig.exists()
    code, cap = _run(["spinbot", "evaluate", str(course_data_path), "--holdout", "0.99", "--out", str(fig)],
                     capsys)
    assert code == 2 and "--holdout" in cap.err and not fig.exists()


def test_servo_ranges_of_the_file_bound_targets_speeds_and_forces():
    """Menagerie-style servos (limits by autolimits): ctrlrange of a position servo bounds the
    targets, of a velocity servo the speed; forcerange bounds the force."""
    servos = ('<actuator><position joint="j0" kp="10" ctrlrange="-0.5 0.5" forcerange="-3 3"/>'
              '<velocity joint="j1" kv="1" ctrlrange="-0.2 0.2"/></actuator>')
    xml = chain_xml(2, mass=0.5, length=0.3, motor=servos)
    from robolearn.mjcf import chain_joints
    from robolearn.simulate import declared_limits

    spec = spec_of(xml)
    limits = declared_limits(spec, chain_joints(spec))
    np.testing.assert_array_equal(limits["position"][0], [-0.5, 0.5])
    np.testing.assert_array_equal(limits["velocity"][1], [-0.2, 0.2])
    np.testing.assert_array_equal(limits["torque"], [[-3, 3], [-np.inf, np.inf]])
    ds = simulate(spec_of(xml), SimulationConfig(3000, seed=2))
    assert np.abs(ds.q[:, 0]).max() < 0.5 * 0.6 + 0.05
    # The reference respects the speed limit (the tracking itself lags a little).
    from robolearn.simulate import point_to_point_reference

    rng = np.random.default_rng(0)
    ws = np.array([[-0.3, 0.3], [-1.0, 1.0]])
    _, dq_ref, _ = point_to_point_reference(5000, 500.0, ws, rng, max_velocity=np.array([np.inf, 0.2]))
    assert 0.15 < np.abs(dq_ref[:, 1]).max() <= 0.2 + 1e-12
    _, free, _ = point_to_point_reference(5000, 500.0, ws, np.random.default_rng(0))
    assert np.abs(free[:, 1]).max() > 1.0
    assert np.abs(ds.u[:, 0]).max() <= 3 + 1e-12
    with pytest.raises(ParameterError, match="joint j0: targets"):
        simulate(spec_of(xml), SimulationConfig(100, workspace=[[-0.6, 0.6], [-1, 1]]))


def test_references_are_slowed_down_to_fit_the_force_limits():
    """A UR5e-like joint (damping 200 N m s/rad, forcerange +-150 N m) saturated in almost every
    sample when the reference ignored the limit; slowed down it needs at most 80% of it."""
    servos = ('<actuator><position joint="j0" kp="100" forcerange="-150 150"/>'
              '<position joint="j1" kp="100" forcerange="-150 150"/></actuator>')
    xml = chain_xml(2, mass=2.0, length=0.4, joint='damping="200" armature="1" range="-6 6"',
                    motor=servos)
    ds = simulate(spec_of(xml), SimulationConfig(2000, seed=2))
    assert ds.metadata["torque_saturated_samples"] == 0
    assert np.abs(ds.u).max() < 150
    from robolearn.simulate import references as sim

    monkey = sim.TORQUE_ROUNDS
    try:
        sim.TORQUE_ROUNDS = 0  # the reference as drawn, ignoring the limit
        drawn = simulate(spec_of(xml), SimulationConfig(2000, seed=2))
        assert drawn.metadata["torque_saturated_samples"] > 500
    finally:
        sim.TORQUE_ROUNDS = monkey


def test_damping_too_stiff_for_the_rate_is_refused_with_the_rate_that_works():
    xml = chain_xml(2, mass=2.0, length=0.4, joint='damping="200"')
    with pytest.raises(ParameterError, match=r"^rate: the model's joint damping .* use a rate >= \d+ Hz"):
        simulate(spec_of(xml), SimulationConfig(200, integrator="RK4"))
    # the file's own integrator (Euler) takes damping implicitly: no refusal, and exact data
    ds = simulate(spec_of(xml), SimulationConfig(200))
    assert ds.metadata["integrator"] == "Euler"
    np.testing.assert_allclose(inverse_dynamics(xml, ds), ds.u, atol=1e-9 * np.abs(ds.u).max())


def test_the_model_is_checked_at_the_boundary_only(monkeypatch):
    """The public steps refuse what is not a compiled model; simulate() compiles its own
    and its internal steps do not check it again (issue 28: twelve checks before)."""
    from robolearn import validate
    from robolearn.assets import model_path
    from robolearn.errors import ArgumentTypeError
    from robolearn.simulate import default_workspace, record, rig_controls, steps_per_sample

    for fn, args in ((steps_per_sample, (500.0,)), (default_workspace, ()),
                     (rig_controls, (np.zeros((2, 3)), np.zeros((2, 3)))),
                     (record, (np.zeros((2, 3)), np.zeros((2, 3))))):
        with pytest.raises(ArgumentTypeError, match="^model: must be a MjModel"):
            fn("spinbot", *args)
    checked, instance = [], validate.instance

    def spy(name, value, cls, what=None):
        if cls is mujoco.MjModel:
            checked.append(name)
        return instance(name, value, cls, what)

    monkeypatch.setattr(validate, "instance", spy)
    ds = simulate("spinbot", SimulationConfig(50, seed=0))
    assert checked == [] and ds.n_samples == 50
    steps_per_sample(mujoco.MjModel.from_xml_path(str(model_path("spinbot"))), None)
    assert checked == ["model"]  # a public call checks once
