"""Shared test fixtures."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parents[1]
COURSE_DATA = REPO.parent / "shared" / "data" / "spinbotdata.txt"


@pytest.fixture
def course_data_path() -> Path:
    """The course's real Spinbot measurements; skips the test when absent."""
    if not COURSE_DATA.is_file():
        pytest.skip(f"course data not present at {COURSE_DATA}")
    return COURSE_DATA


@pytest.fixture
def repo_root() -> Path:
    return REPO
