"""Validation on other trajectories: several logs stacked, the model file's own parameters as
the baseline row, and the check that a hold-out does not retrace its training states.

A real arm's identification is judged on a trajectory it was not fitted on (``robolearn
identify --validate FILE...``). Each file is read (resampled, filtered, differentiated) on its
own, so that no filter runs across the seam between two logs, and the data sets are then
stacked (:func:`stack`). Every score comes with the score of the ``--model`` file's own
parameters on the same samples (:func:`baseline_prediction`), the number an identification
has to beat. A periodic excitation retraces its states, so the last part of one log is no
independent check of a fit on its first part: :func:`periodic_holdout` finds the period and
says so.
"""

from __future__ import annotations

import numpy as np

from robolearn.dataset import TorqueDataset
from robolearn.errors import DataFormatError
from robolearn.identification.metrics import nmse

__all__ = ["baseline_prediction", "file_folds", "periodic_holdout", "score", "stack"]

#: A hold-out repeats training states when the held-out signal differs from the signal one
#: period earlier by less than this fraction of its spread (rms over joints).
REPEAT_RTOL = 0.1


def stack(datasets: list[TorqueDataset]) -> TorqueDataset:
    """One data set of several, samples one after the other (each already filtered on its own).

    The first data set's rate, names, units and metadata are kept; ``metadata["files"]`` lists
    each source with its sample count. Joint names and units must agree.
    """
    if len(datasets) == 1:
        return datasets[0]
    first = datasets[0]
    for ds in datasets[1:]:
        if tuple(ds.joint_names) != tuple(first.joint_names) or tuple(ds.units) != tuple(first.units):
            raise DataFormatError(ds.source, f"joints {list(ds.joint_names)} ({list(ds.units)}) differ from "
                                  f"{first.source}'s {list(first.joint_names)} ({list(first.units)})")
    meta = dict(first.metadata)
    meta["files"] = [{"source": ds.source, "samples": ds.n_samples} for ds in datasets]
    forces = [ds.constraint_force for ds in datasets]
    fc = None if all(f is None for f in forces) else np.vstack(
        [np.zeros_like(ds.u) if f is None else f for ds, f in zip(datasets, forces, strict=True)])
    q, dq, ddq, u = (np.vstack([getattr(ds, k) for ds in datasets]) for k in ("q", "dq", "ddq", "u"))
    return TorqueDataset(q, dq, ddq, u, first.rate, first.joint_names, first.units, metadata=meta,
                         source=" + ".join(ds.source for ds in datasets), constraint_force=fc)


def file_folds(lengths: list[int]) -> list[np.ndarray]:
    """Held-out sample indices per fold of stacked data: each file (``lengths``: samples per
    file) in turn when there are several, else contiguous thirds of the one file."""
    import itertools

    edges = np.cumsum([0, *lengths])
    if len(lengths) > 1:
        return [np.arange(a, b) for a, b in itertools.pairwise(edges)]
    return [np.asarray(part) for part in np.array_split(np.arange(edges[-1]), 3)]


def baseline_prediction(regressor, X: np.ndarray) -> np.ndarray:
    """The joint forces of the model file's own parameters (``regressor.true_parameters()``:
    its inertials, and its armature and friction where the columns have them; no offset)."""
    from robolearn.identification.base import split_X

    q, dq, ddq = split_X(X, regressor.n_joints)
    return regressor(q, dq, ddq) @ regressor.true_parameters()


def score(joint_names, u: np.ndarray, fit: np.ndarray, baseline: np.ndarray) -> dict:
    """Per-joint nMSE of a fit and of the file's parameters on the same samples, their means and
    the ratio ``baseline mean / fit mean`` (above 1: the fit is better)."""
    a, b = nmse(u, fit), nmse(u, baseline)
    mean_a, mean_b = float(np.mean(a)), float(np.mean(b))
    return {"nmse": dict(zip(joint_names, a.tolist(), strict=True)), "mean_nmse": mean_a,
            "baseline_nmse": dict(zip(joint_names, b.tolist(), strict=True)), "baseline_mean_nmse": mean_b,
            "improvement": mean_b / mean_a if mean_a > 0 else float("inf"),
            "samples": int(u.shape[0])}


def periodic_holdout(q: np.ndarray, split: int, rate: float) -> dict | None:
    """The period of ``q`` if the hold-out ``q[split:]`` retraces earlier (training) states.

    The period is the shortest lag (at least 0.5 s, at most the training length) at a local
    maximum of the autocorrelation of the centred positions (summed over joints) within 10% of
    its highest value; the hold-out repeats when it
    differs from the signal one period earlier by less than :data:`REPEAT_RTOL` of its spread.
    Returns ``{"period_s", "mismatch", "holdout_periods"}`` (the hold-out fraction that keeps
    whole periods out) or None.
    """
    n = q.shape[0]
    x = q - q.mean(axis=0)
    spread = float(np.sqrt((x**2).sum(axis=1).mean()))
    lo, hi = max(int(0.5 * rate), 1), split
    if spread == 0 or hi <= lo or n - split < 2:
        return None
    f = np.fft.rfft(x, n=2 * n, axis=0)
    ac = np.fft.irfft((f * f.conj()).real.sum(axis=1), n=2 * n)[:n]
    ac = ac / np.arange(n, 0, -1)  # unbiased: each lag's mean product
    r = ac[lo:hi + 1]
    # the shortest lag among the near-highest local maxima: a period's multiples tie with it
    peaks = np.flatnonzero((r >= np.roll(r, 1)) & (r >= np.roll(r, -1)) & (r >= 0.9 * r.max()))
    lag = lo + int(peaks[0] if peaks.size else np.argmax(r))
    held = x[split:]
    mismatch = float(np.sqrt(((held - x[split - lag:n - lag]) ** 2).sum(axis=1).mean()) / spread)
    if mismatch > REPEAT_RTOL:
        return None
    periods = max(1, (n - split) // lag)
    return {"period_s": lag / rate, "mismatch": mismatch, "holdout_periods": periods * lag / n}
