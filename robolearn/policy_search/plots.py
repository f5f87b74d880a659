"""Learning-curve figures: mean over trials with a shaded 95% band.

Each curve is the mean over trials of the per-trial average return per iteration,
with the Student-t 95% interval of :func:`robolearn.stats.confidence_interval`.
Divergence keeps plots readable: a curve is drawn while every trial is finite and
ends with a cross and the count of diverged trials; the y axis can be
symmetric-log (``symlog=True``), which shows -2e5 and -1e12 next to -6. The band is
clipped to the range spanned by the trials; after the first non-finite trial a dashed line
continues with the mean of the trials that are still finite.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np

from robolearn.figures import new_figure, save_figure
from robolearn.policy_search.rundir import load_run
from robolearn.stats import confidence_interval

__all__ = [
    "Series", "draw_curves", "plot_curves", "plot_divergence_study", "plot_runs",
    "plot_side_by_side", "run_label",
]

Series = tuple[str, np.ndarray]  # (label, mean returns (trials, iterations))


def draw_curves(ax, series: Sequence[Series], *, symlog: bool = False, legend: dict | None = None) -> None:
    """Draw mean curves with shaded 95% bands onto ``ax``; ``legend`` holds the keyword
    arguments of its legend (default: best place, font size 8)."""
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (label, values) in enumerate(series):
        values = np.asarray(values, float)
        n_trials, n_it = values.shape
        x = np.arange(1, n_it + 1)
        finite = np.all(np.isfinite(values), axis=0)
        stop = n_it if finite.all() else int(np.argmin(finite))
        mean, lo, hi = confidence_interval(values[:, :stop])
        # The t interval of heavy-tailed returns can reach past every trial (even above 0);
        # clip the band to the range the trials actually span.
        if stop > 0:
            lo = np.maximum(lo, values[:, :stop].min(axis=0))
            hi = np.minimum(hi, values[:, :stop].max(axis=0))
        color = colors[k % len(colors)]
        text = label
        if stop < n_it:
            bad = int(np.sum(~np.all(np.isfinite(values), axis=1)))
            text = f"{label} ({bad}/{n_trials} trials diverged at it. {stop + 1})"
        ax.plot(x[:stop], mean, color=color, lw=1.6, label=text)
        band_ok = np.isfinite(lo) & np.isfinite(hi)
        ax.fill_between(x[:stop][band_ok], lo[band_ok], hi[band_ok], color=color, alpha=0.22,
                        lw=0)
        if stop < n_it and stop > 0:
            ax.plot(x[stop - 1], mean[-1], marker="x", ms=9, mew=2, color=color)
            # the trials still finite, dashed (their mean is no longer over all trials)
            with np.errstate(all="ignore"):
                rest = np.nanmean(np.where(np.isfinite(values), values, np.nan)[:, stop - 1:],
                                  axis=0)
            ax.plot(x[stop - 1:], rest, color=color, lw=1.2, ls="--",
                    label=f"{label}: mean of the still-finite trials")
    if symlog:
        ax.set_yscale("symlog", linthresh=10.0)
    ax.set_xlabel("iteration")
    ax.set_ylabel("average return (mean over trials)" + (" [symlog]" if symlog else ""))
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(**({"loc": "best", "fontsize": 8} if legend is None else legend))


def plot_curves(
    series: Sequence[Series],
    out: str | os.PathLike,
    *,
    title: str = "",
    symlog: bool = False,
    note: str | None = None,
) -> list[Path]:
    """One figure of learning curves; writes ``out`` as PNG and PDF, returns both paths.

    ``note`` (the setting, e.g. "trials x iterations") goes under the x axis label,
    where no legend or curve can cover it.
    """
    fig = new_figure((7.0, 4.6))
    ax = fig.subplots()
    draw_curves(ax, series, symlog=symlog)
    ax.set_title(title)
    if note:
        ax.annotate(note, xy=(0.0, 0.0), xycoords="axes fraction", xytext=(0, -34),
                    textcoords="offset points", fontsize=7, color="0.35", va="top", ha="left")
    return save_figure(fig, out)


def plot_side_by_side(
    panels: Sequence[tuple[str, Sequence[Series]]],
    out: str | os.PathLike,
    *,
    title: str = "",
    symlog: bool = False,
) -> list[Path]:
    """Several panels (e.g. course and physical profile) in one row.

    The report shows this figure at about half its pixel width, so the fonts are larger
    than a single panel's and each legend sits below its panel, where it covers nothing.
    """
    rows = max(len(series) for _, series in panels)
    fig = new_figure((6.2 * len(panels), 4.6 + 0.32 * rows))
    axes = fig.subplots(1, len(panels), squeeze=False)
    for ax, (sub, series) in zip(axes[0], panels, strict=True):
        draw_curves(ax, series, symlog=symlog,
                    legend={"loc": "upper center", "bbox_to_anchor": (0.5, -0.14), "fontsize": 11,
                            "frameon": False})
        ax.set_title(sub, fontsize=12)
        ax.xaxis.label.set_size(12)
        ax.yaxis.label.set_size(11)
        ax.tick_params(labelsize=11)
    if title:
        fig.suptitle(title, fontsize=13)
    fig.tight_layout()
    return save_figure(fig, out)


def plot_divergence_study(
    series: Sequence[Series],
    rates: Sequence[tuple[str, dict]],
    out: str | os.PathLike,
    *,
    title: str = "",
) -> list[Path]:
    """Learning curves of all the study's trials (left) and the divergence rates (right).

    ``rates`` pairs a label with ``{"diverged", "trials", "rate", "ci95", "per_seed"}``
    (:func:`robolearn.policy_search.report.divergence_study`); the bars carry their 95%
    Wilson intervals and the per-seed counts.
    """
    fig = new_figure((12.4, 5.6))
    ax, bx = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.7, 1]})
    draw_curves(ax, series, symlog=True,
                legend={"loc": "upper center", "bbox_to_anchor": (0.5, -0.14), "fontsize": 10,
                        "frameon": False})
    ax.set_title("learning curves (all trials)")
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (_label, r) in enumerate(rates):
        lo, hi = r["ci95"]
        bx.bar(k, 100 * r["rate"], color=colors[k % len(colors)], alpha=0.8, width=0.6)
        below, above = max(0.0, 100 * (r["rate"] - lo)), max(0.0, 100 * (hi - r["rate"]))
        bx.errorbar(k, 100 * r["rate"], yerr=[[below], [above]], color="k", capsize=6, lw=1.4)
        seeds = ", ".join(str(v) for v in r["per_seed"].values())
        bx.annotate(f"{r['diverged']}/{r['trials']}\nper seed: {seeds}", (k, 100 * hi),
                    xytext=(0, 6), textcoords="offset points", ha="center", va="bottom", fontsize=10)
    bx.set_xticks(range(len(rates)), [label.replace(", ", "\n") for label, _ in rates], fontsize=10)
    bx.set_ylim(0, 115)
    bx.set_ylabel("diverged trials [%] (95% Wilson interval)")
    bx.set_title("divergence rate")
    bx.grid(True, axis="y", alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, out)


def run_label(config: dict) -> str:
    """Short legend label of a run configuration (the method's own ``label``)."""
    from dataclasses import fields

    from robolearn.errors import ParameterError
    from robolearn.policy_search.registry import methods

    m = config.get("method", "pg")
    cls = methods().get(m)
    if cls is None:
        return str(m)
    try:
        cfg = cls.Config(**{f.name: config[f.name] for f in fields(cls.Config)
                            if config.get(f.name) is not None})
    except (ParameterError, TypeError):
        return str(m)
    return cfg.label()


def plot_runs(
    run_dirs: Sequence[str | os.PathLike],
    out: str | os.PathLike,
    *,
    symlog: bool = False,
    title: str | None = None,
) -> list[Path]:
    """Learning curves of finished run directories in one figure (PNG + PDF)."""
    series = []
    profiles = set()
    for d in run_dirs:
        run = load_run(d)
        profiles.add(run["config"].get("profile", "course"))
        series.append((run_label(run["config"]), run["arrays"]["mean_returns"]))
    if title is None:
        title = "Policy search on the throwing task (" + ", ".join(sorted(profiles)) + ")"
    return plot_curves(series, out, title=title, symlog=symlog,
                       note="shaded: Student-t 95% interval over trials")
