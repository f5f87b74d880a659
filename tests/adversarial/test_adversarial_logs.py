"""Ambiguous, gapped and non-ASCII robot logs and numbers (issue 31, item 5): one clean line each.

The campaign's cases: two effort columns for one joint (the last one was used silently,
nMSE 1.5e22), a 2 s dropout in a 20 s log (exit 0, relative base error 6.07), ``1_000`` and
Arabic-Indic digits read as numbers, ``throw reward --theta=1_0`` taken as 10, and a ROS
``%time`` column in epoch nanoseconds refused as "absurd". The log is the 3R URDF arm of
``tests/identification/arms.py`` on a Fourier trajectory, torques from ``mj_inverse``.
"""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from robolearn.cli import build_parser
from robolearn.dataset import TorqueDataset
from robolearn.identification import load_robot
from robolearn.identification.excitation import FourierTrajectory
from robolearn.logs import log_text
from tests.adversarial._cases import BASE, leaf_parsers
from tests.adversarial._harness import assert_ok, assert_refused, run_cli
from tests.identification.arms import arm_urdf

RATE = 500.0


@pytest.fixture(scope="module")
def arm_log(tmp_path_factory):
    """``(urdf, timestamps, data set)`` of a noise-free 12 s log."""
    root = tmp_path_factory.mktemp("arm")
    urdf = root / "arm3.urdf"
    urdf.write_text(arm_urdf())
    robot = load_robot(urdf)
    rng = np.random.default_rng(0)
    traj = FourierTrajectory(np.zeros(3), rng.uniform(-0.6, 0.6, (3, 4)), rng.uniform(-0.6, 0.6, (3, 4)), 0.2)
    t = np.arange(int(12 * RATE)) / RATE
    q, dq, ddq = traj(t)
    robot.mj_model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    ds = TorqueDataset(q, dq, ddq, robot.mj_inverse(q, dq, ddq), rate=RATE, joint_names=robot.joint_names)
    return urdf, t, ds


def _identify(urdf, path, *more):
    return ["identify", "--model", str(urdf), "--data", str(path), "--format", "log", "--cutoff", "10",
            *more]


def test_two_effort_columns_for_one_joint_are_one_error_naming_both(arm_log, tmp_path):
    urdf, t, ds = arm_log
    lines = log_text(ds, times=t, channels=("q", "u")).splitlines()
    rows = [line + "," + line.split(",")[2] for line in lines[1:]]
    path = tmp_path / "two.csv"
    path.write_text("\n".join([lines[0] + ",/joint_states/j1/torque", *rows]) + "\n")
    o = run_cli(_identify(urdf, path), tmp_path, timeout=60)
    assert_refused(o, "two.csv, line 1, column 8", "'/joint_states/j1/effort' (column 3)",
                   "'/joint_states/j1/torque' (column 8) are both joint j1's effort")


@pytest.mark.parametrize("gap", [2.0, 0.2])
def test_a_gap_is_refused_naming_the_option_and_split_on_request(arm_log, tmp_path, gap):
    urdf, t, ds = arm_log
    keep = ~((t > 5) & (t < 5 + gap))
    path = tmp_path / "gap.csv"
    path.write_text(log_text(ds.subset(keep), times=t[keep], channels=("q", "u")))
    o = run_cli(_identify(urdf, path), tmp_path, timeout=60)
    assert_refused(o, "gap.csv, line", f"a gap of {gap:g} s", "--gaps split", "--max-gap")
    o = run_cli(_identify(urdf, path, "--gaps", "split", "--truth", "--json"), tmp_path, timeout=120)
    assert_ok(o)
    assert "split at 1 gaps above 10 median intervals into 2 segments" in o.err
    assert json.loads(o.out)["truth"]["relative_base_error"] < 1e-3


@pytest.mark.parametrize("token", ["1_000", "\u0661\u0660", "\uff11", "1e1_0"])
def test_non_ascii_and_underscored_numbers_are_refused_in_every_reader(arm_log, tmp_path, token):
    urdf, t, ds = arm_log
    lines = log_text(ds, times=t, channels=("q", "u")).splitlines()
    cells = lines[5].split(",")
    cells[2] = token
    lines[5] = ",".join(cells)
    path = tmp_path / "log.csv"
    path.write_text("\n".join(lines) + "\n")
    assert_refused(run_cli(_identify(urdf, path), tmp_path, timeout=60),
                   "log.csv, line 6, column 3: not a number")
    data = tmp_path / "d.csv"  # a data set and a course file
    data.write_text(f"q1,dq1,ddq1,u1\n0,0,0,0\n1,{token},1,1\n")
    assert_refused(run_cli(["identify", "--model", str(urdf), "--data", str(data)], tmp_path),
                   "d.csv, line 3, column 2: not a number")
    course = tmp_path / "d.txt"
    course.write_text(f"0 1\n0 {token}\n0 1\n0 1\n")
    assert_refused(run_cli(["spinbot", "identify", str(course)], tmp_path), "d.txt, line 2, column 2")


