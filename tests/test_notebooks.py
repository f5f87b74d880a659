"""Every notebook runs top to bottom (reduced setting, ROBOLEARN_QUICK=1) and shows a figure.

The notebooks are jupytext percent scripts; they are executed with nbclient in a fresh
kernel, as Jupyter would, with the inline backend (no ``MPLBACKEND`` forced), and their
outputs are checked: at least one ``image/png`` output, no error, and none of the
warnings a user should not see (tqdm without ipywidgets, GLFW/DISPLAY from a GL probe).
"""

from __future__ import annotations

import re
from pathlib import Path

import jupytext
import pytest
from nbclient import NotebookClient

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
def test_notebook_executes_and_shows_figures(path, tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOLEARN_QUICK", "1")
    monkeypatch.setenv("ROBOLEARN_OUT", str(tmp_path))
    monkeypatch.delenv("MPLBACKEND", raising=False)
    nb = jupytext.read(path)
    client = NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}})
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    errors = [o for o in outputs if o.get("output_type") == "error"]
    assert not errors, errors[0]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert images, f"{path.name} shows no figure"
    unwanted = [t for o in outputs for t in _texts(o) if UNWANTED.search(t)]
    assert not unwanted, unwanted
    saved = sorted(p.name for p in tmp_path.rglob("*.png"))
    assert saved, f"{path.name} saved no figure under ROBOLEARN_OUT"
    assert not any(tmp_path.glob("*.ipynb"))


def test_notebooks_are_stored_without_outputs():
    assert len(NOTEBOOKS) == 6
    for path in NOTEBOOKS:
        text = path.read_text(encoding="utf-8")
        assert text.startswith("# ---\n# jupyter:"), f"{path.name} is not a jupytext percent script"
        assert "format_name: percent" in text
        # Notebooks choose the inline backend; forcing Agg would hide every figure.
        assert "matplotlib.use(" not in text, path.name
