"""Outputs and run folders that cannot be turned against their user, and bounded reads (issue 31).

Planted symbolic links, FIFOs and foreign files at every path the run folder and the
writers touch are one ``error:`` line naming the path (the victim untouched, nothing
created outside the folder); crafted manifests (huge counts, deep nesting, long
integers, a FIFO) are refused at once, never replayed, read forever or a traceback.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from robolearn.errors import DataFormatError, ParameterError, RobolearnError
from robolearn.io import (
    atomic_write_bytes,
    clean_temporaries,
    output_dir,
    output_file,
    parse_json,
    read_json,
    special_file,
    temporary_name,
)
from robolearn.policy_search.config import RunConfig
from robolearn.policy_search.objectives import Quadratic
from robolearn.policy_search.rundir import RunDir
from tests.adversarial._harness import assert_refused, run_cli
from tests.policy_search._runs import interrupted

QUAD = Quadratic(center=[2.0, -1.0, 0.5])
CFG = RunConfig(trials=2, iterations=5, samples=4, sigma0=1.0, alpha=0.05, objective=QUAD.spec())
RUN = ["search", "run", "--trials", "1", "--iterations", "1",
       "--samples", "2", "-q"]


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("base") / "run"
    interrupted(d, CFG, QUAD, 3)
    return d


def _copy(base: Path, tmp_path: Path, name: str) -> Path:
    d = tmp_path / name
    shutil.copytree(base, d, symlinks=True)
    return d


def _resume(d: Path, cwd: Path):
    return run_cli(["search", "run", "--out", str(d), "--resume", "-q"], cwd, timeout=30)


def _rehash(d: Path, mutate) -> None:
    """Edit the manifest as an attacker would: consistently, so only the bounds can refuse it."""
    m = json.loads((d / "manifest.json").read_text())
    mutate(m)
    (d / "manifest.json").write_text(json.dumps(m))


# ------------------------------------------------------------------ the lock and log/


def test_a_planted_lock_link_never_clobbers_its_target(tmp_path, base):
    victim = tmp_path / "victim"
    victim.write_text("precious\n")
    for resume in (False, True):
        d = _copy(base, tmp_path, f"link{resume}")
        (d / ".lock").unlink()
        (d / ".lock").symlink_to(victim)
        argv = ["search", "run", "--out", str(d), "--resume", "-q"] if resume else [*RUN, "--out", str(d)]
        o = run_cli(argv, tmp_path, timeout=30)
        assert o.code == 2 and o.err.count("\n") == 1 and ".lock" in o.err, o.describe()
        assert "symbolic link" in o.err, o.describe()
        assert victim.read_text() == "precious\n"
    # a dangling link: no file appears where it points
    d = _copy(base, tmp_path, "dangling")
    (d / ".lock").unlink()
    (d / ".lock").symlink_to(tmp_path / "outside")
    assert_refused(_resume(d, tmp_path), ".lock", "symbolic link")
    assert not (tmp_path / "outside").exists()


def test_a_fifo_lock_and_a_linked_log_folder_are_refused(tmp_path, base):
    d = _copy(base, tmp_path, "fifo")
    (d / ".lock").unlink()
    os.mkfifo(d / ".lock")
    assert_refused(_resume(d, tmp_path), ".lock", "FIFO")
    outside = tmp_path / "elsewhere"
    shutil.copytree(base / "log", outside)
    d = _copy(base, tmp_path, "loglink")
    shutil.rmtree(d / "log")
    (d / "log").symlink_to(outside)
    before = sorted(p.name for p in outside.iterdir())
    assert_refused(_resume(d, tmp_path), "log", "symbolic link")
    assert sorted(p.name for p in outside.iterdir()) == before
    # a fresh run into a folder whose log/ is a link: refused before the first log
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    (fresh / "log").symlink_to(outside)
    assert_refused(run_cli([*RUN, "--out", str(fresh)], tmp_path), "log", "symbolic link")
    assert sorted(p.name for p in outside.iterdir()) == before


def test_links_and_special_files_at_every_committed_name_are_refused(tmp_path, base):
    victim = tmp_path / "victim"
    victim.write_text("precious\n")
    for name in ("manifest.json", "config.json", "summary.json", "results.npz", "log/iter_0004.json"):
        d = _copy(base, tmp_path, name.replace("/", "_"))
        (d / name).unlink(missing_ok=True)
        (d / name).symlink_to(victim)
        o = _resume(d, tmp_path)
        assert o.code == 2 and o.err.count("\n") == 1 and Path(name).name in o.err, (name, o.describe())
        assert victim.read_text() == "precious\n"
    for name in ("manifest.json", "summary.json"):
        d = _copy(base, tmp_path, "fifo_" + name)
        (d / name).unlink(missing_ok=True)
        os.mkfifo(d / name)
        t = time.monotonic()
        o = _resume(d, tmp_path)
        assert o.code == 2 and o.err.count("\n") == 1 and name in o.err, (name, o.describe())
        assert time.monotonic() - t < 20


def test_out_refuses_root_and_foreign_non_empty_folders(tmp_path):
    assert_refused(run_cli([*RUN, "--out", "/"], tmp_path), "--out", "root")
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("x")
    assert_refused(run_cli([*RUN, "--out", str(home)], tmp_path), "not a run folder", "thesis.tex")
    assert sorted(p.name for p in home.iterdir()) == ["thesis.tex"]
    # an empty folder, and one holding only a killed run's lock, are fine
    empty = tmp_path / "empty"
    empty.mkdir()
    assert run_cli([*RUN, "--out", str(empty)], tmp_path, timeout=60).code == 0
    with pytest.raises(ParameterError, match="not a run folder"):
        RunDir(home).acquire()


# ------------------------------------------------------------------ crafted manifests


@pytest.mark.parametrize("value", ["1000000000", "1000000000000000000", "1e400", "4" * 5000])
def test_crafted_iteration_counts_are_refused_before_any_replay(tmp_path, base, value):
    d = _copy(base, tmp_path, "count")
    text = (d / "manifest.json").read_text()
    m = json.loads(text)
    (d / "manifest.json").write_text(text.replace(f'"iteration": {m["iteration"]}', f'"iteration": {value}'))
    t = time.monotonic()
    o = _resume(d, tmp_path)
    assert_refused(o, "manifest.json")
    assert "internal error" not in o.err
    assert time.monotonic() - t < 20
    if len(value) > 100:
        assert "out of range" in o.err


def test_deep_nesting_and_long_integers_are_out_of_range_not_internal(tmp_path, base):
    d = _copy(base, tmp_path, "deep")
    _rehash(d, lambda m: m.update(trials=None))
    (d / "manifest.json").write_text((d / "manifest.json").read_text()[:-1]
                                     + ', "x": ' + "[" * 200_000 + "]" * 200_000 + "}")
    assert_refused(_resume(d, tmp_path), "manifest.json", "nested deeper")
    d = _copy(base, tmp_path, "digits")
    (d / "manifest.json").write_text((d / "manifest.json").read_text()[:-2] + ', "x": ' + "7" * 5000 + "}")
    assert_refused(_resume(d, tmp_path), "manifest.json", "out of range")
    # the same bounds in the library
    with pytest.raises(DataFormatError, match="nested deeper"):
        parse_json("[" * 100_000 + "]" * 100_000, "x.json")
    with pytest.raises(DataFormatError, match="out of range"):
        parse_json("-" + "1" * 5000, "x.json")
    assert parse_json('{"a": "[[[[[[", "b": [1, {"c": 2}]}', "x.json") == {"a": "[[[[[[", "b": [1, {"c": 2}]}


def test_special_files_are_never_read(tmp_path):
    fifo = tmp_path / "manifest.json"
    os.mkfifo(fifo)
    t = time.monotonic()
    with pytest.raises(DataFormatError, match="not a regular file"):
        read_json(fifo)
    with pytest.raises(DataFormatError, match="not a regular file"):
        read_json("/dev/zero")
    assert time.monotonic() - t < 5
    big = tmp_path / "big.json"
    big.write_text("[" + "0," * 1000 + "0]")
    with pytest.raises(DataFormatError, match="limit"):
        read_json(big, max_bytes=100)


def test_too_many_files_in_a_manifest_are_refused(tmp_path, base):
    d = _copy(base, tmp_path, "files")
    _rehash(d, lambda m: m["files"].update({f"log/iter_{i:04d}.json": "0" * 64 for i in range(9, 10_009)}))
    assert_refused(_resume(d, tmp_path), "manifest.json", "inconsistent")


# ------------------------------------------------------------------ outputs


def test_outputs_refuse_special_files_and_links(tmp_path):
    for dev in ("/dev/full", "/dev/null", "/dev/zero"):
        if os.path.exists(dev):
            assert "device" in special_file(dev)
            with pytest.raises(ParameterError, match="device"):
                output_file(dev, "--out")
            with pytest.raises(RobolearnError, match="device"):
                atomic_write_bytes(dev, b"x")
    fifo = tmp_path / "out.npz"
    os.mkfifo(fifo)
    victim = tmp_path / "victim.npz"
    victim.write_bytes(b"precious")
    link = tmp_path / "link.npz"
    link.symlink_to(victim)
    for p, why in ((fifo, "FIFO"), (link, "symbolic link")):
        with pytest.raises(ParameterError, match=why):
            output_file(p, "--out")
        with pytest.raises(RobolearnError, match=why):
            atomic_write_bytes(p, b"x")
        o = run_cli(["simulate", "--model", "spinbot", "--out", str(p), "--samples", "20", "-q"], tmp_path)
        assert_refused(o, str(p), why)
    assert victim.read_bytes() == b"precious" and fifo.is_fifo()
    with pytest.raises(ParameterError, match="root"):
        output_dir("/", "--out")


def test_a_killed_writers_temporaries_are_removed_by_the_next_write(tmp_path):
    out = tmp_path / "data.npz"
    dead = os.fork()
    if dead == 0:  # a writer that dies before its rename
        os._exit(0)
    os.waitpid(dead, 0)
    stale = out.parent / f".data.npz.{dead:08x}{'0' * 24}.tmp"
    stale.write_bytes(b"half")
    live = temporary_name(out)  # ours: a write in flight, kept
    live.write_bytes(b"half")
    other = tmp_path / ".data.npz.notes.tmp"  # not an atomic writer's name: kept
    other.write_text("x")
    o = run_cli(["simulate", "--model", "spinbot", "--out", str(out), "--samples", "20", "-q"], tmp_path,
                timeout=60)
    assert o.code == 0, o.describe()
    assert not stale.exists() and live.exists() and other.exists()
    live.unlink()
    assert clean_temporaries(out) == []
    with np.load(out, allow_pickle=False) as z:
        assert z["q"].shape[0] == 20


def test_the_run_lock_is_exclusive_and_names_its_holder(tmp_path):
    d = tmp_path / "run"
    with RunDir(d):
        with pytest.raises(ParameterError, match=f"in use by another 'search run' \\(pid {os.getpid()}\\)"):
            RunDir(d).acquire()
    with RunDir(d):  # released: acquired again
        assert (d / ".lock").read_text().strip() == str(os.getpid())
