"""Robot files as MuJoCo Menagerie publishes them: meshes, free bodies (issue 18)."""

from __future__ import annotations

import numpy as np
import pytest

from robolearn.errors import ModelError
from robolearn.identification import load_robot
from robolearn.mjcf import compile_spec, load_spec, spec_notes

from .published_files import ALL, IIWA14, PANDA, UR5E, XARM7, with_stand_in_meshes


@pytest.mark.parametrize("xml", ALL, ids=lambda p: p.stem)
def test_missing_meshes_are_ignored_with_a_note_and_the_dynamics_unchanged(tmp_path, xml):
    complete = load_spec(with_stand_in_meshes(xml, tmp_path / "with_meshes"))
    assert spec_notes(complete) == ()
    bare = load_spec(xml)  # the fixture folder has no mesh files
    (note,) = spec_notes(bare)
    assert "mesh file(s) missing" in note and "geom(s) are ignored" in note
    a, b = compile_spec(complete), compile_spec(bare)
    assert a.nmesh > 0 and b.nmesh == 0 and b.ngeom < a.ngeom
    for field in ("body_mass", "body_inertia", "body_ipos", "body_iquat", "dof_armature",
                  "dof_damping", "dof_frictionloss", "jnt_range"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    assert a.opt.integrator == b.opt.integrator and a.opt.timestep == b.opt.timestep
    # the note reaches the identification model
    assert load_robot(xml).notes == (note,)


def test_a_moving_body_whose_inertia_comes_from_a_missing_mesh_is_named(tmp_path):
    text = XARM7.read_text()
    start = text.index('<inertial pos="0.0466')  # link3's
    end = text.index("/>", start) + 2
    path = tmp_path / "xarm7_no_inertial.xml"
    path.write_text(text[:start] + text[end:])
    with pytest.raises(ModelError) as info:
        load_spec(path)
    message = str(info.value)
    assert message.startswith(str(path)) and "body 'link3'" in message and "link3.stl" in message
    assert "\n" not in message
    # with the mesh file at hand MuJoCo computes the inertia from it: no error
    assert compile_spec(load_spec(with_stand_in_meshes(path, tmp_path / "ok"))).nbody > 0


def test_a_fixed_body_without_inertial_may_lose_its_mesh(tmp_path):
    text = PANDA.read_text()
    start = text.index('<inertial mass="0.629769"')  # link0, welded to the world
    end = text.index("/>", start) + 2
    path = tmp_path / "panda_link0_no_inertial.xml"
    path.write_text(text[:start] + text[end:])
    assert compile_spec(load_spec(path)).njnt == 9


def test_hinge_under_a_free_body_is_an_error_naming_the_joints(tmp_path):
    path = tmp_path / "arm_and_float.xml"
    path.write_text(
        '<mujoco><worldbody><body name="arm"><joint name="shoulder"/><geom size=".1"/></body>'
        '<body name="float"><freejoint/><geom size=".1"/><body><joint name="flap" type="hinge"/>'
        '<geom size=".1"/><body><joint name="slider" type="slide"/><geom size=".1"/></body></body>'
        '</body></worldbody></mujoco>'
    )
    with pytest.raises(ModelError) as info:
        load_robot(str(path))
    message = str(info.value)
    assert message.startswith(str(path)) and "flap, slider" in message and "'float'" not in message
    assert "float" in message and "shoulder" not in message and "\n" not in message


# --- published files through simulate and identify, with no flag (issue 18's done-when) --------


def _simulate_and_identify(xml, tmp_path, capsys):
    import json

    from robolearn.cli import main

    data = tmp_path / "d.npz"
    assert main(["simulate", "--model", str(xml), "--samples", "4000", "--out", str(data), "-q"]) == 0
    capsys.readouterr()
    assert main(["identify", "--model", str(xml), "--data", str(data), "--truth", "--holdout", "0.3",
                 "--json"]) == 0
    captured = capsys.readouterr()
    return json.loads(captured.out), captured.err


@pytest.mark.parametrize("xml", [XARM7, PANDA], ids=lambda p: p.stem)
def test_published_arm_is_identified_exactly_with_no_flag(xml, tmp_path, capsys):
    out, err = _simulate_and_identify(xml, tmp_path, capsys)
    assert out["truth"]["relative_base_error"] < 1e-6
    assert max(out["heldout_nmse"].values()) < 1e-8
    meta = out["data_metadata"]
    assert meta["integrator"] in ("implicit", "implicitfast") and meta["timestep"] == 0.002
    assert {f["cause"] for f in out["diagnosis"]} == {"noise_floor"}
    assert "mesh file(s) missing" in err and "does not explain" not in err
    if xml == PANDA:  # the finger equality acts in every sample: a coupling, recorded and said so
        assert meta["coupling"] and "an equality coupling acting in every sample" in err
    else:  # the xArm7's wrist never slides cleanly: friction kept as channel, said so
        assert meta["friction_samples"] > 0 and "departure from Fc sign(dq)" in err


@pytest.mark.slow
@pytest.mark.parametrize("xml", [UR5E, IIWA14], ids=lambda p: p.stem)
def test_more_published_arms_are_identified_exactly(xml, tmp_path, capsys):
    out, err = _simulate_and_identify(xml, tmp_path, capsys)
    assert out["truth"]["relative_base_error"] < 1e-6 and max(out["heldout_nmse"].values()) < 1e-8
    assert "does not explain" not in err
