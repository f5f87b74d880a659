"""CSV robot logs (``robolearn.logs``) on simulated data whose truth is known.

The data: the 3R URDF arm of ``arms.py`` follows a Fourier-series trajectory (0.2 Hz, four
harmonics, about +-0.75 rad); positions, velocities and accelerations are the series'
analytic values at each timestamp and the torques are MuJoCo's ``mj_inverse`` there
(constraints off), so the identification target is exactly the URDF's own parameters.
Timestamps are 500 Hz, optionally with uniform jitter of +-25 % of the interval; noise is
Gaussian, sigma 1e-4 rad on positions, 1e-3 rad/s on velocities and 0.02 N m on torques
(about 5 % of the smallest joint's torque RMS of 0.39 / 0.40 / 0.089 N m).
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from robolearn.cli import main
from robolearn.dataset import TorqueDataset, load_dataset
from robolearn.errors import DataFormatError, ParameterError
from robolearn.identification import OLS, identify, load_robot
from robolearn.identification.diagnosis import log_noise_floor
from robolearn.identification.excitation import FourierTrajectory
from robolearn.identification.metrics import relative_error
from robolearn.identification.truth import compare_to_truth, exact_dataset
from robolearn.logs import (
    FilterSpec,
    dead_channels,
    excitation_cutoff,
    find_gaps,
    load_log,
    log_text,
    map_columns,
    read_signals,
    read_times,
    resample,
    smooth,
    stale_rows,
    torque_noise,
    velocity_lag,
)
from robolearn.table import read_table

from .arms import arm_urdf

RATE = 500.0
SECONDS = 20.0
NOISE = {"q": 1e-4, "dq": 1e-3, "u": 0.02}


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "arm3.urdf"
    path.write_text(arm_urdf())
    return path


def _run(arm, *, jitter: float = 0.0, noise: bool = False, seed: int = 0):
    """Timestamps and the truth (q, dq, ddq, u) at them, with noise on what a log records."""
    robot = load_robot(arm)
    rng = np.random.default_rng(seed)
    traj = FourierTrajectory(np.zeros(3), rng.uniform(-0.6, 0.6, (3, 4)), rng.uniform(-0.6, 0.6, (3, 4)), 0.2)
    n = int(SECONDS * RATE)
    t = (np.arange(n) + rng.uniform(-jitter, jitter, n)) / RATE
    q, dq, ddq = traj(t)
    m = robot.mj_model
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    u = robot.mj_inverse(q, dq, ddq)
    truth = TorqueDataset(q, dq, ddq, u, rate=RATE, joint_names=robot.joint_names)
    if noise:
        q, dq, u = (x + rng.normal(0, NOISE[k], x.shape) for k, x in (("q", q), ("dq", dq), ("u", u)))
    recorded = TorqueDataset(q, dq, ddq, u, rate=RATE, joint_names=robot.joint_names)
    return robot, t, truth, recorded


def _identify(arm, log) -> tuple[float, float]:
    """Relative base-parameter error against the URDF and relative torque error on fresh
    noise-free states."""
    est = OLS(arm).fit(log.X, log.u)
    check = exact_dataset(arm, 500, seed=9)
    return (compare_to_truth(est)["relative_base_error"],
            relative_error(est.predict(check.X), check.u))


def test_noise_free_log_recovers_the_signals_and_says_what_it_estimated(arm, tmp_path):
    robot, t, truth, _ = _run(arm)
    path = tmp_path / "js.csv"
    path.write_text(log_text(truth, times=t, channels=("q", "u")))
    log = load_log(path, robot.joint_names, cutoff=20.0)
    info = log.metadata["log"]
    assert info["layout"] == "joint_states" and info["resampled"] is False
    assert info["time_column"] == "__time"
    assert info["joint_columns"]["j2"] == {"q": "/joint_states/j2/position", "u": "/joint_states/j2/effort"}
    assert info["filter"] == {"kind": "butterworth", "order": 4, "cutoff_hz": 20.0, "cutoff_source": "given",
                              "zero_phase": "scipy.signal.filtfilt (forwards and backwards)",
                              "edge_padding_samples": 150}
    assert info["estimated"] == {"dq": "central differences of the filtered positions",
                                 "ddq": "central differences of the filtered positions (second derivative)"}
    trim = info["trimmed_samples_each_end"]
    assert trim == 75 and log.n_samples == truth.n_samples - 2 * trim
    assert log.rate == pytest.approx(RATE, rel=1e-12)
    keep = slice(trim, -trim)
    # the filter passes the 0.8 Hz band; what is left is the central differences' h^2 error
    np.testing.assert_allclose(log.q, truth.q[keep], rtol=0, atol=1e-7)
    np.testing.assert_allclose(log.u, truth.u[keep], rtol=0, atol=1e-6)
    np.testing.assert_allclose(log.dq, truth.dq[keep], rtol=0, atol=5e-5)
    np.testing.assert_allclose(log.ddq, truth.ddq[keep], rtol=0, atol=1e-3)
    assert json.loads(json.dumps(log.metadata)) == log.metadata


def test_joint_states_log_with_jitter_noise_and_no_accelerations_identifies(arm, tmp_path):
    """The done-when: jittered joint_states log, noisy, no accelerations: base parameters
    within 1 % of the URDF's, torques on fresh states within 1 % (measured: 0.28 % and 0.14 %)."""
    robot, t, _, rec = _run(arm, jitter=0.25, noise=True, seed=1)
    path = tmp_path / "js.csv"
    path.write_text(log_text(rec, times=t, channels=("q", "dq", "u")))
    log = load_log(path, robot.joint_names, cutoff=10.0)
    info = log.metadata["log"]
    assert info["resampled"]["reason"] == "uneven timestamps"
    assert info["resampled"]["method"] == "cubic spline"
    assert info["interval_s"]["min"] < 0.0016 and info["interval_s"]["max"] > 0.0024
    assert info["estimated"] == {"ddq": "central differences of the filtered measured velocities"}
    assert info["filtered"] == ["q", "dq", "u"]
    base_error, torque_error = _identify(arm, log)
    assert base_error < 0.01 and torque_error < 0.01


