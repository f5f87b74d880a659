"""Figures of grid worlds: the world, value heat maps and meshes, policy arrows, convergence.

Every ``plot_*`` function draws into a given axes (or a new figure) and returns the
figure; :func:`save_figure` writes PNG (dpi 150) and PDF side by side, atomically.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter

from robolearn import figures
from robolearn.gridworld.solver import GridSolution
from robolearn.gridworld.world import ACTION_DELTAS, ACTION_NAMES, STAY, GridWorld

#: Cell colours, sampled from matplotlib's "copper" map like the course's picture;
#: dangerous cells are the darkest.
_SYMBOL_SHADE = {"O": 0.0, "C": 0.35, "W": 0.5, "0": 0.95, "D": 0.75, "T": 0.6}
_LABELLED = ("T", "C", "D", "W")
_ANNOTATE_MAX_CELLS = 400


def _axes(ax, figsize=(6.0, 5.0)):
    if ax is None:
        fig = figures.new_figure(figsize)
        return fig, fig.subplots()
    return ax.figure, ax


def _grid_axes(ax, world: GridWorld) -> None:
    n, m = world.shape
    ax.set_xlim(-0.5, m - 0.5)
    ax.set_ylim(n - 0.5, -0.5)
    ax.set_aspect("equal")
    if n * m <= _ANNOTATE_MAX_CELLS:
        ax.set_xticks(range(m))
        ax.set_yticks(range(n))
        ax.set_xticks(np.arange(-0.5, m, 1), minor=True)
        ax.set_yticks(np.arange(-0.5, n, 1), minor=True)
        ax.grid(which="minor", color="0.3", linewidth=0.4)
        ax.tick_params(which="minor", length=0)
    ax.set_xlabel("column (0-based)")
    ax.set_ylabel("row (0-based)")


def plot_world(
    world: GridWorld, ax=None, *, title: str | None = "Grid world", corner_labels: bool = False
) -> Figure:
    """The world in copper tones: dangerous cells dark, T/C/D/W labelled.

    ``corner_labels`` puts the letters small in the cell corners (for overlays).
    """
    fig, ax = _axes(ax)
    shade = np.vectorize(lambda s: _SYMBOL_SHADE.get(s, 0.9))(world.symbols).astype(float)
    ax.imshow(shade, cmap="copper", vmin=0, vmax=1, interpolation="nearest")
    _grid_axes(ax, world)
    if world.n_states <= _ANNOTATE_MAX_CELLS:
        for (r, c), s in np.ndenumerate(world.symbols):
            if s in _LABELLED:
                color = "white" if _SYMBOL_SHADE[s] < 0.7 else "black"
                if corner_labels:
                    ax.text(c - 0.45, r - 0.45, s, ha="left", va="top", fontsize=7,
                            weight="bold", color=color, zorder=5)
                else:
                    ax.text(c, r, s, ha="center", va="center", fontsize=12, weight="bold",
                            color=color)
    if title:
        ax.set_title(title)
    return fig


def _fmt(v: float) -> str:
    a = abs(v)
    if a >= 9950:
        return f"{v / 1e3:.0f}k"
    if a >= 999.5:
        return f"{v / 1e3:.1f}k"
    return f"{v:.0f}"


def plot_values(
    world: GridWorld,
    values: np.ndarray,
    ax=None,
    *,
    clip: bool = True,
    title: str | None = None,
    annotate: bool | None = None,
) -> Figure:
    """Heat map of a value grid; ``clip=True`` shows negative values as 0 (as the course)."""
    fig, ax = _axes(ax)
    V = np.asarray(values, dtype=float).reshape(world.shape)
    shown = np.maximum(V, 0.0) if clip else V
    im = ax.imshow(shown, cmap="viridis", interpolation="nearest")
    _grid_axes(ax, world)
    cb = fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    cb.set_label("value (reward units)" + (", clipped at 0" if clip else ""))
    if annotate is None:
        annotate = world.n_states <= _ANNOTATE_MAX_CELLS
    if annotate:
        lo, hi = float(shown.min()), float(shown.max())
        mid = lo + 0.6 * (hi - lo)
        for (r, c), v in np.ndenumerate(V):
            ax.text(c, r, _fmt(v), ha="center", va="center", fontsize=6.5,
                    color="black" if shown[r, c] > mid else "white")
    ax.set_title(title or "Value function")
    return fig


def plot_policy(
    world: GridWorld,
    policy: np.ndarray,
    ax=None,
    *,
    optimal: np.ndarray | None = None,
    title: str | None = None,
) -> Figure:
    """Policy arrows over the world; a dot marks "stay".

    With ``optimal`` (``(rows, cols, 5)`` bool) the other tied optimal actions are drawn
    as thin orange arrows (rings for a tied "stay").
    """
    fig, ax = _axes(ax)
    plot_world(world, ax, title=None, corner_labels=True)
    n, m = world.shape
    pol = np.asarray(policy).reshape(n, m)
    rr, cc = np.mgrid[0:n, 0:m]
    scale = 0.6  # arrow length in cells
    for a, (dr, dc) in enumerate(ACTION_DELTAS):
        if a == STAY:
            continue
        mask = pol == a
        ax.quiver(cc[mask], rr[mask], dc * scale * np.ones(mask.sum()),
                  dr * scale * np.ones(mask.sum()), angles="xy", scale_units="xy", scale=1.0,
                  color="tab:blue", width=0.008, headwidth=4, pivot="mid", zorder=3)
    stay = pol == STAY
    ax.plot(cc[stay], rr[stay], "o", color="tab:blue", markersize=6, zorder=3)
    if optimal is not None:
        opt = np.asarray(optimal, dtype=bool).reshape(n, m, -1).copy()
        opt[rr, cc, pol] = False  # only the extra tied actions
        for a, (dr, dc) in enumerate(ACTION_DELTAS):
            mask = opt[:, :, a]
            if not mask.any():
                continue
            if a == STAY:
                ax.plot(cc[mask], rr[mask], "o", mfc="none", mec="tab:orange", markersize=9,
                        zorder=4)
                continue
            ax.quiver(cc[mask], rr[mask], dc * scale * np.ones(mask.sum()),
                      dr * scale * np.ones(mask.sum()), angles="xy", scale_units="xy",
                      scale=1.0, color="tab:orange", width=0.005, headwidth=4, pivot="mid",
                      zorder=4)
    ax.set_title(title or "Policy (blue; orange: tied alternatives; dot: stay)")
    return fig


def plot_mesh(
    world: GridWorld,
    values: np.ndarray,
    ax=None,
    *,
    clip: bool = False,
    title: str | None = None,
) -> Figure:
    """3-D mesh (surface with grid lines) of a value grid; the sheet asks for a mesh plot."""
    if ax is None:
        fig = figures.new_figure((7.0, 5.5))
        ax = fig.add_subplot(projection="3d")
    fig = ax.figure
    V = np.asarray(values, dtype=float).reshape(world.shape)
    Z = np.maximum(V, 0.0) if clip else V
    n, m = world.shape
    C, R = np.meshgrid(np.arange(m), np.arange(n))
    ax.plot_surface(C, R, Z, cmap="viridis", edgecolor="k", linewidth=0.3, alpha=0.9)
    ax.set_xlabel("column")
    ax.set_ylabel("row")
    # compact tick labels ("-100k", not "-100000") and padding keep the z label clear of them
    ax.zaxis.set_major_formatter(FuncFormatter(lambda v, _pos: _fmt(v)))
    ax.set_zlabel("value (reward units)", labelpad=10)
    ax.set_ylim(n - 1, 0)  # row 0 at the back, as in the top-down pictures
    ax.view_init(elev=35, azim=-60)
    ax.set_title(title or "Value function (mesh)")
    return fig


def course_figure(
    solution: GridSolution,
    *,
    steps_left: int | None = None,
    clip: bool = True,
    title: str | None = None,
) -> Figure:
    """The course's figure layout: value heat map (left) and policy over the world (right)."""
    values, policy, optimal = solution.at(steps_left)
    fig = figures.new_figure((13.0, 5.0))
    a1, a2 = fig.subplots(1, 2)
    plot_values(solution.world, values, a1, clip=clip, title="Values" + (
        f" ({steps_left} steps left)" if steps_left is not None else ""))
    plot_policy(solution.world, policy, a2, optimal=optimal,
                title="Policy (blue; orange: tied; dot: stay)")
    fig.suptitle(title or solution.describe(), fontsize=13)
    fig.tight_layout()
    return fig


