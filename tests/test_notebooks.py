"""Every notebook runs top to bottom (reduced setting, ROBOLEARN_QUICK=1)."""

from __future__ import annotations

import os
from pathlib import Path

import jupytext
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("[0-9][0-9]_*.py"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOLEARN_QUICK", "1")
    monkeypatch.setenv("ROBOLEARN_OUT", str(tmp_path))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = jupytext.read(path)
    client = NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
    assert os.environ.get("ROBOLEARN_QUICK") == "1"


def test_notebooks_are_stored_without_outputs():
    for path in NOTEBOOKS:
        assert path.suffix == ".py"  # jupytext percent scripts carry no outputs
    assert len(NOTEBOOKS) >= 1