def test_epoch_nanosecond_ros_time_is_read(arm_log, tmp_path):
    urdf, t, ds = arm_log
    lines = log_text(ds, times=t, channels=("q", "u")).splitlines()
    stamps = 1_700_000_000_000_000_000 + np.round(t * 1e9).astype(np.int64)
    rows = [f"{s}," + line.split(",", 1)[1] for s, line in zip(stamps, lines[1:], strict=True)]
    path = tmp_path / "ros.csv"
    path.write_text("\n".join(["%time," + lines[0].split(",", 1)[1], *rows]) + "\n")
    o = run_cli(_identify(urdf, path, "--truth", "--json"), tmp_path, timeout=60)
    assert_ok(o)
    out = json.loads(o.out)
    assert out["truth"]["relative_base_error"] < 1e-3
    assert out["data_metadata"]["log"]["resampled"] is False  # exact times: no spurious jitter
    bare = tmp_path / "bare.csv"
    bare.write_text(path.read_text().replace("%time,", "time,", 1))
    assert_refused(run_cli(_identify(urdf, bare), tmp_path), "bare.csv, line 2, column 1",
                   "nanoseconds? state the unit", "--time-unit")


def test_dead_channel_and_log_without_format_name_the_fix(arm_log, tmp_path):
    urdf, t, ds = arm_log
    dead = ds.replace(u=np.column_stack([ds.u[:, 0], np.full(ds.n_samples, 0.5), ds.u[:, 2]]))
    path = tmp_path / "dead.csv"
    path.write_text(log_text(dead, times=t, channels=("q", "u")))
    assert_refused(run_cli(_identify(urdf, path), tmp_path), "dead.csv, column 5: dead channel: "
                   "'/joint_states/j2/effort' (column 5, joint j2's effort, constant 0.5)")
    plain = tmp_path / "plain.csv"
    plain.write_text(log_text(ds, layout="plain", times=t, channels=("q", "dq", "u")))
    assert_refused(run_cli(["identify", "--model", str(urdf), "--data", str(plain)], tmp_path),
                   "plain.csv, line 1", "looks like a robot log: read it with --format log")
    for bad in ("j1", "j1=", "=j1", "a=b,a=c"):
        assert_refused(run_cli(_identify(urdf, path, "--joint-map", bad), tmp_path), "--joint-map")
    assert_refused(run_cli(["identify", "--model", str(urdf), "--data", str(plain), "--gaps", "split"],
                           tmp_path), "--gaps")


@pytest.mark.parametrize("text", ["1_0", "\u0661", "\uff11", "1e1_0"])
def test_every_numeric_option_parses_strictly(text, capsys):
    """Each int and float option of each command refuses the text at parse time (one
    ``invalid ... value`` line, exit 2), before any work."""
    parser = build_parser()
    checked = 0
    for command, leaf in leaf_parsers(parser):
        for action in leaf._actions:
            if not action.option_strings or getattr(action.type, "__name__", "") not in ("float", "int"):
                continue
            nargs = action.nargs if isinstance(action.nargs, int) else 1
            with pytest.raises(SystemExit) as exc:
                parser.parse_args([*command.split(), action.option_strings[-1], *[text] * nargs])
            err = capsys.readouterr().err
            assert exc.value.code == 2 and err.count("\n") == 1, (command, action.option_strings, err)
            assert f"invalid {action.type.__name__} value: {text!r}" in err, err
            checked += 1
    assert checked > 20  # every command's numeric options


def test_throw_theta_and_custom_number_types_are_strict(tmp_path):
    theta = ",".join(["1_0"] + ["0"] * 9)
    assert_refused(run_cli(["throw", "reward", f"--theta={theta}"], tmp_path), "--theta", "'1_0'")
    assert_refused(run_cli(["spinbot", "simulate", "--samples", "\u0661\u0660", "--out", "x.txt"], tmp_path),
                   "--samples", "invalid int value")
    base = ["gridworld", "solve", *BASE["gridworld solve"]]
    assert_refused(run_cli([*base, "--horizon", "1_0"], tmp_path), "--horizon")