def plot_convergence(
    episodes: Sequence[float] | np.ndarray,
    curves: Mapping[str, np.ndarray],
    *,
    ax=None,
    title: str = "Model-free learning vs. value iteration",
    ylabel: str = r"$\|V - V^*\|_\infty / \|V^*\|_\infty$",
    floors: Mapping[str, float] | None = None,
) -> Figure:
    """Error curves against the number of episodes (log y); optional horizontal floors."""
    fig, ax = _axes(ax, figsize=(7.0, 4.5))
    ep = np.asarray(episodes, dtype=float)
    for i, (label, err) in enumerate(curves.items()):
        ax.plot(ep, np.asarray(err, dtype=float), label=label, color=f"C{i}", lw=1.6)
    for i, (label, y) in enumerate((floors or {}).items()):
        ax.axhline(y, color=f"C{i + len(curves)}", ls="--", lw=1.0, label=label)
    ax.set_yscale("log")
    ax.set_xlabel("episodes")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return fig


def plot_horizon_sweep(sweeps: Mapping[str, object]) -> Figure:
    """Optimal first actions of one cell against the horizon, ties shown as ties.

    ``sweeps`` maps a label (``"deterministic"``) to a
    :class:`~robolearn.gridworld.analysis.HorizonSweep`. A filled marker is the one
    optimal action; where several actions are optimal (a tie) every one of them is
    drawn hollow and joined by a bar, so no tie-breaking rule decides the picture.
    """
    fig = figures.new_figure((8.6, 4.2))
    ax = fig.subplots()
    offsets = np.linspace(-0.14, 0.14, len(sweeps)) if len(sweeps) > 1 else [0.0]
    for i, ((label, sw), dy) in enumerate(zip(sweeps.items(), offsets, strict=True)):
        color = f"C{i}"
        unique_t, unique_a, tied_t, tied_a = [], [], [], []
        for t, opt in zip(sw.horizons, sw.optimal_sets, strict=True):
            opt = sorted(opt)
            if len(opt) == 1:
                unique_t.append(t)
                unique_a.append(opt[0] + dy)
            else:
                tied_t += [t] * len(opt)
                tied_a += [a + dy for a in opt]
                ax.plot([t, t], [opt[0] + dy, opt[-1] + dy], color=color, lw=0.8, alpha=0.5)
        changes = ", ".join(map(str, sw.set_change_points)) or "never"
        ax.plot(unique_t, unique_a, "o", color=color, ms=5.5,
                label=f"{label}: the optimal action (set changes at T = {changes})")
        if tied_t:
            ax.plot(tied_t, tied_a, "o", mfc="none", mec=color, ms=7, mew=1.3,
                    label=f"{label}: tied optimal actions")
    ax.set_yticks(range(len(ACTION_NAMES)), ACTION_NAMES)
    ax.set_ylim(-0.5, len(ACTION_NAMES) - 0.5)
    ax.set_xlabel("horizon T (steps left at the start)")
    ax.set_ylabel("optimal first action")
    r, c = next(iter(sweeps.values())).cell
    ax.set_title(f"Optimal first action in cell ({r},{c}) = course state ({r + 1},{c + 1})")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    return fig


__all__ = [
    "ACTION_NAMES",
    "course_figure",
    "plot_convergence",
    "plot_horizon_sweep",
    "plot_mesh",
    "plot_policy",
    "plot_values",
    "plot_world",
]
