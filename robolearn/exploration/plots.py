"""Figures of the exploration comparison: learning curves and gradient-variance estimates."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter

from robolearn.figures import new_figure, save_figure
from robolearn.policy_search.plots import draw_curves

__all__ = ["plot_learning_curves", "plot_variance", "save_figure"]

SHORT = {"episode": "episode-based", "reinforce": "step-based REINFORCE",
         "gpomdp": "step-based G(PO)MDP"}


def _labelled(runs: dict, key: str, tuning: dict) -> list[tuple[str, np.ndarray]]:
    out = []
    for m, res in runs.items():
        cfg = res["config"]
        label = f"{SHORT.get(m, m)} (sigma={cfg['sigma']:.3g}, alpha={tuning[m]['alpha']:g})"
        out.append((label, np.asarray(res[key], float)))
    return out


def plot_learning_curves(result: dict, path: str | os.PathLike) -> list[Path]:
    """Two panels: noise-free return of the mean parameters, and the exploratory return.

    The x axis counts episodes (iterations x episodes per iteration), equal for all methods.
    """
    runs, tuning = result["runs"], result["tuning"]
    episodes = result["settings"]["episodes"]
    fig = new_figure((12, 5.2))
    axes = fig.subplots(1, 2, sharey=True)
    panels = (("mean_returns", "return of the mean parameters (noise-free)"),
              ("returns", "mean return of the exploratory episodes"))
    for ax, (key, title) in zip(axes, panels, strict=True):
        draw_curves(ax, _labelled(runs, key, tuning), symlog=True)
        # G(PO)MDP and REINFORCE nearly coincide on this task: dash G(PO)MDP so both show
        for line in ax.get_lines():
            if str(line.get_label()).startswith(SHORT["gpomdp"]):
                line.set_linestyle((0, (4, 3)))
        # below the panel, where it covers no curve
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), fontsize=8, frameon=False)
        ax.xaxis.set_major_formatter(FuncFormatter(lambda t, _pos: f"{t * episodes:g}"))
        ax.set_xlim(0, max(r[key].shape[1] for r in runs.values()) + 1)
        ax.set_xlabel(f"episodes ({episodes} per iteration)")
        ax.set_title(title, fontsize=10)
    axes[0].set_ylabel("return (mean over trials, 95% band) [symlog]")
    axes[1].set_ylabel("")
    n_trials = next(iter(runs.values()))["returns"].shape[0]
    fig.suptitle(f"Step-based vs episode-based exploration, {result['profile']} profile, "
                 f"{n_trials} trials, normalised steps of length alpha", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_variance(result: dict, path: str | os.PathLike) -> list[Path]:
    """Relative variance and direction quality of the estimators against the noise level."""
    rows = result["variance"]
    points = list(dict.fromkeys(r["point"] for r in rows))
    methods = list(dict.fromkeys(r["method"] for r in rows))
    fig = new_figure((12, 5.0))
    axes = fig.subplots(1, 2)
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = ["-", "--", ":"]
    markers = {"episode": "o", "reinforce": "s", "gpomdp": "^"}
    # REINFORCE and G(PO)MDP nearly coincide on this task: a small shift along the (log)
    # noise axis and different markers keep both visible.
    shift = {"episode": 1.0, "reinforce": 0.95, "gpomdp": 1.05}
    for pi, point in enumerate(points):
        for mi, m in enumerate(methods):
            sel = sorted((r for r in rows if r["point"] == point and r["method"] == m),
                         key=lambda r: r["factor"])
            if not sel:
                continue
            f = np.array([r["factor"] for r in sel]) * shift.get(m, 1.0)
            kw = {"color": colors[mi % len(colors)], "ls": styles[pi % len(styles)],
                  "marker": markers.get(m, "o"), "ms": 6 if m == "gpomdp" else 5,
                  "mfc": "none" if m == "gpomdp" else None}
            axes[0].plot(f, [r["relative_variance"] for r in sel], **kw)
            cos = np.array([r["cosine"] for r in sel])
            se = np.array([r["cosine_se"] for r in sel])
            axes[1].errorbar(f, cos, yerr=1.96 * se, capsize=2, **kw)
    # one legend entry per estimator (colour, marker) and one per theta (line style)
    handles = [Line2D([], [], color=colors[mi % len(colors)], marker=markers.get(m, "o"),
                      mfc="none" if m == "gpomdp" else None, ls="-", label=SHORT.get(m, m))
               for mi, m in enumerate(methods)]
    handles += [Line2D([], [], color="0.35", ls=styles[pi % len(styles)], label=f"at {point}")
                for pi, point in enumerate(points)]
    sig = result["sigmas"]
    xlab = (f"noise level / reference  (reference: sigma_theta = {sig['episode']:g}, "
            f"sigma_u = {sig['reinforce']:.3g} N m)")
    axes[0].set_xscale("log", base=2)
    axes[0].set_yscale("log")
    axes[0].set_xlabel(xlab)
    axes[0].set_ylabel("tr Cov(g) / ||grad R||^2  (one batch)")
    axes[0].set_title(f"relative variance, {result['settings']['episodes']} episodes per batch",
                      fontsize=10)
    axes[1].set_xscale("log", base=2)
    axes[1].set_xlabel(xlab)
    axes[1].set_ylabel("E cos(g, grad R)  (95% interval)")
    axes[1].set_ylim(-0.05, 1.0)
    axes[1].set_title("direction quality of one batch's estimate", fontsize=10)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("Gradient estimates at fixed theta over independent batches "
                 "(grad R: finite differences of the noise-free return)", fontsize=11)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    return save_figure(fig, path)
