"""Discounted grid-world solves (gamma = 0.8, eps = 1e-6) against pymdptoolbox.

Same MDPs in one run: the course grid (deterministic and stochastic) and square
stochastic worlds tiled from the course grid, up to 1000 x 1000 (1e6 states).

Same accuracy: pymdptoolbox's ``ValueIteration`` caps its iterations with a bound and
stops on a *span* rule, which can stop with a sup-norm error far above eps.  Both
solvers start from ``V = 0`` and apply the same Bellman operator, so their iterates
coincide; pymdptoolbox is therefore run for exactly the number of sweeps that our
sup-norm rule (``||V_{n+1} - V_n|| < eps (1 - gamma) / gamma``, which guarantees
``||V - V*|| <= eps``) needs, and its result is checked to match ours.  Its time
includes building its input (list of sparse matrices) and its input checks, as a
user pays them.  pymdptoolbox runs only up to 100 x 100 (it took tens of seconds there
and ran out of memory at 300 x 300); the 1e6-state case is compared with this
package's own stacked-CSR value iteration instead.

``ratio`` = our time / baseline time (below 1: faster).

CLI rows: ``robolearn gridworld solve --grid FILE --discount 0.8 --stochastic [--json]``
run in-process (stdout to /dev/null) against the library call it wraps (``GridWorld.load``
plus ``gw.solve``) in the same process: the command line must not cost more than the solve
(ratio < 2).
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

if __package__ in (None, ""):  # run as a script: python benchmarks/bench_gridworld.py
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
import scipy.sparse as sp

from benchmarks._timing import best_time, row
from robolearn import gridworld as gw
from robolearn.mdp import value_iteration

GAMMA = 0.8
EPS = 1e-6
BENCH = "gridworld discounted VI"


def _pymdptoolbox_solve(world: gw.GridWorld, stochastic: bool, n_iter: int) -> np.ndarray:
    import mdptoolbox.mdp

    mdp = gw.transition_model(world, stochastic)
    # spmatrix, not sparray: pymdptoolbox calls .todense().A1 on it.
    P = [sp.csr_matrix(mdp.transition_matrix(a)) for a in range(mdp.n_actions)]
    R = world.rewards.ravel().copy()
    vi = mdptoolbox.mdp.ValueIteration(P, R, GAMMA, epsilon=1e-300, max_iter=n_iter)
    vi.max_iter = n_iter  # its own bound would override the sweep count
    vi.run()
    return np.asarray(vi.V)


def _case(name: str, world: gw.GridWorld, stochastic: bool, with_toolbox: bool) -> list[dict]:
    rows = []
    fast = gw.solve_discounted(world, GAMMA, stochastic=stochastic, eps=EPS)
    t_fast = best_time(lambda: gw.solve_discounted(world, GAMMA, stochastic=stochastic, eps=EPS),
                       3 if world.n_states < 200_000 else 1)
    t0 = time.perf_counter()
    mdp = gw.transition_model(world, stochastic)
    t_build = time.perf_counter() - t0
    sparse = value_iteration(mdp, GAMMA, eps=EPS)
    assert sparse.iterations == fast.iterations
    assert np.max(np.abs(sparse.values - fast.values)) < 1e-6
    t_sparse = best_time(lambda: value_iteration(mdp, GAMMA, eps=EPS),
                         3 if world.n_states < 200_000 else 1)
    # Below ~1e4 states the per-block Python overhead dominates; the structure pays off above.
    if world.n_states >= 1_000_000:
        target = "< 3 s"
    elif world.n_states >= 10_000:
        target = "ratio < 1"
    else:
        target = ""
    rows.append(row(BENCH, f"{name}, structured", t_fast, "s",
                    "robolearn.mdp stacked-CSR VI (same sweeps)", t_fast / t_sparse, target))
    rows.append(row(BENCH, f"{name}, stacked-CSR VI", t_sparse, "s",
                    f"(+{t_build:.2f} s to build P)", None, ""))
    if with_toolbox:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # its own SparseEfficiencyWarnings
            V_tb = _pymdptoolbox_solve(world, stochastic, fast.iterations)
        t_tb = time.perf_counter() - t0
        err = float(np.max(np.abs(V_tb - fast.values)))
        assert err < 1e-6, f"pymdptoolbox iterates differ by {err}"
        rows.append(row(BENCH, f"{name}, structured", t_fast, "s", "pymdptoolbox ValueIteration",
                        t_fast / t_tb, "ratio < 1"))
        rows.append(row(BENCH, f"{name}, stacked-CSR VI", t_sparse, "s",
                        "pymdptoolbox ValueIteration", t_sparse / t_tb, "ratio < 1"))
    rows.append(row(BENCH, f"{name}, sweeps to eps=1e-6", fast.iterations, "iterations", "",
                    None, ""))
    return rows


def _cli_rows(n: int, tmp: Path) -> list[dict]:
    import contextlib
    import os

    from robolearn.cli import main

    world = gw.course_world().tile(n, n)
    grid = tmp / f"grid{n}.txt"
    grid.write_text(world.to_text())

    def library():
        gw.solve(gw.GridWorld.load(grid), discount=GAMMA, stochastic=True, eps=EPS)

    def cli(*extra: str):
        with open(os.devnull, "w") as sink, contextlib.redirect_stdout(sink):
            code = main(["gridworld", "solve", "--grid", str(grid), "--discount", str(GAMMA),
                         "--stochastic", "-q", *extra])
        assert code == 0

    repeat = 3 if n <= 300 else 1
    t_lib = best_time(library, repeat)
    rows = []
    for extra, label in (((), "text"), (("--json",), "--json")):
        t_cli = best_time(lambda extra=extra: cli(*extra), repeat)
        rows.append(row("gridworld CLI", f"{n}x{n} stochastic solve, {label}", t_cli, "s",
                        "library GridWorld.load + gw.solve", t_cli / t_lib, "ratio < 2"))
    return rows


def run(quick: bool = False) -> list[dict]:
    """Rows for the course grid and tiled stochastic squares (``quick``: up to 30 x 30)."""
    try:
        import mdptoolbox.mdp  # noqa: F401

        have_tb = True
    except ImportError:  # benchmark-only dependency
        have_tb = False
    course = gw.course_world()
    rows = _case("course 9x10 deterministic", course, False, have_tb)
    rows += _case("course 9x10 stochastic", course, True, have_tb)
    sizes = [30] if quick else [30, 100, 300, 1000]
    for n in sizes:
        rows += _case(f"{n}x{n} stochastic", course.tile(n, n), True, have_tb and n <= 100)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        for n in [100] if quick else [300, 1000]:
            rows += _cli_rows(n, Path(tmp))
    return rows


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    for r in run(quick):
        ratio = "" if r["ratio"] is None else f"ratio {r['ratio']:.3g}"
        print(f"{r['case']:45s} {r['value']:10.4g} {r['unit']:10s} {ratio:14s} "
              f"vs {r['baseline']} {r['target']}")
