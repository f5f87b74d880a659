"""Hostile run folders: pickles, flipped bytes, edited numbers, missing, extra and foreign
files, the previous format, and kills before the first commit (issue 20).

The contract: nothing is ever unpickled; every corruption of a run folder is refused on
``--resume`` (or by ``search plot``) with one ``error:`` line naming the file, or the run
ends bitwise equal to the uninterrupted one; kill-and-resume at any iteration, for every
method, ends bitwise equal.
"""

from __future__ import annotations

import ast
import json
import os
import pickle
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from robolearn.errors import DataFormatError
from robolearn.manifest import digest
from robolearn.policy_search.config import RunConfig
from robolearn.policy_search.objectives import Quadratic
from robolearn.policy_search.runner import run_experiment
from tests.adversarial._harness import REPO, assert_refused, run_cli
from tests.policy_search._runs import Stop, interrupted

QUAD = Quadratic(center=[2.0, -1.0, 0.5])
CFG = RunConfig(trials=2, iterations=5, samples=4, sigma0=1.0, alpha=0.05, objective=QUAD.spec())
METHODS = {"pg": {"alpha": 0.05}, "natural": {}, "em": {}, "cma": {}}


def _interrupted(path: Path, at: int = 3, cfg: RunConfig = CFG) -> None:
    interrupted(path, cfg, QUAD, at)


def _arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path / "results.npz", allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict[str, np.ndarray]:
    d = tmp_path_factory.mktemp("ref") / "r"
    run_experiment(CFG, d, objective=QUAD)
    return _arrays(d)


# ------------------------------------------------------------------ kill and resume


@pytest.mark.parametrize("method", list(METHODS))
def test_kill_and_resume_at_every_iteration_is_bitwise(tmp_path, method):
    cfg = RunConfig(method=method, trials=2, iterations=5, samples=5, sigma0=1.0,
                    objective=QUAD.spec(), **METHODS[method])
    ref = run_experiment(cfg, None, objective=QUAD)["arrays"]
    for at in range(1, cfg.iterations):
        d = tmp_path / f"at{at}"
        _interrupted(d, at, cfg)
        run_experiment(cfg, d, objective=QUAD, resume=True)
        assert _same(_arrays(d), ref), (method, at)
    # twice interrupted, and resumed once more after finishing: still the same numbers
    d = tmp_path / "twice"
    _interrupted(d, 1, cfg)
    with pytest.raises(Stop):
        run_experiment(cfg, d, objective=QUAD, resume=True,
                       callback=lambda it, _: (_ for _ in ()).throw(Stop) if it == 3 else None)
    run_experiment(cfg, d, objective=QUAD, resume=True)
    run_experiment(cfg, d, objective=QUAD, resume=True)
    assert _same(_arrays(d), ref)


def test_killed_before_the_first_commit_resumes_from_the_start(tmp_path, reference):
    d = tmp_path / "r"
    _interrupted(d, 3)
    (d / "manifest.json").unlink()  # a kill between config.json and the first commit
    run_experiment(CFG, d, objective=QUAD, resume=True)
    assert _same(_arrays(d), reference)
    # logs written after the last commit (killed before committing them) are rewritten
    d = tmp_path / "s"
    _interrupted(d, 2)
    committed = json.loads((d / "manifest.json").read_text())
    shutil.copy(d / "log" / "iter_0002.json", d / "log" / "iter_0003.json")
    shutil.copy(d / "log" / "iter_0002.json", d / "log" / "iter_0004.json")
    assert committed["iteration"] == 2
    run_experiment(CFG, d, objective=QUAD, resume=True)
    assert _same(_arrays(d), reference)


# ------------------------------------------------------------------ pickles


_MARK = "PWNED_BY_PICKLE"


class _Evil:
    def __init__(self, target: str) -> None:
        self.target = target

    def __reduce__(self):
        return (os.system, (f"touch {self.target}",))


