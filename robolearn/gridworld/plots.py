"""Figures of grid worlds: the world, value heat maps and meshes, policy arrows, convergence.

Every ``plot_*`` function draws into a given axes (or a new figure) and returns the
figure; :func:`save_figure` writes PNG (dpi 150) and PDF side by side, atomically.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.ticker import FixedLocator, FuncFormatter

from robolearn import figures
from robolearn.gridworld.solver import GridSolution
from robolearn.gridworld.world import ACTION_DELTAS, ACTION_NAMES, STAY, GridWorld

if TYPE_CHECKING:
    from robolearn.gridworld.analysis import HorizonSweep

#: Cell colours, sampled from matplotlib's "copper" map like the course's picture;
#: dangerous cells are the darkest.
_SYMBOL_SHADE = {"O": 0.0, "C": 0.35, "W": 0.5, "0": 0.95, "D": 0.75, "T": 0.6}
_LABELLED = ("T", "C", "D", "W")
_ANNOTATE_MAX_CELLS = 400
#: Where the symmetric-log scales of the value plots turn from linear to logarithmic:
#: the course's values run from -1e5 (dangerous cells) through 35 (dirt) to 1e4 (the toy).
LINTHRESH = 100.0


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


def value_label(v: float) -> str:
    """A value as the plots label it: ``-125k``, ``3.8k``, ``525``."""
    a = abs(v)
    if a >= 9950:
        return f"{v / 1e3:.0f}k"
    if a >= 999.5:
        return f"{v / 1e3:.1f}k"
    return f"{v:.0f}"


class SignedLogNorm(Normalize):
    """Colour position of a value: the symmetric-log of :func:`_symlog`, negative values on
    the lower half of the colour map and positive ones on the upper half, each half spread
    over its own range (so 1k and 15k get colours of their own even when -1e5 is drawn)."""

    def __init__(self, vmin: float, vmax: float) -> None:
        super().__init__(vmin=min(float(vmin), -LINTHRESH), vmax=max(float(vmax), LINTHRESH))

    def __call__(self, value, clip=None):
        v: np.ma.MaskedArray = np.ma.asarray(value, dtype=float)
        lo, hi = float(_symlog(np.asarray(self.vmin))), float(_symlog(np.asarray(self.vmax)))
        z = _symlog(np.asarray(v.filled(0.0)))
        out = np.where(z < 0, 0.5 - 0.5 * z / lo, 0.5 + 0.5 * z / hi)
        return np.ma.masked_array(np.clip(out, 0.0, 1.0), mask=np.ma.getmaskarray(v))

    def inverse(self, value):
        lo, hi = float(_symlog(np.asarray(self.vmin))), float(_symlog(np.asarray(self.vmax)))
        t = np.asarray(value, dtype=float)
        z = np.where(t < 0.5, (0.5 - t) / 0.5 * lo, (t - 0.5) / 0.5 * hi)
        return _symlog_inverse(z)


def value_ticks(vmin: float, vmax: float) -> list[float]:
    """Colour-bar ticks: both extremes, 0 and the powers of ten between them (the ones
    crowding an extreme, within a factor of 3, left out)."""
    inner = [t for t in _symlog_ticks(vmin, vmax) if vmin < t < vmax
             and not (t < 0 and vmin / t < 3) and not (t > 0 and vmax / t < 3)]
    return sorted({float(vmin), *inner, float(vmax)})


def text_color(rgba) -> str:
    """Black or white, whichever contrasts more with a cell's colour (WCAG luminance)."""
    def lin(c):
        return c / 12.92 if c <= 0.03928 else ((c + 0.055) / 1.055) ** 2.4

    r, g, b = (lin(float(c)) for c in rgba[:3])
    lum = 0.2126 * r + 0.7152 * g + 0.0722 * b
    return "black" if (lum + 0.05) / 0.05 > 1.05 / (lum + 0.05) else "white"


#: The colour map of the unclipped value plots: diverging, negative values red, positive blue.
VALUE_CMAP = "RdYlBu"


