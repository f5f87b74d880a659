"""Learning-curve figures: mean over trials with a shaded 95% band.

Each curve is the mean over trials of the per-trial average return per iteration,
with the percentile-bootstrap 95% interval of :func:`robolearn.stats.bootstrap_interval`
(none for fewer than :data:`robolearn.stats.MIN_TRIALS` trials; never above 0).
Divergence keeps plots readable: a curve is drawn while every trial is finite and
ends with a cross and the count of diverged trials; the y axis can be
symmetric-log (``symlog=True``), which shows -2e5 and -1e12 next to -6, with ticks at 1,
2 and 5 of each decade. After the first non-finite trial a dashed line continues with the
mean of the trials that are still finite. :func:`describe_curve` says in numbers what is
drawn, so captions are written from the figure's own data.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import matplotlib.ticker
import numpy as np

from robolearn.figures import new_figure, save_figure
from robolearn.policy_search.rundir import load_run
from robolearn.stats import CI_METHOD, MIN_TRIALS, bootstrap_interval

__all__ = [
    "Series", "draw_curves", "plot_curves", "plot_divergence_study", "plot_runs",
    "plot_side_by_side", "run_label",
]

Series = tuple[str, np.ndarray]  # (label, mean returns (trials, iterations))


def iteration_span(iterations: Sequence[int]) -> str:
    """``"iteration 7"``, ``"iterations 7 and 12"`` or ``"iterations 7-20"`` (1-based)."""
    its = sorted(set(int(i) for i in iterations))
    if len(its) == 1:
        return f"iteration {its[0]}"
    if len(its) == 2:
        return f"iterations {its[0]} and {its[1]}"
    return f"iterations {its[0]}-{its[-1]}"


def describe_curve(label: str, values: np.ndarray) -> dict:
    """What :func:`draw_curves` draws for one series, as numbers (captions are written from it).

    Returns ``label``, ``trials``, ``iterations``; ``diverged_at``: the 1-based iteration
    at which each diverged trial first turned non-finite (sorted); ``stop``: the
    iterations drawn solid (every trial finite); ``final``: the final mean return of the
    trials still finite at the end (``None`` when none is) and ``final_trials``, their
    count; ``band``: whether a 95% band is drawn (:func:`robolearn.stats.bootstrap_interval`:
    enough trials); ``legend``: the legend entry.
    """
    values = np.asarray(values, float)
    n_trials, n_it = values.shape
    finite = np.isfinite(values)
    bad = ~finite.all(axis=1)
    diverged_at = sorted(int(np.argmin(finite[t])) + 1 for t in np.flatnonzero(bad))
    stop = n_it if finite.all() else int(np.argmin(finite.all(axis=0)))
    last = values[finite[:, -1], -1] if n_it else np.empty(0)
    final = float(np.mean(last)) if last.size else None
    text = label
    if diverged_at:
        text += f" ({len(diverged_at)}/{n_trials} trials diverged, at {iteration_span(diverged_at)})"
    if final is not None:
        text += f"; final {_short(final)}"
    return {"label": label, "trials": int(n_trials), "iterations": int(n_it), "diverged_at": diverged_at,
            "stop": stop, "final": final, "final_trials": int(last.size),
            "band": bool(stop > 0 and n_trials >= MIN_TRIALS), "legend": text}


def draw_curves(ax, series: Sequence[Series], *, symlog: bool = False,
                legend: dict | None = None) -> list[dict]:
    """Draw mean curves with shaded 95% bands onto ``ax``; ``legend`` holds the keyword
    arguments of its legend (default: outside, right of the axes, where it covers no
    curve). Returns :func:`describe_curve` of each series: what was drawn."""
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    drawn = []
    for k, (label, values) in enumerate(series):
        values = np.asarray(values, float)
        info = describe_curve(label, values)
        drawn.append(info)
        n_it, stop = info["iterations"], info["stop"]
        x = np.arange(1, n_it + 1)
        # the bootstrap's bounds are means of resampled trials: inside the trials' range
        mean, lo, hi = bootstrap_interval(values[:, :stop])
        color = colors[k % len(colors)]
        ax.plot(x[:stop], mean, color=color, lw=1.6, label=info["legend"])
        band_ok = np.isfinite(lo) & np.isfinite(hi)
        if info["band"] and band_ok.any():
            ax.fill_between(x[:stop][band_ok], lo[band_ok], hi[band_ok], color=color, alpha=0.22, lw=0)
        if stop < n_it and stop > 0:
            ax.plot(x[stop - 1], mean[-1], marker="x", ms=9, mew=2, color=color)
            # the trials still finite, dashed (their mean is no longer over all trials)
            with np.errstate(all="ignore"):
                rest = np.nanmean(np.where(np.isfinite(values), values, np.nan)[:, stop - 1:],
                                  axis=0)
            ax.plot(x[stop - 1:], rest, color=color, lw=1.2, ls="--",
                    label=f"{label}: mean of the still-finite trials")
    if symlog:
        symlog_axis(ax)
    ax.set_xlabel("iteration")
    ax.set_ylabel("average return (mean over trials)" + (" [symlog]" if symlog else ""))
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(**({"loc": "upper left", "bbox_to_anchor": (1.02, 1.0), "fontsize": 8,
                  "frameon": False} if legend is None else legend))
    return drawn


def symlog_axis(ax, linthresh: float = 10.0) -> None:
    """A symmetric-log y axis whose ticks let a curve's end be read: labelled ticks at 1, 2
    and 5 of each decade (1 alone over more than 4 decades), unlabelled ones at 1..9, and
    limits widened to the next labelled tick beyond the data."""
    ax.set_yscale("symlog", linthresh=linthresh)
    lo, hi = ax.dataLim.y0, ax.dataLim.y1
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return
    span = np.log10(max(abs(lo), abs(hi), linthresh) / max(min(abs(lo), abs(hi)), linthresh))
    subs = (1.0,) if span > 4 else (1.0, 2.0, 5.0)
    major = matplotlib.ticker.SymmetricalLogLocator(base=10, linthresh=linthresh, subs=subs)
    ax.yaxis.set_major_locator(major)
    ax.yaxis.set_minor_locator(matplotlib.ticker.SymmetricalLogLocator(
        base=10, linthresh=linthresh, subs=tuple(np.arange(1.0, 10.0).tolist())))
    ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(_compact))
    ticks = np.asarray(major.tick_values(min(lo, -linthresh) * 10, max(hi, linthresh) * 10))
    below, above = ticks[ticks <= lo], ticks[ticks >= hi]
    ax.set_ylim(below.max() if below.size else lo, above.min() if above.size else hi)


def _short(value: float) -> str:
    """A number in a legend: 3 significant digits, ``-1.79e3`` rather than ``-1.79e+03``."""
    text = f"{value:.3g}"
    if "e" in text:
        mant, exp = text.split("e")
        text = f"{mant}e{int(exp)}"
    return text


def _compact(value: float, _pos=None) -> str:
    """A tick label: ``-2e3``, ``-500``, ``0``."""
    if value == 0:
        return "0"
    if abs(value) < 1000:
        return f"{value:g}"
    mant, exp = f"{value:.0e}".split("e")
    return f"{mant}e{int(exp)}"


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
                       note=f"shaded: {CI_METHOD}")
