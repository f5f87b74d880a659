"""URDF semantics stated or refused (issue 31 item 6; issue 27 item 6's welded body).

What MuJoCo's URDF import would change silently is one ``error:`` line naming the joint
(repeated names, ``<mimic>``, inverted limits, negative damping or friction, floating and
planar joints) or a stated note with a verified result (a compiler extension that
rewrites inertials is ignored, a welded body's unusable inertia is dropped, a massless
link loads massless); ``simulate`` prints the notes ``identify`` prints, and a large
model states its cost before the minutes of work.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robolearn.errors import ModelError
from robolearn.identification import load_robot
from robolearn.urdf import MASSLESS_MASS
from tests.adversarial._harness import assert_refused, run_cli
from tests.identification.arms import arm_urdf

ARM = arm_urdf()
MASSES = [1.5, 1.0, 0.5]  # upper, fore, hand (base is welded to the world)
J3 = '<joint name="j3" type="revolute">'


def _write(tmp_path, name: str, text: str):
    path = tmp_path / f"{name}.urdf"
    path.write_text(text)
    return path


REFUSED = {
    "repeated joint": (ARM.replace('name="j2"', 'name="j1"'), "repeated joint name 'j1'"),
    "repeated link": (ARM.replace('<link name="hand">', '<link name="fore">'), "repeated link name 'fore'"),
    "mimic": (ARM.replace(J3, J3 + '<mimic joint="j2" multiplier="2" offset="0"/>'),
              "joint 'j3' <mimic>s joint 'j2'"),
    "inverted limits": (ARM.replace('lower="-2.5" upper="2.5"', 'lower="2.5" upper="-2.5"', 1),
                        "joint 'j1': limit lower=2.5 > upper=-2.5"),
    "negative damping": (ARM.replace('damping="0.2"', 'damping="-0.2"'),
                         "joint 'j2': <dynamics damping=-0.2>"),
    "negative friction": (ARM.replace('damping="0.2"', 'damping="0.2" friction="-1"'),
                          "joint 'j2': <dynamics friction=-1>"),
    "floating mid-chain": (ARM.replace('<joint name="j2" type="revolute">',
                                       '<joint name="j2" type="floating">'),
                           "joint 'j2' is floating (between 'upper' and 'fore')"),
    "planar mid-chain": (ARM.replace('<joint name="j2" type="revolute">', '<joint name="j2" type="planar">'),
                         "joint 'j2' is planar"),
}


@pytest.mark.parametrize("case", list(REFUSED))
def test_what_mujoco_would_change_silently_is_one_error_line(tmp_path, case):
    text, needle = REFUSED[case]
    path = _write(tmp_path, case.replace(" ", "_"), text)
    with pytest.raises(ModelError, match="^" + str(path).replace(".", r"\.")):
        load_robot(path)
    for argv in (["identify", "--model", str(path), "--data", "x.npz"],
                 ["simulate", "--model", str(path), "--samples", "20", "--out", "d.npz"]):
        assert_refused(run_cli(argv, tmp_path), needle)


def _pin_parameters(path) -> np.ndarray:
    pm = pin.buildModelFromUrdf(str(path))
    return np.concatenate([pm.inertias[j].toDynamicParameters() for j in range(1, pm.njoints)])


def test_a_compiler_extension_never_rewrites_the_urdf_inertials(tmp_path):
    ext = ARM.replace('<robot name="arm3">', '<robot name="arm3"><mujoco><compiler boundmass="1.6" '
                      'boundinertia="0.5" balanceinertia="true" settotalmass="9"/></mujoco>')
    path = _write(tmp_path, "ext", ext)
    robot = load_robot(path)
    assert robot.mj_model.body_mass[1:].tolist() == pytest.approx(MASSES, abs=1e-12)
    np.testing.assert_allclose(robot.inertial_parameters(), _pin_parameters(path), atol=1e-9)
    (note,) = [n for n in robot.notes if "<mujoco><compiler" in n]
    assert "boundmass=1.6" in note and "balanceinertia=true" in note and "URDF's own" in note
    # --truth then compares against the URDF's values: an exact simulation identifies them
    assert run_cli(["simulate", "--model", str(path), "--samples", "300", "--out", "d.npz", "-q"],
                   tmp_path, timeout=60).code == 0
    o = run_cli(["identify", "--model", str(path), "--data", "d.npz", "--truth", "--json"], tmp_path,
                timeout=60)
    import json

    out = json.loads(o.out)
    assert o.code == 0 and out["truth"]["relative_base_error"] < 1e-8, o.describe()


def test_a_welded_body_with_an_unphysical_inertia_never_stops_loading(tmp_path):
    # the Kinova Gen3 source URDF's base_link pattern: A + B < C on the body fixed to the world
    kinova = ARM.replace('ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0015" izz="0.025"',
                         'ixx="0.00457" ixy="0.000001" ixz="0.000002" iyy="0.004831" iyz="0.001409" '
                         'izz="0.072179"', 1)
    assert kinova != ARM
    bad, good = _write(tmp_path, "kinova", kinova), _write(tmp_path, "good", ARM)
    robot, ref = load_robot(bad), load_robot(good)
    assert any("link 'base' is welded to the world" in n for n in robot.notes)
    rng = np.random.default_rng(0)
    q, dq, ddq = (rng.uniform(-1, 1, size=(5, 3)) for _ in range(3))
    from robolearn.simulate.references import inverse_dynamics

    np.testing.assert_array_equal(inverse_dynamics(robot.mj_model, q, dq, ddq),
                                  inverse_dynamics(ref.mj_model, q, dq, ddq))


def test_a_link_without_inertial_loads_massless(tmp_path):
    start = ARM.index('<link name="fore">')
    end = ARM.index("</link>", start) + len("</link>")
    path = _write(tmp_path, "massless", ARM[:start] + '<link name="fore"/>' + ARM[end:])
    robot = load_robot(path)
    assert robot.mj_model.body_mass[1:].tolist() == pytest.approx([1.5, MASSLESS_MASS, 0.5], abs=1e-15)
    assert any("'fore' have no <inertial>" in n for n in robot.notes)
    np.testing.assert_allclose(robot.inertial_parameters(), _pin_parameters(path), atol=1e-8)


def test_simulate_prints_the_notes_identify_prints(tmp_path):
    text = ARM.replace('<robot name="arm3">', '<robot name="arm3"><mujoco><compiler boundmass="1"/>'
                       '</mujoco>').replace("</robot>", '  <link name="tool"><collision><geometry><mesh '
                                            'filename="package://nowhere/tool.stl"/></geometry></collision>'
                                            '</link>\n  <joint name="weld" type="fixed"><parent link="hand"/>'
                                            '<child link="tool"/></joint>\n</robot>')
    path = _write(tmp_path, "notes", text)
    sim = run_cli(["simulate", "--model", str(path), "--samples", "200", "--out", "d.npz"], tmp_path,
                  timeout=60)
    assert sim.code == 0, sim.describe()
    ident = run_cli(["identify", "--model", str(path), "--data", "d.npz"], tmp_path, timeout=60)
    notes = {line for line in sim.err.splitlines() if line.startswith("warning:")}
    assert len(notes) == 2 and any("nowhere/tool.stl" in n for n in notes)
    assert notes <= set(ident.err.splitlines()), (sim.err, ident.err)


def test_a_large_model_states_its_cost_before_the_work(tmp_path, monkeypatch):
    import robolearn.simulate as simulate_pkg

    parts = ['<robot name="chain">', '<link name="l0"/>']
    for i in range(1, 121):
        parts.append(f'<link name="l{i}"><inertial><origin xyz="0 0 0.05"/><mass value="0.1"/><inertia '
                     'ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>')
        parts.append(f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
                     '<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/></joint>')
    path = _write(tmp_path, "chain", "\n".join([*parts, "</robot>"]))

    def stop(*args, **kwargs):
        raise ModelError("stopped after the note")

    monkeypatch.setattr(simulate_pkg, "simulate", stop)
    o = run_cli(["simulate", "--model", str(path), "--samples", "20", "--out", "d.npz"], tmp_path, timeout=60)
    lines = o.err.splitlines()
    assert lines[0].startswith("note: 120 joints: choosing stable default gains takes about"), o.err
    assert lines[-1] == "error: stopped after the note"
