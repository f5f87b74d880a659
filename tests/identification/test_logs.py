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

import mujoco
import numpy as np
import pytest

from robolearn.cli import main
from robolearn.dataset import TorqueDataset
from robolearn.errors import DataFormatError, ParameterError
from robolearn.identification import OLS, load_robot
from robolearn.identification.excitation import FourierTrajectory
from robolearn.identification.metrics import relative_error
from robolearn.identification.truth import compare_to_truth, exact_dataset
from robolearn.logs import load_log, log_text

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