def test_plain_layout_without_velocities_identifies(arm, tmp_path):
    """Positions and torques only: within 1.5 % (measured 0.52 % / 0.27 % Butterworth,
    0.45 % / 0.28 % Savitzky-Golay, window 51)."""
    robot, t, _, rec = _run(arm, jitter=0.25, noise=True, seed=2)
    path = tmp_path / "plain.csv"
    path.write_text(log_text(rec, layout="plain", times=t, channels=("q", "u")))
    assert path.read_text().splitlines()[0] == "t,q_1,u_1,q_2,u_2,q_3,u_3"
    for smoother in ("butterworth", "savgol"):
        log = load_log(path, robot.joint_names, cutoff=10.0, smoother=smoother, savgol_window=51)
        assert log.joint_names == robot.joint_names and log.metadata["log"]["layout"] == "plain"
        base_error, torque_error = _identify(arm, log)
        assert base_error < 0.015 and torque_error < 0.015, smoother


def test_columns_map_to_the_model_by_name(arm, tmp_path):
    robot, t, truth, _ = _run(arm)
    text = log_text(truth, times=t, channels=("q", "u"), prefix="/robot/joint_states")
    lines = [line.split(",") for line in text.splitlines()]
    order = [0, 5, 6, 1, 3, 4, 2]  # shuffled columns ...
    extra = ["/robot/joint_states/gripper/position"] + ["0.01"] * (len(lines) - 1)  # ... and a gripper
    path = tmp_path / "shuffled.csv"
    path.write_text("\n".join(",".join([row[k] for k in order] + [extra[i]]) for i, row in enumerate(lines)))
    log = load_log(path, robot.joint_names)
    assert log.joint_names == ("j1", "j2", "j3")
    assert log.metadata["log"]["ignored_joints"] == ["gripper"]
    plain = load_log(tmp_path / "shuffled.csv")  # no model: the file's joints in file order
    assert plain.joint_names == ("j3", "j1", "j2")
    assert plain.metadata["log"]["ignored_joints"] == ["gripper"]  # a position, no effort
    with pytest.raises(DataFormatError, match=r"shuffled.csv, line 1: no columns for the model's joints "
                       r"elbow \(the file has joints j3, j1, j2, gripper\)"):
        load_log(path, ("j1", "j2", "elbow"))
    with pytest.raises(DataFormatError, match="no effort column for joints gripper"):
        load_log(path, ("j1", "gripper"))


