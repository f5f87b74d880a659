"""The 3-DoF Spinbot of the model-learning exercise.

- :mod:`~robolearn.spinbot.model` - MJCF variants, Pinocchio model, closed form;
- :mod:`~robolearn.spinbot.simulate` - data sets from PD + gravity-compensation tracking;
- :mod:`~robolearn.spinbot.features` - the sheet's features and their least-squares fit;
- :mod:`~robolearn.spinbot.evaluate` - measured-versus-predicted figures.
"""

from __future__ import annotations

from pathlib import Path

from robolearn.dataset import TorqueDataset, save_dataset
from robolearn.dataset import load_dataset as _load
from robolearn.spinbot.features import SheetFit, feature_matrix, fit_sheet_model
from robolearn.spinbot.model import (
    closed_form_torques,
    pinocchio_model,
    spinbot_model,
    spinbot_spec,
    write_spinbot_xml,
)
from robolearn.spinbot.simulate import simulate_spinbot


def load_dataset(path: str | Path, fmt: str | None = None) -> TorqueDataset:
    """Read a Spinbot data set (course, csv or npz); it must have 12 channels."""
    ds = _load(path, fmt, n_joints=3)
    if ds.units == ("", "", ""):
        ds = TorqueDataset(ds.q, ds.dq, ds.ddq, ds.u, ds.rate, ds.joint_names, ("m", "rad", "m"))
    return ds


__all__ = [
    "SheetFit",
    "TorqueDataset",
    "closed_form_torques",
    "feature_matrix",
    "fit_sheet_model",
    "load_dataset",
    "pinocchio_model",
    "save_dataset",
    "simulate_spinbot",
    "spinbot_model",
    "spinbot_spec",
    "write_spinbot_xml",
]
