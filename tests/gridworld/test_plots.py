"""Figures 2-4 read well (issue 30): one colour range with both ends ticked, labels that
contrast with their cells, policy marks visible on dark cells, a legend for every mark."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from robolearn.gridworld import plots
from robolearn.gridworld.solver import solve
from robolearn.gridworld.world import course_world


def _contrast(a, b) -> float:
    def lum(rgba):
        def lin(c):
            return c / 12.92 if c <= 0.03928 else ((c + 0.055) / 1.055) ** 2.4
        r, g, b_ = (lin(c) for c in rgba[:3])
        return 0.2126 * r + 0.7152 * g + 0.0722 * b_
    hi, lo = sorted((lum(a), lum(b)), reverse=True)
    return (hi + 0.05) / (lo + 0.05)


@pytest.fixture(scope="module")
def solutions():
    world = course_world()
    return [solve(world, horizon=15), solve(world, discount=0.8),
            solve(world, horizon=15, stochastic=True)]


def test_figures_2_to_4_share_one_range_with_both_extremes_ticked(solutions):
    values = [np.asarray(s.at(None)[0], float) for s in solutions]
    vrange = (min(v.min() for v in values), max(v.max() for v in values))
    norms = []
    for sol in solutions:
        fig = plots.course_figure(sol, clip=False, vrange=vrange)
        image = fig.axes[0].images[0]
        norms.append((image.norm.vmin, image.norm.vmax))
        colorbar = fig.axes[-1]
        ticks = colorbar.get_yticks()
        assert ticks.min() == pytest.approx(vrange[0]) and ticks.max() == pytest.approx(vrange[1])
        labels = [t.get_text() for t in colorbar.get_yticklabels()]
        assert plots.value_label(vrange[0]) in labels and plots.value_label(vrange[1]) in labels
    assert len(set(norms)) == 1 and norms[0] == pytest.approx(vrange)


def test_positive_values_get_distinct_colours():
    """The symlog scale put 1k-15k in one yellow."""
    norm = plots.SignedLogNorm(-1.4e5, 1.5e4)
    at = norm(np.array([-1.4e5, -100.0, 0.0, 100.0, 1e3, 1.5e4]))
    assert at[0] == 0 and at[2] == pytest.approx(0.5) and at[-1] == 1
    assert at[-1] - at[-2] > 0.2  # 1k and 15k are far apart on the colour map
    assert np.all(np.diff(at) > 0)
    assert norm.inverse(norm(np.array([-5e3, 2e3]))) == pytest.approx([-5e3, 2e3])


def test_value_labels_contrast_with_their_cells(solutions):
    fig = plots.course_figure(solutions[0], clip=False)
    ax = fig.axes[0]
    image = ax.images[0]
    cells = image.cmap(image.norm(image.get_array()))
    texts = [t for t in ax.texts]
    assert len(texts) == cells.shape[0] * cells.shape[1]
    for t in texts:
        r, c = (round(v) for v in t.get_position()[::-1])
        assert _contrast(to_rgba(t.get_color()), cells[r, c]) >= 4.5


def test_every_policy_mark_has_a_legend_entry_and_reads_on_dark_cells(solutions):
    """The hollow "tied stay" circle was not in the legend; blue arrows sat on black cells."""
    sto = solutions[2]
    _, policy, optimal = sto.at(None)
    fig = plots.course_figure(sto, clip=False)
    ax = next(a for a in fig.axes if a.get_title() == "Policy")
    names = [t.get_text() for t in ax.get_legend().get_texts()]
    pol = np.asarray(policy).reshape(sto.world.shape)
    opt = np.asarray(optimal, bool).reshape(*sto.world.shape, -1).copy()
    rr, cc = np.mgrid[0:pol.shape[0], 0:pol.shape[1]]
    opt[rr, cc, pol] = False
    expected = {"optimal action": bool((pol != plots.STAY).any()),
                "optimal: stay": bool((pol == plots.STAY).any()),
                "tied action": bool(np.delete(opt, plots.STAY, axis=2).any()),
                "tied: stay": bool(opt[:, :, plots.STAY].any())}
    assert expected["tied: stay"]  # the course's stochastic T = 15 has a tied stay
    assert set(names) == {k for k, v in expected.items() if v}
    for q in ax.collections:
        if hasattr(q, "U"):  # the arrows: a white edge around every one
            assert np.allclose(q.get_edgecolor()[0], to_rgba("white"))
