"""Regressor columns chosen by validation, for real data: which of offsets, viscous, Coulomb
and armature columns a log needs.

A simulated data set's columns are the file's (and its metadata's); a real arm's log has
friction and offsets that no model file declares. :func:`choose_columns` fits every subset of
:data:`GROUPS` by least squares and keeps the one with the lowest mean held-out nMSE: each
file held out in turn when there are several (leave-one-file-out), else contiguous thirds.
The regressor is evaluated once with every column; a subset is its columns.
"""

from __future__ import annotations

import itertools

import numpy as np

from robolearn.identification.metrics import nmse
from robolearn.identification.validation import file_folds

__all__ = ["GROUPS", "choose_columns"]

#: The optional column groups, in regressor order.
GROUPS = ("armature", "viscous", "coulomb", "offsets")


def _gram(Y: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    A = Y.reshape(-1, Y.shape[-1])
    return A.T @ A, A.T @ u.reshape(-1)


def _solve(G: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Minimum-norm least squares from the normal equations, on unit-norm columns
    (singular values below 1e-7 of the largest are cut, as numpy's lstsq with rcond 1e-7)."""
    scale = np.sqrt(np.clip(np.diag(G), 0.0, None))
    scale = np.where(scale > 0, scale, 1.0)
    return np.linalg.pinv(G / np.outer(scale, scale), rcond=1e-14, hermitian=True) @ (g / scale) / scale


def choose_columns(robot, X: np.ndarray, U: np.ndarray, lengths: list[int]) -> dict:
    """The column subset with the lowest mean held-out nMSE.

    Parameters
    ----------
    robot
        The model (:class:`~robolearn.identification.robot.RigidBodyModel`).
    X, U
        The stacked training samples and joint forces.
    lengths
        Samples per file, in stacking order (one entry: a single file, split in thirds).

    Returns
    -------
    dict
        ``columns`` (group -> bool), ``scores`` (each subset's name -> mean held-out nMSE),
        ``folds`` (``"leave-one-file-out"`` or ``"thirds"``) and ``note`` (what was chosen and why).
    """
    from robolearn.identification.base import split_X
    from robolearn.identification.regressor import TorqueRegressor

    reg = TorqueRegressor(robot, armature=True, viscous=True, coulomb=True, offsets=True)
    n = reg.n_joints
    Y = reg(*split_X(X, n))
    inertial = np.arange(reg.n_inertial)
    group_cols = {g: reg.n_inertial + k * n + np.arange(n) for k, g in enumerate(GROUPS)}
    folds = file_folds(lengths)
    # the normal equations of every column once: a fold's training part is the total minus its own
    G, g = _gram(Y, U)
    held = [_gram(Y[test], U[test]) for test in folds]
    scores: dict[str, float] = {}
    best = (np.inf, ())
    for r in range(len(GROUPS) + 1):
        for subset in itertools.combinations(GROUPS, r):
            cols = np.concatenate([inertial, *[group_cols[g] for g in subset]])
            sub = np.ix_(cols, cols)
            errs = []
            for test, (Gt, gt) in zip(folds, held, strict=True):
                theta = _solve(G[sub] - Gt[sub], g[cols] - gt[cols])
                errs.append(float(np.mean(nmse(U[test], Y[test][..., cols] @ theta))))
            value = float(np.mean(errs))
            scores[", ".join(subset) or "inertial only"] = value
            if value < best[0]:
                best = (value, subset)
    chosen = {g: g in best[1] for g in GROUPS}
    how = "leave-one-file-out" if len(lengths) > 1 else "contiguous thirds"
    plain = scores["inertial only"]
    note = (f"columns chosen by {how} validation over {{{', '.join(GROUPS)}}}: "
            f"{', '.join(best[1]) or 'inertial only'} (mean held-out nMSE {best[0]:.3g}; "
            f"inertial only {plain:.3g})")
    return {"columns": chosen, "scores": scores, "folds": how, "note": note}
