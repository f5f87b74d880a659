"""Shared test fixtures."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import pytest
from hypothesis import settings

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

# Property tests draw the same examples on every run, like every other seeded process here: a
# CI run never fails by the luck of the draw. (`--hypothesis-profile explore` searches anew.)
settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("explore")
settings.load_profile("ci")

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def course_data_path() -> Path:
    """The course's real Spinbot measurements, shipped inside the package."""
    from robolearn.spinbot import course_data_path as shipped

    return shipped()


@pytest.fixture
def repo_root() -> Path:
    return REPO
