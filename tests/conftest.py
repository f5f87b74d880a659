"""Shared test fixtures."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def course_data_path() -> Path:
    """The course's real Spinbot measurements, shipped inside the package."""
    from robolearn.spinbot import course_data_path as shipped

    return shipped()


@pytest.fixture
def repo_root() -> Path:
    return REPO
