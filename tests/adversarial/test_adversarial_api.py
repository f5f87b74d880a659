"""Hostile input to the Python API and to the writers (issue 20): the project's exceptions
(each also the matching built-in), MJCF values refused at load, symbolic-link loops,
scheduler addresses, writers that never write what the readers refuse, and multi-file
outputs that are written whole or not at all."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from robolearn.errors import (
    ArgumentTypeError,
    DataFormatError,
    MissingFileError,
    ModelError,
    ParameterError,
    RobolearnError,
)
from tests.adversarial._harness import assert_ok, assert_refused, run_cli


def test_errors_are_ours_and_the_builtins():
    from robolearn.gridworld import GridWorld
    from robolearn.spinbot import load_dataset

    for call, builtin in ((lambda: load_dataset(12345), TypeError),
                          (lambda: load_dataset(None), TypeError),
                          (lambda: load_dataset("/nonexistent/data.txt"), FileNotFoundError),
                          (lambda: GridWorld.load("/nonexistent"), FileNotFoundError),
                          (lambda: GridWorld.load(3.5), TypeError)):
        with pytest.raises(RobolearnError) as info:
            call()
        assert isinstance(info.value, builtin) and isinstance(info.value, ValueError)
    assert issubclass(DataFormatError, ValueError) and issubclass(MissingFileError, DataFormatError)
    assert issubclass(ArgumentTypeError, ParameterError) and issubclass(ArgumentTypeError, TypeError)
    e = MissingFileError("gone.txt")
    assert str(e) == "gone.txt: file not found" and e.filename == "gone.txt" and e.errno == 2


def _mjcf(tmp_path: Path, attrs: str = 'mass="1"', option: str = 'timestep="0.002"') -> Path:
    path = tmp_path / "m.xml"
    path.write_text(f'<mujoco><option {option}/><worldbody><body name="b">'
                    f'<joint name="j" type="hinge"/><geom type="sphere" size="0.1" {attrs}/>'
                    '</body></worldbody><actuator><motor joint="j"/></actuator></mujoco>')
    return path


@pytest.mark.parametrize("attrs,option,needle", [
    ('mass="inf"', 'timestep="0.002"', "body_mass of 'b' is inf"),
    ('mass="1e300"', 'timestep="0.002"', "absurd magnitude"),
    ('mass="1e13"', 'timestep="0.002"', "beyond 1e+12"),
    ('mass="1"', 'timestep="-0.002"', "timestep must be a positive"),
    ('mass="1"', 'timestep="0"', "timestep must be a positive"),
    ('mass="1"', 'timestep="0.002" gravity="0 0 -1e300"', "gravity"),
])
def test_mjcf_values_are_refused_at_load(tmp_path, attrs, option, needle):
    from robolearn.mjcf import compile_spec, load_spec

    path = _mjcf(tmp_path, attrs, option)
    with pytest.raises(ModelError, match=needle.replace("(", r"\(").replace("+", r"\+")):
        compile_spec(load_spec(path))
    o = run_cli(["simulate", "--model", str(path), "--samples", "20", "--out", "d.txt"], tmp_path)
    assert_refused(o, str(path), needle)


def test_shipped_models_pass_the_load_checks():
    from robolearn.mjcf import compile_spec, load_spec

    root = Path(__file__).resolve().parents[2] / "models"
    paths = sorted(root.rglob("*.xml"))
    assert len(paths) >= 3
    for path in paths:
        compile_spec(load_spec(path))


def test_symbolic_link_loops_are_one_error(tmp_path):
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    (tmp_path / "l.txt").symlink_to(tmp_path / "m.txt")
    (tmp_path / "m.txt").symlink_to(tmp_path / "l.txt")
    for argv in (["search", "run", "--out", "a/run", "--trials", "1"],
                 ["spinbot", "simulate", "--samples", "20", "--out", "a/d.txt"],
                 ["throw", "render", "--renderer", "schematic", "--out", "a/t.png"],
                 ["spinbot", "identify", "l.txt"]):
        o = run_cli(argv, tmp_path)
        assert_refused(o)
        assert "symbolic link" in o.err or "Too many levels" in o.err, o.describe()


@pytest.mark.parametrize("address", ["tcp://:8786", "tcp://host:99999", "tcp://host:0",
                                     "tcp://[::1", "tcp://host", "http://host:1", "tcp://h h:1",
                                     "tcp://host:80/x", "tcp://" + "a" * 300 + ":1", "inproc://x"])
def test_scheduler_addresses_are_parsed(tmp_path, address):
    o = run_cli(["search", "run", "--out", "r", "--trials", "1", "--scheduler", address], tmp_path)
    assert_refused(o, "scheduler", "not a Dask scheduler address")


def test_writers_never_write_what_the_readers_refuse(tmp_path):
    from robolearn.dataset import TorqueDataset, load_dataset, save_dataset

    o = run_cli(["spinbot", "simulate", "--samples", "20", "--m2", "1e8", "--g", "1e8",
                 "--out", "d.txt"], tmp_path)
    assert_refused(o, "d.txt", "not written", "absurd magnitude")
    z = np.zeros((2, 30))
    ds = TorqueDataset(q=z, dq=z, ddq=z, u=np.full((2, 30), 2e12))
    with pytest.raises(DataFormatError, match="not written"):
        save_dataset(ds, tmp_path / "x.npz")
    assert not (tmp_path / "x.npz").exists()
    ok = TorqueDataset(q=z, dq=z, ddq=z, u=np.full((2, 30), 1e12), rate=1e6)
    save_dataset(ok, tmp_path / "y.npz")
    assert load_dataset(tmp_path / "y.npz").rate == 1e6  # the bounds themselves round-trip
    with pytest.raises(DataFormatError, match="at most 1e\\+06"):
        TorqueDataset(q=z, dq=z, ddq=z, u=z, rate=2e6)


def test_a_failed_animation_leaves_no_filmstrip(tmp_path, monkeypatch):
    import robolearn.throw.render as render

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(render, "animation", broken)
    monkeypatch.setattr(render, "render_rollout", lambda result, model, index, **kw: [
        np.zeros((kw["height"], kw["width"], 3), np.uint8) for _ in index])
    (tmp_path / "keep.png").write_bytes(b"old")
    o = run_cli(["throw", "render", "--out", "keep.png", "--width", "32", "--height", "32"],
                tmp_path)
    assert o.code == 2 and "No space left" in o.err, o.describe()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.png"]
    assert (tmp_path / "keep.png").read_bytes() == b"old"  # the old file is untouched
    # and the same render without the failure writes all three
    monkeypatch.setattr(render, "animation", lambda theta, out_path, **kw: (
        Path(out_path).write_bytes(b"GIF89a"), Path(out_path))[1])
    o = run_cli(["throw", "render", "--out", "keep.png", "--width", "32", "--height", "32"],
                tmp_path)
    assert_ok(o)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.gif", "keep.pdf", "keep.png"]
    assert not [p for p in tmp_path.iterdir() if ".partial" in p.name]
    assert os.path.getsize(tmp_path / "keep.png") > 100


@pytest.mark.parametrize("kind", ["zero", "constant"])
def test_a_rank_deficient_fit_reports_no_interval(tmp_path, kind):
    import json

    from robolearn.dataset import TorqueDataset, save_dataset
    from robolearn.spinbot.sheet import fit_sheet_model

    z = np.zeros((50, 3))
    q = z if kind == "zero" else np.ones((50, 3))
    ds = TorqueDataset(q=q, dq=z, ddq=z, u=q)
    fit = fit_sheet_model(ds)
    assert fit.rank_ < 3
    assert all(v is None for v in fit.confidence_intervals().values())
    assert "rank deficient" in fit.ci_unavailable_
    save_dataset(ds, tmp_path / "d.txt")
    o = run_cli(["spinbot", "identify", "d.txt", "--json"], tmp_path)
    assert o.code == 0, o.describe()
    out = json.loads(o.out)
    assert out["ci95"] == {"m1": None, "m2": None, "g": None} and "rank deficient" in out["ci95_unavailable"]
    o = run_cli(["spinbot", "identify", "d.txt"], tmp_path)
    assert "(95% CI" not in o.out and "no confidence interval" in o.out


def test_a_full_rank_fit_keeps_its_intervals(course_data_path):
    from robolearn.spinbot import load_dataset
    from robolearn.spinbot.sheet import fit_sheet_model

    fit = fit_sheet_model(load_dataset(course_data_path))
    assert fit.rank_ == 3 and fit.ci_unavailable_ is None
    assert all(hi > lo for lo, hi in fit.confidence_intervals().values())
