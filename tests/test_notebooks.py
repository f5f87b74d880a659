"""Every notebook runs top to bottom (reduced setting, ROBOLEARN_QUICK=1) and shows a figure.

The notebooks are jupytext percent scripts. They are executed exactly as ``make notebooks``
executes them (``tools.run_notebooks``: nbclient in a fresh kernel named by the notebook's
own kernelspec header, the inline backend, no ``MPLBACKEND`` forced),
and the ``.ipynb`` it writes is checked: at least one ``image/png`` output, no error, and
none of the warnings a user should not see (tqdm without ipywidgets, GLFW/DISPLAY from a
GL probe).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import nbformat
import pytest

from tools import run_notebooks

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("[0-9][0-9]_*.py"))
UNWANTED = re.compile(r"TqdmWarning|IProgress not found|GLFW|DISPLAY|FigureCanvasAgg is non-interactive")


def _texts(output: dict) -> list[str]:
    if output.get("output_type") == "stream":
        return [output.get("text", "")]
    if output.get("output_type") == "error":
        return [output.get("ename", ""), output.get("evalue", ""), *output.get("traceback", [])]
    data = output.get("data", {})
    return [str(data.get("text/plain", ""))]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes_and_shows_figures(path, tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"} | {"ROBOLEARN_QUICK": "1"}
    nb = nbformat.read(run_notebooks.run(path, tmp_path, env=env, timeout=300), as_version=4)
    assert nb.metadata["kernelspec"]["name"] == "python3"
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    errors = [o for o in outputs if o.get("output_type") == "error"]
    assert not errors, errors[0]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert images, f"{path.name} shows no figure"
    unwanted = [t for o in outputs for t in _texts(o) if UNWANTED.search(t)]
    assert not unwanted, unwanted
    saved = sorted(p.name for p in tmp_path.rglob("*.png"))
    assert saved, f"{path.name} saved no figure under ROBOLEARN_OUT"


def test_the_makefile_runs_the_same_path():
    makefile = (Path(__file__).resolve().parents[1] / "Makefile").read_text(encoding="utf-8")
    recipe = makefile.split("\nnotebooks:", 1)[1].split("\n\n", 1)[0]
    assert "-m tools.run_notebooks" in recipe and "jupytext" not in recipe


def test_a_notebook_without_kernelspec_is_refused(tmp_path):
    bare = tmp_path / "99_bare.py"
    bare.write_text("# ---\n# jupyter:\n#   jupytext:\n#     text_representation:\n"
                    "#       extension: .py\n#       format_name: percent\n# ---\n\n# %%\nprint(1)\n")
    with pytest.raises(run_notebooks.NotebookError, match="no kernelspec"):
        run_notebooks.run(bare, tmp_path / "out")


def test_notebooks_are_stored_without_outputs():
    assert len(NOTEBOOKS) == 6
    for path in NOTEBOOKS:
        text = path.read_text(encoding="utf-8")
        assert text.startswith("# ---\n# jupyter:"), f"{path.name} is not a jupytext percent script"
        assert "format_name: percent" in text
        # tools.run_notebooks (make notebooks) starts the kernel the header names.
        header = text.split("\n# ---\n", 1)[0]
        assert "#   kernelspec:\n" in header and "#     name: python3" in header, path.name
        # What a notebook prints about its results, it also checks.
        assert "\nassert " in text, f"{path.name} asserts nothing it prints"
        # Notebooks choose the inline backend; forcing Agg would hide every figure.
        assert "matplotlib.use(" not in text, path.name
