"""The side-by-side comparison with FIGAROH (``benchmarks/figaroh_compare.py``).

The docs table is the rendering of the committed results file (always checked); the
comparison itself runs where the optional packages are installed (``figaroh`` and
``example-robot-data``), and is skipped cleanly elsewhere.
"""

from __future__ import annotations

import importlib.metadata
import json
from pathlib import Path

import pytest

from benchmarks.figaroh_compare import RESULTS, compare, render_table

REPO = Path(__file__).resolve().parents[2]


def _installed(dist: str) -> bool:
    try:
        importlib.metadata.distribution(dist)
    except importlib.metadata.PackageNotFoundError:
        return False
    return True


def test_docs_table_is_the_committed_results():
    results = json.loads(RESULTS.read_text())
    page = (REPO / "docs" / "identification_studies.md").read_text()
    assert render_table(results) in page
    for row in results["rows"]:  # measured, and the two tools agree on the base parameters
        assert row["robolearn"]["base_parameters"] == row["figaroh"]["base_parameters"]
        assert row["robolearn"]["seconds"] > 0 and row["figaroh"]["seconds"] > 0


@pytest.mark.skipif(not (_installed("figaroh") and _installed("example-robot-data")),
                    reason="optional packages figaroh and example-robot-data not installed")
def test_figaroh_agrees_on_the_ur5():
    results = compare(("erd:ur5",), samples=100, noise=0.5, warm_up=False)
    clean, noisy = results["rows"]
    for row in (clean, noisy):
        assert row["robolearn"]["base_parameters"] == row["figaroh"]["base_parameters"] == 48
    assert clean["robolearn"]["relative_base_error"] < 1e-10
    assert clean["figaroh"]["relative_base_error"] < 1e-10
    # the same least squares on the same span: the same torque predictions
    assert noisy["robolearn"]["heldout_torque_error"] == pytest.approx(
        noisy["figaroh"]["heldout_torque_error"], rel=1e-6)
