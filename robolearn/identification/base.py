"""The estimator base and data checks, now :mod:`robolearn.estimation.base` (below both the
identification and the Spinbot strand); these names stay importable from here."""

from __future__ import annotations

from robolearn.estimation.base import (
    MAX_ABS,
    EstimatorBase,
    EstimatorNotFittedError,
    IdentifiabilityWarning,
    check_U,
    split_X,
)
from robolearn.estimation.metrics import nmse

__all__ = ["MAX_ABS", "EstimatorBase", "EstimatorNotFittedError", "IdentifiabilityWarning", "check_U",
           "nmse", "split_X"]