def test_a_poisoned_folder_never_executes_its_pickle(tmp_path):
    marker = tmp_path / _MARK
    evil = pickle.dumps(_Evil(str(marker)))
    # the previous format: refused with its version, the pickle never opened
    d = tmp_path / "legacy"
    _interrupted(d)
    (d / "manifest.json").unlink()
    (d / "checkpoint.pkl").write_bytes(evil)
    cfg = json.loads((d / "config.json").read_text())
    (d / "config.json").write_text(json.dumps(cfg | {"robolearn_version": "0.9.1"}))
    o = run_cli(["search", "run", "--out", str(d), "--resume", "-q"], tmp_path)
    assert_refused(o, "checkpoint.pkl", "robolearn 0.9.1", "format 2", "never")
    o = run_cli(["search", "plot", str(d), "--out", str(tmp_path / "f.png"), "-q"], tmp_path)
    assert_refused(o, "checkpoint.pkl", "robolearn 0.9.1")
    # the pickle in place of every file resume or plot reads
    d = tmp_path / "done"
    run_experiment(CFG, d, objective=QUAD)
    for rel in ("config.json", "manifest.json", "log/iter_0002.json", "results.npz",
                "summary.json"):
        e = tmp_path / f"e_{rel.replace('/', '_')}"
        shutil.copytree(d, e)
        (e / rel).write_bytes(evil)
        for argv in (["search", "run", "--out", str(e), "--resume", "-q"],
                     ["search", "plot", str(e), "--out", str(tmp_path / "f.png"), "-q"]):
            o = run_cli(argv, tmp_path)
            if argv[1] == "plot" and rel not in ("manifest.json", "results.npz", "summary.json"):
                continue  # plot reads only the committed results
            assert_refused(o, rel.split("/")[-1])
    # results.npz holding a pickled object array
    e = tmp_path / "objects"
    shutil.copytree(d, e)
    np.savez(e / "results.npz", mean_returns=np.array([_Evil(str(marker))], dtype=object))
    with pytest.raises(DataFormatError):
        from robolearn.policy_search.rundir import load_run
        load_run(e)
    assert not marker.exists()