def plot_values(
    world: GridWorld,
    values: np.ndarray,
    ax=None,
    *,
    clip: bool = True,
    title: str | None = None,
    annotate: bool | None = None,
    vrange: tuple[float, float] | None = None,
) -> Figure:
    """Heat map of a value grid, each cell labelled with its value.

    ``clip=True`` colours negative values as 0 on a linear scale (the course's picture);
    ``clip=False`` colours the values themselves on a signed symmetric-log scale
    (:class:`SignedLogNorm`: negative values on one half of a diverging map, positive ones
    on the other), so that -1e5, 35 and 1e4 all get colours of their own; ``vrange``
    (default: the values' own) gives several figures one scale, and the colour bar has
    ticks at both of its ends. The labels are always the unclipped values, in black or
    white, whichever contrasts more with their cell.
    """
    fig, ax = _axes(ax)
    V = np.asarray(values, dtype=float).reshape(world.shape)
    shown = np.maximum(V, 0.0) if clip else V
    lo, hi = vrange if vrange is not None else (float(V.min()), float(V.max()))
    norm = None if clip else SignedLogNorm(lo, hi)
    im = ax.imshow(shown, cmap="viridis" if clip else VALUE_CMAP, interpolation="nearest", norm=norm)
    _grid_axes(ax, world)
    cb = fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    cb.set_label("value (reward units), " + ("colour clipped at 0" if clip else
                                             f"signed symlog\n(linear within +-{LINTHRESH:g})"))
    if norm is not None:
        assert norm.vmin is not None and norm.vmax is not None  # set in SignedLogNorm.__init__
        cb.set_ticks(value_ticks(norm.vmin, norm.vmax))
        cb.ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _pos: value_label(v)))
    if annotate is None:
        annotate = world.n_states <= _ANNOTATE_MAX_CELLS
    if annotate:
        colors = im.cmap(im.norm(shown))
        for (r, c), v in np.ndenumerate(V):
            ax.text(c, r, value_label(v), ha="center", va="center", fontsize=6.5,
                    color=text_color(colors[r, c]))
    ax.set_title(title or "Value function")
    return fig