def test_identify_cli_reads_a_log(arm, tmp_path, capsys):
    _, t, _, rec = _run(arm, jitter=0.25, noise=True, seed=1)
    path = tmp_path / "js.csv"
    path.write_text(log_text(rec, times=t, channels=("q", "dq", "u")))
    assert main(["identify", "--model", str(arm), "--data", str(path), "--format", "log",
                 "--cutoff", "10", "--truth", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["truth"]["relative_base_error"] < 0.02
    assert out["data_metadata"]["log"]["resampled"]["reason"] == "uneven timestamps"


def _write(tmp_path, text: str):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    return path


def test_bad_logs_are_refused_naming_file_line_and_column(tmp_path):
    body = "".join(f"{k * 0.002},{k * 0.01},{k * 0.1}\n" for k in range(10))
    with pytest.raises(DataFormatError, match="bad.csv, line 1: no time column"):
        load_log(_write(tmp_path, "x,q_1,u_1\n" + body))
    rows = body.splitlines()
    rows[3] = "0.006,abc,0.3"
    with pytest.raises(DataFormatError, match=r"bad.csv, line 5, column 2: not a number: 'abc'"):
        load_log(_write(tmp_path, "t,q_1,u_1\n" + "\n".join(rows) + "\n"))
    rows = body.splitlines()
    rows[4] = "0.006,0.04,0.4"
    with pytest.raises(DataFormatError, match=r"line 6, column 1: time 0.006 s does not increase"):
        load_log(_write(tmp_path, "t,q_1,u_1\n" + "\n".join(rows) + "\n"))
    with pytest.raises(DataFormatError, match="line 4: 2 fields, the header has 3"):
        load_log(_write(tmp_path, "t,q_1,u_1\n0,0,0\n0.1,0,\n0.2,0\n0.3,0,0\n"))
    with pytest.raises(DataFormatError, match="1 joints .* but the model has 2"):
        load_log(_write(tmp_path, "t,q_1,u_1\n" + body), ("a", "b"))
    with pytest.raises(DataFormatError, match="3 data rows; a log needs at least 4"):
        load_log(_write(tmp_path, "t,q_1,u_1\n0,0,0\n1,0,0\n2,0,0\n"))
    with pytest.raises(ParameterError, match="cutoff: 300 Hz is at or above the Nyquist frequency 250 Hz"):
        load_log(_write(tmp_path, "t,q_1,u_1\n" + body), cutoff=300.0)
    with pytest.raises(DataFormatError, match="unknown time unit 'h'"):
        load_log(_write(tmp_path, "t [h],q_1,u_1\n" + body))


def test_rostopic_nanosecond_time_and_time_units(tmp_path):
    t = np.arange(200) * 0.002
    q = np.sin(t)
    for name, scale in (("%time", 1e9), ("time [ms]", 1e3), ("stamp", 1.0)):
        text = f"{name},q_1,u_1\n" + "".join(f"{a * scale:.0f},{b},{b}\n" if scale == 1e9 else
                                              f"{a * scale},{b},{b}\n" for a, b in zip(t, q, strict=True))
        log = load_log(_write(tmp_path, text), cutoff=20.0)
        assert log.rate == pytest.approx(500.0), name


# --- the stages, one by one ---------------------------------------------------------------------

KINOVA = Path(__file__).parent / "data" / "kinova_gen3"  # trimmed real logs, origin in README.md


def _table(tmp_path, text: str):
    return read_table(_write(tmp_path, text), fmt="log")


def test_map_columns_finds_time_layout_and_joints(tmp_path):
    table = _table(tmp_path, "Time,Position1,Velocity1,Torque1,TorqueSm1,Position2,Torque2,TorqueSm2\n"
                             "0,0,0,0,0,0,0,0\n")
    cols = map_columns(table, ("a", "b"))
    assert (cols.layout, cols.time, cols.joints) == ("numbered", 0, ("a", "b"))
    assert cols.columns == {"a": {"q": 1, "dq": 2, "u": 3}, "b": {"q": 5, "u": 6}}
    assert cols.measured == {"dq": False, "ddq": False} and cols.groups() == ["q", "u"]
    sm = map_columns(table, ("a", "b"), effort="TorqueSm")
    assert sm.columns["a"]["u"] == 4 and sm.columns["b"]["u"] == 7
    assert map_columns(table, time_unit="ms").time_scale == 1e-3


def test_two_columns_for_one_quantity_are_one_error_naming_both(tmp_path):
    with pytest.raises(DataFormatError, match=r"bad.csv, line 1, column 4: columns '/js/j1/effort' "
                       r"\(column 3\) and '/js/j1/torque' \(column 4\) are both joint j1's effort"):
        map_columns(_table(tmp_path, "t,/js/j1/position,/js/j1/effort,/js/j1/torque\n0,0,0,0\n"), ("j1",))
    with pytest.raises(DataFormatError, match=r"columns 't' \(column 1\) and 'header.stamp' \(column 2\) "
                       r"are all time columns: choose one with time_column="):
        map_columns(_table(tmp_path, "t,header.stamp,q_1,u_1\n0,0,0,0\n"))
    assert map_columns(_table(tmp_path, "t,header.stamp,q_1,u_1\n0,0,0,0\n"), time_column="t").time == 0
    with pytest.raises(DataFormatError, match=r"columns 'u1' \(column 4\) and 'u_q1' \(column 5\) are "
                       r"both u of joint 'q1'"):  # the data-set reader too
        load_dataset(_write(tmp_path, "q1,dq1,ddq1,u1,u_q1\n0,0,0,0,0\n1,1,1,1,1\n"))


def test_joint_map_and_unique_suffix_match(tmp_path, arm):
    robot, t, truth, _ = _run(arm)
    text = log_text(truth, times=t, channels=("q", "u"))
    path = tmp_path / "panda.csv"
    renamed = text
    for old, new in (("/j1/", "/panda_j1/"), ("/j2/", "/panda_j2/"), ("/j3/", "/arm-j3/")):
        renamed = renamed.replace(old, new)
    path.write_text(renamed)
    log = load_log(path, robot.joint_names, cutoff=20.0)
    assert log.joint_names == ("j1", "j2", "j3")
    np.testing.assert_array_equal(log.u, load_log(_write(tmp_path, text), robot.joint_names, cutoff=20.0).u)
    assert ("log joints matched to the model's by a unique name suffix: panda_j1=j1, panda_j2=j2, arm-j3=j3"
            in log.metadata["log"]["notes"])
    mapped = load_log(path, robot.joint_names, cutoff=20.0, joint_map={"arm-j3": "j3", "panda_j1": "j1"})
    assert mapped.metadata["log"]["notes"][0].endswith("suffix: panda_j2=j2")
    fingers = tmp_path / "fingers.csv"  # a Franka export: panda_joint1.. and panda_finger_joint1..
    franka = text.replace("/j1/", "/panda_joint1/").replace("/j2/", "/panda_joint2/").replace(
        "/j3/", "/panda_finger_joint1/")
    lines = franka.splitlines()
    extra = ",".join(c.replace("panda_finger_joint1", "panda_joint3") for c in lines[0].split(",")[-2:])
    fingers.write_text("\n".join([lines[0] + "," + extra]
                                 + [r + "," + ",".join(r.split(",")[-2:]) for r in lines[1:]]) + "\n")
    franka_log = load_log(fingers, ("joint1", "joint2", "joint3"), cutoff=20.0)
    assert franka_log.metadata["log"]["ignored_joints"] == ["panda_finger_joint1"]
    assert franka_log.metadata["log"]["notes"][0].endswith(
        "suffix: panda_joint1=joint1, panda_joint2=joint2, panda_joint3=joint3")
    other = tmp_path / "two.csv"  # two file joints end in j1: ambiguous, map it
    other.write_text(text.replace("/j2/", "/left_j1/").replace("/j1/", "/right_j1/"))
    with pytest.raises(DataFormatError, match=r"the model's joint 'j1' matches the file's joints right_j1, "
                       r"left_j1 by suffix: map it with joint_map \(--joint-map right_j1=j1\)"):
        load_log(other, robot.joint_names)
    with pytest.raises(ParameterError, match="joint_map: 'elbow' is no joint of"):
        load_log(path, robot.joint_names, joint_map={"elbow": "j1"})
    with pytest.raises(ParameterError, match="joint_map: 'x' is no joint of the model"):
        load_log(path, robot.joint_names, joint_map={"panda_j1": "x"})
    for bad in ("panda_j1=j1", {"panda_j1": 1}, [("panda_j1", "j1")]):
        with pytest.raises(ParameterError, match=r"joint_map: must map file joint names to model joint"):
            load_log(path, robot.joint_names, joint_map=bad)
    with pytest.raises(ParameterError, match="time_unit: must be a string"):
        load_log(path, robot.joint_names, time_unit=1e-3)


def test_read_times_is_exact_for_epoch_nanoseconds_and_strict(tmp_path):
    stamps = [1_700_000_000_123_456_789 + 2_000_000 * k for k in range(6)]
    table = _table(tmp_path, "%time,q_1,u_1\n" + "".join(f"{s},{k},{k}\n" for k, s in enumerate(stamps)))
    t = read_times(table, map_columns(table))
    np.testing.assert_array_equal(t, np.arange(6) * 0.002)  # exact: float64 alone would keep 256 ns steps
    bare = _table(tmp_path, "time,q_1,u_1\n" + "".join(f"{s},{k},{k}\n" for k, s in enumerate(stamps)))
    with pytest.raises(DataFormatError, match=r"line 2, column 1: time 1700000000123456789 is beyond 1e15 s: "
                       r"nanoseconds\? state the unit in the header \(time \[ns\]\)"):
        read_times(bare, map_columns(bare))
    for token in ("1_000", "\u0661\u0662", "\uff11", "0x10"):
        bad = _table(tmp_path, f"t,q_1,u_1\n0,0,0\n{token},1,1\n")
        with pytest.raises(DataFormatError, match=r"line 3, column 1: not a number"):
            read_times(bad, map_columns(bad))
        with pytest.raises(DataFormatError, match=r"line 3, column 2: not a number"):
            load_log(_write(tmp_path, f"t,q_1,u_1\n0,0,0\n0.1,{token},1\n0.2,2,2\n0.3,1,0\n"))


def test_dead_channels_of_real_kinova_logs_are_one_error_naming_file_and_columns():
    with pytest.raises(DataFormatError, match=r"RunTrajectory1.csv, column 22: dead channel: 'Torque7' "
                       r"\(column 22, joint q7's effort, spread 6.1e-05 against 1.2\); a log needs live "
                       r"channels \(choose another effort channel with effort=, --effort\)"):
        load_log(KINOVA / "RunTrajectory1.csv", time_unit="ms", trim=50)
    with pytest.raises(DataFormatError, match=r"RunTrajectory1.csv, column 23: dead channel: 'TorqueSm1' "
                       r"\(column 23, joint q1's effort, constant 0\);"):
        load_log(KINOVA / "RunTrajectory1.csv", time_unit="ms", effort="TorqueSm", trim=50)
    with pytest.raises(DataFormatError, match=r"RecordTrajectory_quadratic.csv, column 23: dead channels: "
                       + ", ".join(rf"'TorqueSm{k}' \(column {22 + k}, joint q{k}'s effort, constant 0\)"
                                   for k in range(1, 8))):
        load_log(KINOVA / "RecordTrajectory_quadratic.csv", time_unit="ms", effort="TorqueSm", trim=50)
    # the live channel of another file reads
    log = load_log(KINOVA / "opti_traj_testing1.csv", time_unit="ms", effort="TorqueSm")
    assert log.n_joints == 7 and log.rate == pytest.approx(1000.0)


def test_stale_rows_are_dropped_with_a_note(arm, tmp_path):
    """5.5 % stale repeats (every channel equal to the row before, a later timestamp): dropped,
    resampled, identified as well as the clean log (measured 0.23 % against 0.27 %)."""
    robot, t, _, rec = _run(arm, noise=True, seed=1)
    rng = np.random.default_rng(3)
    src = np.arange(t.size)
    for k in np.flatnonzero(rng.random(t.size) < 0.055):
        src[k] = src[k - 1] if k else 0
    stale = rec.subset(src)
    assert stale_rows({"q": stale.q, "u": stale.u}).sum() == np.sum(src[1:] == src[:-1])
    log = load_log(_write(tmp_path, log_text(stale, times=t, channels=("q", "dq", "u"))), robot.joint_names)
    info = log.metadata["log"]
    assert info["stale_rows_dropped"] == np.sum(src[1:] == src[:-1]) > 0.05 * t.size
    assert info["notes"][0].startswith(f"dropped {info['stale_rows_dropped']} stale rows (6.2%) that repeat")
    assert info["resampled"]["reason"] == "uneven timestamps" and log.rate == pytest.approx(RATE)
    assert _identify(arm, log)[0] < 0.005


def test_gaps_are_reported_refused_or_split(arm, tmp_path):
    """A 2 s dropout of a 20 s log (issue 31: silently 6.07 relative base error at a mean-interval
    rate of 450 Hz): refused naming the option; split, it identifies as the gap-free log does."""
    robot, t, _, rec = _run(arm, noise=True, seed=1)
    median, at = find_gaps(t)
    assert median == pytest.approx(1 / RATE) and at.size == 0
    for gap in (2.0, 0.2):
        keep = ~((t > 9) & (t < 9 + gap))
        path = _write(tmp_path, log_text(rec.subset(keep), times=t[keep], channels=("q", "dq", "u")))
        line = int(np.argmax(~keep)) + 2
        with pytest.raises(DataFormatError, match=rf"bad.csv, line {line}, column 1: a gap of {gap:g} s "
                           rf"\({gap * RATE:g} median intervals of 0.002 s\) after time 9 s; gaps above 10 "
                           r"intervals are not interpolated: gaps='split' \(--gaps split\)"):
            load_log(path, robot.joint_names)
        log = load_log(path, robot.joint_names, gaps="split")
        info = log.metadata["log"]
        assert log.rate == pytest.approx(RATE) and info["segments"]["count"] == 2
        assert info["resampled"] is False  # both segments are evenly sampled
        assert info["gaps"]["largest_s"] == pytest.approx(gap, abs=0.003)
        assert _identify(arm, log)[0] < 0.005, gap
    keep = np.ones(t.size, dtype=bool)
    keep[4000:4004] = False  # 5 intervals: reported and interpolated
    log = load_log(_write(tmp_path, log_text(rec.subset(keep), times=t[keep], channels=("q", "dq", "u"))),
                   robot.joint_names)
    assert any(n.startswith("1 gaps above 1.5 median intervals (2 ms) in the timestamps, the largest 0.01 s "
                            "before line 4002; interpolated") for n in log.metadata["log"]["notes"])
    with pytest.raises(ParameterError, match="gaps: unknown 'fill'"):
        load_log(_write(tmp_path, "t,q_1,u_1\n"), gaps="fill")


def test_default_cutoff_comes_from_the_excitation_spectrum(arm, tmp_path):
    """The trajectory's harmonics reach 0.8 Hz: the cutoff is 10x the 99 % power edge, reported."""
    robot, t, _, rec = _run(arm, noise=True, seed=1)
    log = load_log(_write(tmp_path, log_text(rec, times=t, channels=("q", "dq", "u"))), robot.joint_names)
    f = log.metadata["log"]["filter"]
    cutoff, edge = excitation_cutoff(rec.q, RATE)
    assert f["cutoff_hz"] == pytest.approx(cutoff) and cutoff == pytest.approx(10 * edge)
    assert 0.6 <= edge <= 0.9
    assert f["cutoff_source"].startswith(f"excitation spectrum: 99% of the positions' power lies below "
                                         f"{edge:.3g}")
    assert log.metadata["log"]["notes"][-1].startswith(f"low-pass cutoff {cutoff:.3g} Hz chosen from")
    assert excitation_cutoff(rec.q[:, :1] * 0, RATE)[0] == 20.0  # nothing moves: the former default
    sine = np.sin(2 * np.pi * 40.0 * np.arange(2000) / 1000.0)[:, None]
    assert excitation_cutoff(sine, 1000.0)[0] == pytest.approx(400.0)  # capped at 0.4 of the rate
    real = load_log(KINOVA / "opti_traj_testing1.csv", time_unit="ms", effort="TorqueSm")
    # 2 s of a sub-hertz motion (measured: 99 % of the power below 1.0 Hz, cutoff 10 Hz)
    assert real.metadata["log"]["filter"]["cutoff_hz"] == pytest.approx(10.0, abs=0.5)
    assert "below 1 Hz" in real.metadata["log"]["filter"]["cutoff_source"]


def test_velocity_lag_is_estimated_reported_and_compensated_on_a_real_log(tmp_path):
    """The Kinova log's velocity is a backward difference of the position at 1 ms: it lags by half
    a sample. Delayed by 5 more rows it lags by 5.5 ms, and compensation gives back the
    undelayed velocity."""
    real = load_log(KINOVA / "opti_traj_testing1.csv", time_unit="ms", effort="TorqueSm")
    assert real.metadata["log"]["velocity_lag"]["seconds"] == pytest.approx(0.5e-3, abs=0.15e-3)
    rows = (KINOVA / "opti_traj_testing1.csv").read_text().splitlines()
    cells = [r.split(",") for r in rows]
    late = [cells[0]] + [c[:8] + cells[max(k - 5, 1)][8:15] + c[15:] for k, c in enumerate(cells[1:], 1)]
    path = tmp_path / "late.csv"
    path.write_text("\n".join(",".join(c) for c in late) + "\n")
    log = load_log(path, time_unit="ms", effort="TorqueSm")
    lag = log.metadata["log"]["velocity_lag"]
    assert lag["seconds"] == pytest.approx(5.5e-3, abs=0.3e-3) and not lag["compensated"]
    assert any(n.startswith("the logged velocity lags the derivative of the position by 5.")
               and n.endswith("compensate_lag (--compensate-lag) shifts it")
               for n in log.metadata["log"]["notes"])
    fixed = load_log(path, time_unit="ms", effort="TorqueSm", compensate_lag=True)
    assert fixed.metadata["log"]["velocity_lag"]["compensated"]
    assert "; compensated" in " ".join(fixed.metadata["log"]["notes"])
    # the shifted velocity is the undelayed one, half a sample earlier
    off, fixed_off = np.abs(log.dq - real.dq).max(), np.abs(fixed.dq - real.dq).max()
    assert fixed_off < 0.4 * off


def test_torque_noise_comes_from_the_unfiltered_torque(arm, tmp_path):
    robot, t, _, rec = _run(arm, noise=True, seed=1)
    log = load_log(_write(tmp_path, log_text(rec, times=t, channels=("q", "dq", "u"))), robot.joint_names)
    np.testing.assert_allclose(log.metadata["log"]["torque_noise"]["sigma"], NOISE["u"], rtol=0.05)
    # on the real log: the torque's content above the 10 Hz band (a brick-wall split of the
    # Hann-windowed spectrum here, not the reader's Butterworth), spread over the whole band: within
    # 25 % (measured 0.5-20 % lower: the Butterworth's transition band keeps some of it)
    real = load_log(KINOVA / "opti_traj_testing1.csv", time_unit="ms", effort="TorqueSm", cutoff=10.0,
                    trim=0)
    raw = np.loadtxt(KINOVA / "opti_traj_testing1.csv", delimiter=",", skiprows=1)[:, 15:22]
    raw = raw[~stale_rows({"u": raw})]
    n = raw.shape[0]
    raw = raw - (raw[0] + np.outer(np.arange(n) / (n - 1), raw[-1] - raw[0]))  # no step at the wrap
    window = np.hanning(n)[:, None]
    spectrum = np.fft.rfft(raw * window, axis=0)
    high = np.fft.rfftfreq(n, 1e-3) > 10.0
    power = 2 * np.sum(np.abs(spectrum[high]) ** 2, axis=0) / n ** 2 / np.mean(window ** 2)
    np.testing.assert_allclose(real.metadata["log"]["torque_noise"]["sigma"], np.sqrt(power / (1 - 10 / 500)),
                               rtol=0.25)


def test_torque_noise_alone_never_names_a_cause(arm, tmp_path):
    """Torque noise of 0.3 N m (up to 3x a joint's torque RMS) and nothing else wrong: every joint
    is at the noise floor of the unfiltered torque, no warning blames the model."""
    _, t, truth, rec = _run(arm, noise=True, seed=1)
    noisy = rec.replace(u=truth.u + np.random.default_rng(5).normal(0, 0.3, truth.u.shape))
    path = _write(tmp_path, log_text(noisy, times=t, channels=("q", "dq", "u")))
    result = identify(arm, str(path), fmt="log", holdout=0.3)
    findings = result.summary["diagnosis"]
    assert [f["cause"] for f in findings] == ["noise_floor"] * 3
    assert {f["floor_source"] for f in findings} == {"unfiltered torque"}
    # no misfit warning (the column choice and the periodic hold-out notes quote nMSE too)
    assert not [w for w in result.warnings if "above the noise floor" in w or "does not explain" in w]
    floor = log_noise_floor(result.evaluation.metadata, result.evaluation.u)
    assert floor is None or floor.shape == (3,)
    assert log_noise_floor({"log": {"torque_noise": {"sigma": [0.1, 0.2]}}}, np.ones((4, 3))) is None


def test_a_log_read_as_a_data_set_names_the_fix(arm, tmp_path, capsys):
    _, t, truth, _ = _run(arm)
    for layout in ("plain", "joint_states"):
        path = tmp_path / f"{layout}.csv"
        path.write_text(log_text(truth, layout=layout, times=t, channels=("q", "dq", "u")))
        assert main(["identify", "--model", str(arm), "--data", str(path)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.endswith("so this looks like a robot log: read it with --format "
                                                     "log (fmt='log')\n"), err


def test_resample_lag_and_noise_stages_on_closed_forms():
    """resample: a cubic spline is exact on a cubic; velocity_lag: a pure delay of a sum of sines;
    torque_noise: white noise of known sigma on a slow signal."""
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 2, 400))
    grid, out = resample(t, {"q": np.column_stack([t ** 3 - t, 2 * t])}, 100.0)
    assert grid[0] == t[0] and np.allclose(np.diff(grid), 0.01)
    np.testing.assert_allclose(out["q"], np.column_stack([grid ** 3 - grid, 2 * grid]), atol=1e-9)
    rate, delay = 1000.0, 4.2e-3
    k = np.arange(8000) / rate
    q = np.column_stack([np.sin(2 * np.pi * 0.3 * k) + 0.3 * np.sin(2 * np.pi * 0.7 * k + 1),
                         np.cos(2 * np.pi * 0.5 * k)])
    late = k - delay
    dq = np.column_stack([2 * np.pi * 0.3 * np.cos(2 * np.pi * 0.3 * late)
                          + 0.3 * 2 * np.pi * 0.7 * np.cos(2 * np.pi * 0.7 * late + 1),
                          -2 * np.pi * 0.5 * np.sin(2 * np.pi * 0.5 * late)])
    spec = FilterSpec("butterworth", rate, 5.0, 4, 21, 3)
    lag, per_joint = velocity_lag(q, dq, spec, trim=600)
    assert lag == pytest.approx(delay, abs=2e-5) and per_joint == pytest.approx([delay] * 2, abs=2e-5)
    u = np.sin(2 * np.pi * 0.4 * k)[:, None] + rng.normal(0, 0.05, (k.size, 1))
    sigma = torque_noise(u, smooth(u, spec), spec)
    assert sigma == pytest.approx([0.05], rel=0.03)


def test_dead_channels_and_signals_stages(tmp_path):
    body = "".join(f"{k * 0.002},{np.sin(k / 9):.6f},{k % 7},{0.25}\n" for k in range(50))
    table = _table(tmp_path, "t,q_1,dq_1,u_1\n" + body)
    cols = map_columns(table)
    signals = read_signals(table, cols)
    assert set(signals) == {"q", "dq", "u"} and signals["dq"][:8, 0].tolist() == [0, 1, 2, 3, 4, 5, 6, 0]
    with pytest.raises(DataFormatError, match=r"bad.csv, column 4: dead channel: 'u_1' \(column 4, joint "
                       r"q1's effort, constant 0.25\)"):
        dead_channels(table, cols, signals)
    dead_channels(table, cols, {"q": signals["q"], "dq": signals["dq"]})  # the live ones pass
    rows = "".join(f"{k},{k},{k % 3},0.5,{k % 5}\n" for k in range(9))
    still = _table(tmp_path, "t,q_1,u_1,q_2,u_2\n" + rows)
    cols = map_columns(still)
    with pytest.raises(DataFormatError, match=r"dead channel: 'q_2' \(column 4, joint q2's position, "
                       r"constant 0.5\); a log needs live channels \(a joint that does not move is not"):
        dead_channels(still, cols, read_signals(still, cols))


def test_stale_rows_of_a_real_log_are_dropped_with_their_line():
    log = load_log(KINOVA / "opti_traj_testing1.csv", time_unit="ms", effort="TorqueSm")
    info = log.metadata["log"]
    assert info["stale_rows_dropped"] == 2 and info["file_rows"] == 2000
    assert info["notes"][0] == ("dropped 2 stale rows (0.1%) that repeat the previous row in every channel "
                                "(first at line 197)")


def test_identify_cli_takes_the_log_options(arm, tmp_path, capsys):
    _, t, _, rec = _run(arm, noise=True, seed=1)
    text = log_text(rec, times=t * 1e3, channels=("q", "dq", "u"))  # in ms, joints renamed
    path = tmp_path / "renamed.csv"
    path.write_text(text.replace("/j1/", "/a/").replace("/j2/", "/b/").replace("/j3/", "/c/"))
    base = ["identify", "--model", str(arm), "--data", str(path), "--format", "log", "--time-unit", "ms"]
    assert main([*base, "--truth", "--json", "--joint-map", "a=j1,b=j2", "--joint-map", "c=j3",
                 "--compensate-lag"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    log = out["data_metadata"]["log"]
    assert log["velocity_lag"]["compensated"]
    assert log["joint_columns"]["j3"]["q"] == "/joint_states/c/position"
    assert out["truth"]["relative_base_error"] < 0.01
    assert "warning: low-pass cutoff 8.5 Hz chosen from the excitation's spectrum" in captured.err
    assert main(base) == 2  # no map: the renamed joints are missing
    assert "map names with joint_map (--joint-map FILE_JOINT=MODEL_JOINT)" in capsys.readouterr().err
