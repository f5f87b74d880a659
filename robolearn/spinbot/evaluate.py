"""Measured-versus-predicted plots (the course's Figure 1) and residuals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from robolearn.dataset import TorqueDataset
from robolearn.errors import SimulationError
from robolearn.figures import save_figure
from robolearn.identification.metrics import nmse
from robolearn.spinbot.model import FORCE_UNITS
from robolearn.spinbot.sheet import SheetLS

__all__ = ["evaluate", "plot_prediction", "plot_residuals"]


def _time(ds: TorqueDataset, start: int = 0) -> tuple[np.ndarray, str]:
    """The time axis of ``ds`` whose first sample is sample ``start`` of the recording."""
    index = np.arange(start, start + ds.n_samples)
    if ds.rate:
        return index / ds.rate, "time in the recording [s]"
    return index.astype(float), "sample of the recording"


def plot_prediction(
    ds: TorqueDataset, predicted: np.ndarray, out: Path, stem: str, title: str, start: int = 0
) -> list[Path]:
    """Three stacked panels: measured and predicted u1, u2, u3 over time (``ds`` starts at
    sample ``start`` of its recording)."""
    t, xlabel = _time(ds, start)
    errors = nmse(ds.u, predicted)
    fig = Figure(figsize=(8, 7))
    axes = fig.subplots(3, 1, sharex=True)
    for j, ax in enumerate(axes):
        ax.plot(t, ds.u[:, j], color="0.2", lw=1.2, label="measured")
        ax.plot(t, predicted[:, j], color="tab:red", lw=1.2, ls="--", label="predicted")
        ax.set_ylabel(f"u{j + 1} [{FORCE_UNITS[j]}]")
        ax.text(0.99, 0.95, f"nMSE {errors[j]:.2e}", transform=ax.transAxes, ha="right",
                va="top", fontsize=9, bbox={"fc": "white", "ec": "0.8", "alpha": 0.8})
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=9)
    axes[0].set_title(title)
    axes[-1].set_xlabel(xlabel)
    fig.tight_layout()
    return save_figure(fig, Path(out) / stem)


def plot_residuals(
    ds: TorqueDataset, predicted: np.ndarray, out: Path, stem: str, title: str, start: int = 0
) -> list[Path]:
    """Residuals u - u_hat per joint over time, with a histogram beside each."""
    t, xlabel = _time(ds, start)
    res = ds.u - predicted
    fig = Figure(figsize=(9, 7))
    axes = fig.subplots(3, 2, sharex="col", gridspec_kw={"width_ratios": [4, 1]})
    for j in range(3):
        ax, hx = axes[j]
        ax.plot(t, res[:, j], color="tab:blue", lw=0.8)
        ax.axhline(0, color="0.3", lw=0.8)
        ax.set_ylabel(f"u{j + 1} - û{j + 1} [{FORCE_UNITS[j]}]")
        ax.grid(alpha=0.3)
        hx.hist(res[:, j], bins=30, orientation="horizontal", color="tab:blue", alpha=0.7)
        hx.set_xlabel("count" if j == 2 else "")
        hx.tick_params(labelleft=False)
    axes[0, 0].set_title(title)
    axes[-1, 0].set_xlabel(xlabel)
    fig.tight_layout()
    return save_figure(fig, Path(out) / stem)


def evaluate(
    train: TorqueDataset, test: TorqueDataset | None, fit: SheetLS, out: Path,
    test_start: int | None = None, residuals: tuple[str, ...] = ("train", "test"),
) -> dict:
    """Write Figure 1 and residual plots for the training data (and held-out data).

    ``test_start`` is the sample of the recording where ``test`` begins when both parts
    come from one recording (a split in time: ``train.n_samples``); the held-out plots
    then continue the training part's time axis instead of restarting at 0. Every
    prediction is computed and checked before the first file is written, so a failure
    leaves no partial set of figures. ``residuals`` names the parts whose residual plots
    are drawn (a caller that shows only the held-out residuals writes no other).
    """
    out = Path(out)
    result: dict = {"figures": []}
    sets = [("train", train)] + ([("test", test)] if test is not None else [])
    predictions = {}
    for name, ds in sets:
        pred = fit.predict(ds.X)
        if not np.all(np.isfinite(pred)):
            raise SimulationError(f"{ds.source}: the fitted model predicts non-finite torques")
        predictions[name] = pred
    for name, ds in sets:
        pred = predictions[name]
        start = test_start if name == "test" and test_start is not None else 0
        span = f"samples {start + 1}-{start + ds.n_samples}"
        label = f"{'training' if name == 'train' else 'held-out'} data, {span}"
        result["figures"] += plot_prediction(
            ds, pred, out, f"spinbot_prediction_{name}", f"Spinbot: measured vs predicted ({label})",
            start)
        if name in residuals:
            result["figures"] += plot_residuals(
                ds, pred, out, f"spinbot_residuals_{name}", f"Spinbot: residuals ({label})", start)
        result[f"nmse_{name}"] = nmse(ds.u, pred)
        result[f"rmse_{name}"] = np.sqrt(np.mean((ds.u - pred) ** 2, axis=0))
    return result
