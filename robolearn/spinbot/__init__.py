"""The 3-DoF Spinbot of the model-learning exercise.

- :mod:`~robolearn.spinbot.model` - MJCF variants, Pinocchio model, closed form, and the
  Spinbot's true masses and gravity (:data:`~robolearn.spinbot.model.M1`, ``M2``, ``G``);
- :mod:`~robolearn.spinbot.simulate` - data sets from PD + gravity-compensation tracking;
- :mod:`~robolearn.spinbot.sheet` - the sheet's features and their least squares
  (:class:`~robolearn.spinbot.sheet.SheetLS`);
- :mod:`~robolearn.spinbot.evaluate` - measured-versus-predicted figures.

The names from those modules are loaded on first use (PEP 562), so
``import robolearn.spinbot`` does not pay for MuJoCo, SciPy or scikit-learn.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from robolearn import lazy
from robolearn.dataset import COURSE_RATE as COURSE_RATE
from robolearn.dataset import TorqueDataset
from robolearn.dataset import load_dataset as _load
from robolearn.dataset import save_dataset as save_dataset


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


#: What the sheet's model gets wrong on the course's recording (identify and the report say it).
COURSE_MISFIT = ("this is the course's own recording, and the misfit is model error against it "
                 "(the sheet's point-mass model does not reproduce the recorded torques; a real "
                 "recording, no simulated contacts or joint limits), and the same fit gives the "
                 "negative m1 the course's exercise asks about (m1 < 0)")


def is_course_recording(ds: TorqueDataset) -> bool:
    """Whether ``ds`` holds exactly the course's recording (:func:`course_dataset`'s samples)."""
    import numpy as np

    if not isinstance(ds, TorqueDataset):
        from robolearn.errors import ArgumentTypeError

        raise ArgumentTypeError("ds", f"must be a TorqueDataset, got {type(ds).__name__}")
    course = course_dataset()
    return ds.n_samples == course.n_samples and all(
        np.array_equal(getattr(ds, k), getattr(course, k)) for k in ("q", "dq", "ddq", "u"))


__getattr__, __dir__, _LAZY = lazy.exports(__name__, {
    "sheet": ("SheetLS", "feature_matrix", "fit_sheet_model"),
    "model": ("closed_form_torques", "pinocchio_model", "spinbot_model", "spinbot_spec"),
    "simulate": ("simulate_spinbot",),
})
__all__ = sorted([*_LAZY, "COURSE_MISFIT", "COURSE_RATE", "TorqueDataset", "course_data_path",
                  "course_dataset", "is_course_recording", "load_dataset", "save_dataset"])