def test_no_reader_of_the_project_unpickles():
    """No np.load without allow_pickle=False; pickle.loads only of worker results in memory."""
    for path in sorted((REPO / "robolearn").rglob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if not isinstance(node, ast.Call) or not isinstance(node.func, ast.Attribute):
                continue
            name = ast.unparse(node.func)
            if name in ("np.load", "numpy.load"):
                kw = {k.arg: ast.unparse(k.value) for k in node.keywords}
                assert kw.get("allow_pickle") == "False", f"{path}:{node.lineno}"
            if name in ("pickle.load", "pickle.Unpickler", "joblib.load", "torch.load"):
                raise AssertionError(f"{path}:{node.lineno} reads a pickle from a file")
            if name == "pickle.loads":  # only the worker payloads the runner made itself
                assert path.name in ("runner.py", "trial.py"), f"{path}:{node.lineno}"


# ------------------------------------------------------------------ corruption


def _resume_outcome(folder: Path, cwd: Path):
    return run_cli(["search", "run", "--out", str(folder), "--resume", "-q"], cwd)


def _positions(n: int, k: int = 12) -> list[int]:
    return sorted({int(i) for i in np.linspace(0, n - 1, k)})


def test_every_flipped_byte_is_refused_or_harmless(tmp_path, reference):
    base = tmp_path / "base"
    _interrupted(base, 3)
    files = [p.relative_to(base).as_posix() for p in sorted(base.rglob("*"))
             if p.is_file() and p.name != ".lock"]
    assert set(files) >= {"config.json", "manifest.json", "log/iter_0001.json", "log/iter_0003.json"}
    refused = 0
    for rel in files:
        data = (base / rel).read_bytes()
        for pos in _positions(len(data)):
            d = tmp_path / "case"
            shutil.rmtree(d, ignore_errors=True)
            shutil.copytree(base, d)
            flipped = bytearray(data)
            flipped[pos] ^= 0x01
            (d / rel).write_bytes(bytes(flipped))
            o = _resume_outcome(d, tmp_path)
            if o.code == 0:
                assert _same(_arrays(d), reference), (rel, pos)
            else:
                assert o.code == 2 and o.err.count("\n") == 1, o.describe()
                assert "Traceback" not in o.err and rel.split("/")[-1] in o.err, o.describe()
                refused += 1
    assert refused >= len(files) * 8  # nearly every flip is caught by the manifest


def _edit_number(path: Path) -> None:
    """Change one digit of the last return in a log (still valid JSON)."""
    text = path.read_text()
    m = list(re.finditer(r"\d(?=[,\]])", text))[-1]
    digit = "1" if m.group() != "1" else "2"
    path.write_text(text[:m.start()] + digit + text[m.end():])


def test_single_edits_missing_extra_and_foreign_files_name_the_file(tmp_path):
    base = tmp_path / "base"
    _interrupted(base, 3)
    other = tmp_path / "other"
    _interrupted(other, 3, RunConfig.from_dict(CFG.to_dict() | {"seed": 5}))

    def case(name, mutate, *needles):
        d = tmp_path / name
        shutil.copytree(base, d)
        mutate(d)
        assert_refused(_resume_outcome(d, tmp_path), *needles)

    case("edit", lambda d: _edit_number(d / "log" / "iter_0002.json"), "iter_0002.json",
         "differs from manifest.json")
    case("missing", lambda d: (d / "log" / "iter_0001.json").unlink(), "iter_0001.json", "missing")
    case("extra", lambda d: (d / "log" / "notes.txt").write_text("x"), "notes.txt", "extra")
    case("beyond", lambda d: shutil.copy(d / "log" / "iter_0001.json", d / "log" / "iter_0099.json"),
         "iter_0099.json", "extra")
    case("foreign log", lambda d: shutil.copy(other / "log" / "iter_0002.json",
                                              d / "log" / "iter_0002.json"), "iter_0002.json")
    case("foreign manifest", lambda d: shutil.copy(other / "manifest.json", d / "manifest.json"),
         "manifest.json", "another configuration")
    case("config", lambda d: (d / "config.json").write_text(
        (d / "config.json").read_text().replace('"seed": 0', '"seed": 1')), "config.json")
    case("results early", lambda d: shutil.copy(d / "config.json", d / "results.npz"),
         "results.npz", "not listed")
    case("symlinked log", lambda d: ((d / "log" / "iter_0001.json").unlink(),
                                     (d / "log" / "iter_0001.json").symlink_to(
                                         base / "log" / "iter_0001.json")), "iter_0001.json")

    # an edit with a consistently recomputed manifest: the replay itself refuses it
    def forged(d):
        _edit_number(d / "log" / "iter_0002.json")
        m = json.loads((d / "manifest.json").read_text())
        m["files"]["log/iter_0002.json"] = digest((d / "log" / "iter_0002.json").read_bytes())
        (d / "manifest.json").write_text(json.dumps(m))

    case("forged", forged, "does not replay")

    def forged_state(d):
        m = json.loads((d / "manifest.json").read_text())
        m["trials"][0]["mean"][0] += 1e-12
        (d / "manifest.json").write_text(json.dumps(m))

    case("forged state", forged_state, "manifest.json", "replayed")


def test_plot_verifies_the_committed_results(tmp_path):
    d = tmp_path / "r"
    run_experiment(CFG, d, objective=QUAD)
    fig = tmp_path / "f.png"
    for rel in ("results.npz", "summary.json"):
        e = tmp_path / f"e_{rel}"
        shutil.copytree(d, e)
        data = bytearray((e / rel).read_bytes())
        data[len(data) // 2] ^= 0x10
        (e / rel).write_bytes(bytes(data))
        assert_refused(run_cli(["search", "plot", str(e), "--out", str(fig), "-q"], tmp_path),
                       rel, "differs from manifest.json")
    e = tmp_path / "unfinished"
    _interrupted(e, 2)
    assert_refused(run_cli(["search", "plot", str(e), "--out", str(fig), "-q"], tmp_path),
                   "not a finished run")
