"""The box the reference targets are drawn in: the model's own, or the central part of its ranges."""

from __future__ import annotations

import mujoco
import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.simulate.config import takes_model

__all__ = ["RANGE_MARGIN", "WORKSPACE_NUMERIC", "check_workspace", "default_workspace"]

WORKSPACE_NUMERIC = "workspace"

#: Fraction of a limited joint's span kept free at each end of a target box, so
#: that tracking (which overshoots a little under coupling) stays off the limits.
RANGE_MARGIN = 0.05


def _position_limits(model: mujoco.MjModel, position_limits: np.ndarray | None) -> np.ndarray:
    limits = np.tile([-np.inf, np.inf], (model.njnt, 1))
    for j in range(model.njnt):
        if model.jnt_limited[j]:
            limits[j] = model.jnt_range[j]
    if position_limits is not None:
        pl = validate.array("position_limits", position_limits, shape=(model.njnt, 2), finite=False)
        if np.isnan(pl).any():
            raise ParameterError("position_limits", "must not hold NaN (infinity: no limit)")
        limits = np.column_stack([np.maximum(limits[:, 0], pl[:, 0]), np.minimum(limits[:, 1], pl[:, 1])])
    return limits


@takes_model
def default_workspace(model: mujoco.MjModel, position_limits: np.ndarray | None = None) -> np.ndarray:
    """The model's own target box, else the central 60% of each limited joint's range.

    A model declares its box as ``<custom><numeric name="workspace" data="lo1 hi1
    lo2 hi2 ..."/></custom>``; unlimited joints without one get ``[-1, 1]``.
    ``position_limits`` (array (n, 2), e.g. the ``ctrlrange`` of the file's
    position servos, see :func:`declared_limits`) narrow the joint ranges.
    """
    _position_limits(model, position_limits)  # checked before the model's own box is used
    for i in range(model.nnumeric):
        if model.numeric(i).name == WORKSPACE_NUMERIC:
            data = np.asarray(model.numeric(i).data, dtype=float)
            if data.size == 2 * model.njnt:
                return data.reshape(model.njnt, 2).copy()
    ws = np.tile([-1.0, 1.0], (model.njnt, 1))
    for j, (lo, hi) in enumerate(_position_limits(model, position_limits)):
        if np.isfinite(lo) and np.isfinite(hi):
            mid, half = 0.5 * (lo + hi), 0.3 * (hi - lo)
            ws[j] = [mid - half, mid + half]
    return ws


@takes_model
def check_workspace(
    model: mujoco.MjModel, workspace: np.ndarray, position_limits: np.ndarray | None = None
) -> np.ndarray:
    """``workspace`` as an (n, 2) array inside every limited joint's range (with margin)."""
    n = model.njnt
    ws = validate.array("workspace", workspace, finite=False)
    if ws.shape != (n, 2) or not np.all(np.isfinite(ws)) or np.any(ws[:, 0] > ws[:, 1]):
        raise ParameterError("workspace", f"must be {n} finite [low, high] pairs, got {ws.tolist()}")
    for j, (lo, hi) in enumerate(_position_limits(model, position_limits)):
        if not (np.isfinite(lo) and np.isfinite(hi)):
            continue
        pad = RANGE_MARGIN * (hi - lo)
        if ws[j, 0] < lo + pad or ws[j, 1] > hi - pad:
            raise ParameterError(
                "workspace", f"joint {model.joint(j).name or j}: targets {ws[j].tolist()} leave its range "
                f"[{lo:g}, {hi:g}] less a {RANGE_MARGIN:.0%} margin ([{lo + pad:g}, {hi - pad:g}])"
            )
    return ws