#: Policy marks: the chosen action blue, tied alternatives orange, each with a white edge
#: so that it reads on the dark dangerous cells too.
_POLICY = {"edgecolor": "white", "linewidth": 0.7}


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
    as thin orange arrows (rings for a tied "stay"). A legend below the grid names every
    kind of mark drawn.
    """
    from matplotlib.lines import Line2D

    fig, ax = _axes(ax)
    plot_world(world, ax, title=None, corner_labels=True)
    n, m = world.shape
    pol = np.asarray(policy).reshape(n, m)
    rr, cc = np.mgrid[0:n, 0:m]
    scale = 0.6  # arrow length in cells
    legend = {}
    for a, (dr, dc) in enumerate(ACTION_DELTAS):
        mask = pol == a
        if a == STAY or not mask.any():
            continue
        ax.quiver(cc[mask], rr[mask], dc * scale * np.ones(mask.sum()),
                  dr * scale * np.ones(mask.sum()), angles="xy", scale_units="xy", scale=1.0,
                  color="tab:blue", width=0.008, headwidth=4, pivot="mid", zorder=3, **_POLICY)
        legend["optimal action"] = Line2D([], [], color="tab:blue", marker=r"$\rightarrow$", ms=12, ls="")
    stay = pol == STAY
    if stay.any():
        ax.plot(cc[stay], rr[stay], "o", color="tab:blue", mec="white", markersize=6, zorder=3)
        legend["optimal: stay"] = Line2D([], [], color="tab:blue", mec="white", marker="o", ls="")
    if optimal is not None:
        opt = np.asarray(optimal, dtype=bool).reshape(n, m, -1).copy()
        opt[rr, cc, pol] = False  # only the extra tied actions
        for a, (dr, dc) in enumerate(ACTION_DELTAS):
            mask = opt[:, :, a]
            if not mask.any():
                continue
            if a == STAY:
                ax.plot(cc[mask], rr[mask], "o", mfc="none", mec="tab:orange", mew=1.6, markersize=9,
                        zorder=4)
                legend["tied: stay"] = Line2D([], [], mfc="none", mec="tab:orange", mew=1.6,
                                              marker="o", ms=9, ls="")
                continue
            ax.quiver(cc[mask], rr[mask], dc * scale * np.ones(mask.sum()),
                      dr * scale * np.ones(mask.sum()), angles="xy", scale_units="xy",
                      scale=1.0, color="tab:orange", width=0.005, headwidth=4, pivot="mid",
                      zorder=4, **_POLICY)
            legend["tied action"] = Line2D([], [], color="tab:orange", marker=r"$\rightarrow$", ms=12,
                                           ls="")
    order = ["optimal action", "optimal: stay", "tied action", "tied: stay"]
    names = [k for k in order if k in legend]
    ax.legend([legend[k] for k in names], names, loc="upper center", bbox_to_anchor=(0.5, -0.12),
              ncol=len(names), fontsize=8, frameon=False)
    ax.set_title(title or "Policy")
    return fig


def plot_mesh(
    world: GridWorld,
    values: np.ndarray,
    ax=None,
    *,
    clip: bool = False,
    title: str | None = None,
) -> Figure:
    """3-D mesh (surface with grid lines) of a value grid; the sheet asks for a mesh plot.

    ``clip=True`` draws max(V, 0) on a linear axis (the course's picture). ``clip=False``
    draws V on a symmetric-log height axis (a 3-D axis has no symlog scale, so the heights
    are transformed and the ticks name the values): on a linear axis the -1e5 cells
    would flatten every other cell into one plane.
    """
    if ax is None:
        fig = figures.new_figure((7.0, 5.5))
        ax = fig.add_subplot(projection="3d")
    fig = ax.figure
    V = np.asarray(values, dtype=float).reshape(world.shape)
    Z = np.maximum(V, 0.0) if clip else _symlog(V)
    n, m = world.shape
    C, R = np.meshgrid(np.arange(m), np.arange(n))
    ax.plot_surface(C, R, Z, cmap="viridis", edgecolor="k", linewidth=0.3, alpha=0.9)
    ax.set_xlabel("column")
    ax.set_ylabel("row")
    # compact tick labels ("-100k", not "-100000") and padding keep the z label clear of them
    if clip:
        ax.zaxis.set_major_formatter(FuncFormatter(lambda v, _pos: value_label(v)))
        ax.set_zlabel("value (reward units)", labelpad=10)
    else:
        ticks = _symlog_ticks(float(V.min()), float(V.max()))
        ax.zaxis.set_major_locator(FixedLocator(_symlog(np.asarray(ticks))))
        z0, z1 = float(_symlog(min(ticks[0], float(V.min())))), float(_symlog(max(ticks[-1], float(V.max()))))
        ax.set_zlim(z0 - 0.02 * (z1 - z0), z1 + 0.02 * (z1 - z0))  # end ticks inside the axis
        ax.zaxis.set_major_formatter(FuncFormatter(lambda z, _pos: value_label(float(_symlog_inverse(z)))))
        ax.set_zlabel("value (reward units, symlog)", labelpad=10)
    ax.set_ylim(n - 1, 0)  # row 0 at the back, as in the top-down pictures
    ax.view_init(elev=35, azim=-60)
    ax.set_title(title or "Value function (mesh)")
    return fig


def _symlog(v: np.ndarray | float) -> Any:
    """sign(v) log10(1 + |v| / LINTHRESH): linear near 0, logarithmic beyond +-LINTHRESH."""
    return np.sign(v) * np.log10(1.0 + np.abs(v) / LINTHRESH)


def _symlog_inverse(z):
    return np.sign(z) * LINTHRESH * (10.0 ** np.abs(z) - 1.0)


def _symlog_ticks(lo: float, hi: float) -> list[float]:
    """0 and the powers of ten from 10 LINTHRESH up to the data's range, both signs (the
    ones nearer 0 would crowd the linear part)."""
    ticks = [0.0]
    for sign, end in ((-1.0, -lo), (1.0, hi)):
        p = 10.0 * LINTHRESH
        while p <= end * 1.5:  # -99999 still gets its -100k tick
            ticks.append(sign * p)
            p *= 10.0
    return sorted(ticks)


def course_figure(
    solution: GridSolution,
    *,
    steps_left: int | None = None,
    clip: bool = True,
    title: str | None = None,
    vrange: tuple[float, float] | None = None,
) -> Figure:
    """The course's figure layout: value heat map (left) and policy over the world (right);
    ``vrange`` gives several such figures one colour scale."""
    values, policy, optimal = solution.at(steps_left)
    fig = figures.new_figure((13.0, 5.0))
    a1, a2 = fig.subplots(1, 2)
    plot_values(solution.world, values, a1, clip=clip, vrange=vrange, title="Values" + (
        f" ({steps_left} steps left)" if steps_left is not None else ""))
    plot_policy(solution.world, policy, a2, optimal=optimal, title="Policy")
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


def plot_horizon_sweep(sweeps: Mapping[str, HorizonSweep]) -> Figure:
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
    "value_label",
]
