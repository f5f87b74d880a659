"""The 3-DoF Spinbot of the model-learning exercise.

- :mod:`~robolearn.spinbot.model` - MJCF variants, Pinocchio model, closed form;
- :mod:`~robolearn.spinbot.simulate` - data sets from PD + gravity-compensation tracking;
- :mod:`~robolearn.spinbot.features` - the sheet's features and their least-squares fit;
- :mod:`~robolearn.spinbot.evaluate` - measured-versus-predicted figures.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from robolearn.dataset import COURSE_RATE, TorqueDataset, save_dataset
from robolearn.dataset import load_dataset as _load
from robolearn.spinbot.features import SheetFit, feature_matrix, fit_sheet_model
from robolearn.spinbot.model import (
    closed_form_torques,
    pinocchio_model,
    spinbot_model,
    spinbot_spec,
)
from robolearn.spinbot.simulate import simulate_spinbot


def load_dataset(path: str | Path, fmt: str | None = None) -> TorqueDataset:
    """Read a Spinbot data set (course, csv or npz); it must have 3 joints (12 channels).

    The same reader as :func:`robolearn.dataset.load_dataset`, which applies the
    course file's conventions (units m, rad, m; 500 Hz) to a course file without
    a header; only the joint count is checked here.
    """
    return _load(path, fmt, n_joints=3)


def course_data_path() -> Path:
    """Path of the course's Spinbot recording shipped inside the package (12 x 100, 500 Hz)."""
    path = resources.files("robolearn.data") / "spinbotdata.txt"
    return Path(str(path))


def course_dataset() -> TorqueDataset:
    """The course's real Spinbot recording as a :class:`TorqueDataset` (units and 500 Hz set)."""
    return load_dataset(course_data_path())


__all__ = [
    "COURSE_RATE",
    "SheetFit",
    "TorqueDataset",
    "closed_form_torques",
    "course_data_path",
    "course_dataset",
    "feature_matrix",
    "fit_sheet_model",
    "load_dataset",
    "pinocchio_model",
    "save_dataset",
    "simulate_spinbot",
    "spinbot_model",
    "spinbot_spec",
]
