"""nMSE and relative errors, now :mod:`robolearn.estimation.metrics` (below both the
identification and the Spinbot strand); these names stay importable from here."""

from __future__ import annotations

from robolearn.estimation.metrics import nmse, relative_error

__all__ = ["nmse", "relative_error"]
