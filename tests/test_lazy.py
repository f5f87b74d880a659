"""Light strand imports (robolearn.lazy): no heavy dependency, and a bounded import time."""

from __future__ import annotations

import json
import subprocess
import sys
import time
import types

import pytest

from robolearn import lazy

STRANDS = ("spinbot", "simulate", "identification", "gridworld", "throw", "policy_search",
           "exploration")
#: What no strand may import on ``import robolearn.<strand>`` (each costs 0.2-2 s).
HEAVY = ("scipy", "scipy.signal", "sklearn", "cvxpy", "matplotlib", "mujoco", "pinocchio",
         "dm_control", "gymnasium", "dask", "cma")
#: The import-time target over a bare interpreter, in seconds (on an idle machine).
TARGET = 0.3


def _loaded(strand: str) -> list[str]:
    code = (f"import json, sys, robolearn.{strand}; "
            f"print(json.dumps(sorted(set(sys.modules) & set({list(HEAVY)!r}))))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(proc.stdout)


@pytest.mark.parametrize("strand", STRANDS)
def test_a_strand_imports_no_heavy_dependency(strand):
    assert _loaded(strand) == []


def _best(codes: dict[str, str], runs: int = 3) -> dict[str, float]:
    """The fastest of ``runs`` wall times of each snippet, run in turn (a load spike then
    slows one run of each rather than every run of one)."""
    best = dict.fromkeys(codes, float("inf"))
    for _ in range(runs):
        for key, code in codes.items():
            start = time.perf_counter()
            subprocess.run([sys.executable, "-c", code], check=True)
            best[key] = min(best[key], time.perf_counter() - start)
    return best


#: numpy's import time on an idle machine (s); every strand may pay it.
NUMPY_IDLE = 0.1


def test_each_strand_imports_within_the_target_over_a_bare_interpreter():
    """Minimum of three runs minus a bare ``python -c pass``, below numpy's own import
    time plus the target. A loaded machine slows every import alike, so the target is
    scaled by how much slower numpy imports than on an idle machine (never below 1);
    scipy.signal alone costs about ten numpy imports."""
    best = _best({"bare": "pass", "numpy": "import numpy",
                  **{s: f"import robolearn.{s}" for s in STRANDS}})
    numpy = best["numpy"] - best["bare"]
    bound = numpy + TARGET * max(1.0, numpy / NUMPY_IDLE)
    took = {s: round(best[s] - best["bare"], 3) for s in STRANDS}
    assert all(t < bound for t in took.values()), (took, f"bound {bound:.3f} s")


def test_names_load_on_first_use_and_a_function_keeps_its_name():
    code = ("import sys, robolearn.identification as i, robolearn.simulate as s; "
            "assert 'robolearn.simulate.tracking' not in sys.modules; "
            "f = s.simulate; assert callable(f) and 'robolearn.simulate.tracking' in sys.modules; "
            "from robolearn.identification import base_parameters; "
            "import robolearn.identification.base_params; "
            "assert i.base_parameters is base_parameters and callable(base_parameters); "
            "assert 'OLS' in dir(i) and 'simulate' in dir(s)")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_name_that_is_also_a_submodule_is_refused():
    from robolearn import lazy

    module = types.ModuleType("robolearn_lazy_shadow")
    sys.modules[module.__name__] = module
    try:
        with pytest.raises(ValueError, match=r"\['rig'\] are also submodule names"):
            lazy.exports(module.__name__, {"rig": ("rig",), "gains": ("default_gains",)})
        lazy.exports(module.__name__, {"rig": ("build_rig",)})  # named apart: fine
    finally:
        del sys.modules[module.__name__]


def test_an_unknown_name_is_an_attribute_error():
    import robolearn.simulate

    with pytest.raises(AttributeError, match="has no attribute 'simulat'"):
        robolearn.simulate.simulat  # noqa: B018
    module = types.ModuleType("robolearn_lazy_probe")
    sys.modules[module.__name__] = module
    try:
        getattr_, dir_, names = lazy.exports(module.__name__, {"json": ("dumps",)})
        with pytest.raises(ModuleNotFoundError):
            getattr_("dumps")  # robolearn_lazy_probe.json does not exist
        assert "dumps" in dir_() and names == ["dumps"]
    finally:
        del sys.modules[module.__name__]


def test_every_module_declares_its_public_names():
    """``__all__`` in every module (the API site documents it), each name defined there, and
    a strand exports no internal such as the recorder's CHUNK (issue 28)."""
    import ast
    import importlib
    from pathlib import Path

    root = Path(lazy.__file__).resolve().parent
    missing = []
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        targets = [t for node in tree.body if isinstance(node, ast.Assign | ast.AnnAssign)
                   for t in (node.targets if isinstance(node, ast.Assign) else [node.target])]
        names = [e for t in targets for e in (t.elts if isinstance(t, ast.Tuple) else [t])]
        if not any(isinstance(e, ast.Name) and e.id == "__all__" for e in names):
            missing.append(str(path.relative_to(root)))
    assert missing == []
    for name in ("robolearn.simulate.recording", "robolearn.validate", "robolearn.throw.packed"):
        module = importlib.import_module(name)
        assert all(hasattr(module, n) for n in module.__all__), name
    import robolearn.simulate

    assert "CHUNK" not in robolearn.simulate.__all__ and "record" in robolearn.simulate.__all__
