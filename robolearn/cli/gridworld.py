"""``robolearn gridworld``: solve the course grid world (or your own) and sweep horizons."""

from __future__ import annotations

import sys
from pathlib import Path

from robolearn.cli import ALWAYS, Rule, add_common, examples, option_rules, subparser
from robolearn.errors import ParameterError
from robolearn.io import output_dir
from robolearn.numparse import parse_float


def _reward(text: str) -> tuple[str, float]:
    """argparse type of ``--reward SYMBOL=VALUE``."""
    import argparse
    import math

    symbol, sep, value = text.partition("=")
    try:
        number = parse_float(value)
    except ValueError:
        number = math.nan
    if not sep or not symbol.strip() or not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"expected SYMBOL=VALUE with a finite value, got {text!r}")
    return symbol.strip(), number


def _load(args):
    import numpy as np

    from robolearn.gridworld import GridWorld, course_grid_path
    from robolearn.gridworld.world import COURSE_REWARDS

    given = dict(args.reward or [])
    world = GridWorld.load(course_grid_path() if args.grid is None else args.grid,
                           dict(COURSE_REWARDS) | given)
    present = set(np.unique(world.symbols).tolist())
    absent = sorted(set(given) - present)
    if absent:
        raise ParameterError(
            "--reward", f"symbol(s) {', '.join(absent)} do not occur in the grid "
            f"(its symbols: {' '.join(sorted(present))})"
        )
    return world


#: Library argument name -> the flag a user typed, for errors raised by the solvers.
_FLAGS = {"horizon": "--horizon", "max_horizon": "--max-horizon", "reward": "--reward",
          "max_iter": "--max-iter", "world": "--grid"}
#: Largest grid ``--plot`` draws (one arrow and one mesh vertex per cell).
PLOT_MAX_CELLS = 40_000
#: Most value-iteration sweeps ``--max-iter`` allows (a discount of 0.9999 reaches 1e-6 in
#: about 2e5 sweeps; beyond this a solve would run for hours).
MAX_ITER = 10_000_000

#: When each option has an effect (the rest is refused; see robolearn.cli.Rule).
SOLVE_RULES = {
    "--horizon": ALWAYS, "--discount": ALWAYS, "--stochastic": ALWAYS, "--grid": ALWAYS,
    "--reward": ALWAYS, "--plot": ALWAYS,
    "--eps": Rule({"--discount": None, "--method": ("structured", "vi")}),
    "--method": Rule({"--discount": None}),
    "--max-iter": Rule({"--discount": None}),
}
SWEEP_RULES = {"--state": ALWAYS, "--max-horizon": ALWAYS, "--stochastic": ALWAYS,
               "--grid": ALWAYS, "--reward": ALWAYS}


def _as_flag(exc: ParameterError) -> ParameterError:
    """The same error under the command-line flag's name."""
    flag = _FLAGS.get(exc.name)
    return exc if flag is None else ParameterError(flag, exc.message)


def _ties_json(optimal) -> str:
    """``json.dumps`` of the cells with more than one optimal action (``[{"cell": [r, c],
    "actions": [a, ...]}, ...]``), vectorised over millions of cells: the action sets are
    encoded once each (a bit mask), the cells with one ``%`` per tie."""
    import json

    import numpy as np

    n_act = optimal.shape[2]
    code = optimal.astype(np.int64) @ (1 << np.arange(n_act))  # action set as a bit mask
    rows, cols = np.nonzero(optimal.sum(axis=2) > 1)
    sets = [json.dumps([a for a in range(n_act) if m >> a & 1]) for m in range(1 << n_act)]
    item = '{"cell": [%d, %d], "actions": %s}'
    return "[" + ", ".join(item % (r, c, sets[m]) for r, c, m in
                           zip(rows.tolist(), cols.tolist(), code[rows, cols].tolist(), strict=True)) + "]"


def _json_matrix(a) -> str:
    """``json.dumps(a.tolist())`` of a 2-D float or integer array, byte for byte, with each
    distinct value encoded once: a solved world repeats few values (a tiled 1000 x 1000
    course world has a few hundred in 1e6 cells), and encoding a float is the cost."""
    import json

    import numpy as np

    a = np.asarray(a)
    if a.ndim != 2 or a.size == 0 or a.dtype.kind not in "fiu":
        return json.dumps(a.tolist())
    if a.dtype.kind == "f":
        a = np.ascontiguousarray(a, dtype=np.float64)
        keys = a.view(np.int64)  # the bit pattern: -0.0 and 0.0 encode differently
    else:
        keys = a
    uniq, inverse = np.unique(keys.ravel(), return_inverse=True)
    if uniq.size * 2 > a.size:  # mostly distinct: nothing to share
        return json.dumps(a.tolist())
    if a.dtype.kind == "f":
        uniq = uniq.view(np.float64)
    # One C-encoder call for the distinct values; no number's JSON text holds ", ".
    words = json.dumps(uniq.tolist())[1:-1].split(", ")
    flat = list(map(words.__getitem__, inverse.tolist()))
    m = a.shape[1]
    return "[" + ", ".join("[" + ", ".join(flat[i:i + m]) + "]" for i in range(0, len(flat), m)) + "]"


def _text_table(values) -> str:
    """Values as fixed-width text; one C-level ``%`` per row (fast for 1e6 cells)."""
    fmt = " ".join(["%10.1f"] * values.shape[1])
    return "\n".join(fmt % tuple(row) for row in values.tolist())


def _not_converged(res, args) -> str:
    return (f"value iteration not converged after {res.iterations} iterations "
            f"(--max-iter {args.max_iter}): ||V - V*||_inf <= {res.error_bound:.3g}, not the "
            f"requested --eps {args.eps:g}; raise --max-iter or use --method pi")


def _solve(args) -> int:
    import json

    import numpy as np

    from robolearn import gridworld as gw
    from robolearn import validate
    from robolearn.cli import EXIT_NOT_CONVERGED, print_error

    if args.horizon is not None:
        validate.positive_int("--horizon", args.horizon)
    if args.discount is not None:
        validate.discount("--discount", args.discount)
    validate.positive("--eps", args.eps)
    validate.positive_int("--max-iter", args.max_iter, maximum=MAX_ITER)
    if args.plot is not None:
        output_dir(args.plot, "--plot", allow_cwd=True)  # before the solve: a file, under a file
    world = _load(args)
    horizon = args.horizon if args.discount is None and args.horizon is not None else None
    if args.discount is None and horizon is None:
        horizon = 15  # the course's finite horizon
    if args.plot is not None:
        if world.n_states > PLOT_MAX_CELLS:
            n, m = world.shape
            raise ParameterError("--plot", f"the {n} x {m} grid has more than {PLOT_MAX_CELLS} "
                                 "cells, too many to draw (one arrow per cell); solve without "
                                 "--plot and use --json")
    try:
        sol = gw.solve(world, horizon=horizon, discount=args.discount,
                       stochastic=args.stochastic, eps=args.eps, method=args.method,
                       max_iter=args.max_iter)
    except ParameterError as exc:  # name the flag the user typed
        raise _as_flag(exc) from None
    converged = sol.horizon is not None or bool(sol.result.converged)
    values, policy, optimal = sol.at()
    plots = []
    if args.plot is not None:
        from robolearn.figures import save_figure
        from robolearn.gridworld import plots as gp

        stem = f"finite_T{sol.horizon}" if sol.horizon else f"infinite_gamma{sol.discount:g}"
        stem = f"gridworld_{stem}_{'stochastic' if sol.stochastic else 'deterministic'}"
        for p in save_figure(gp.course_figure(sol), Path(args.plot) / stem):
            plots.append(str(p))
        for p in save_figure(gp.plot_mesh(world, sol.values), Path(args.plot) / f"{stem}_mesh"):
            plots.append(str(p))
    if args.json:
        # The grids (1e6 cells at 1000 x 1000) are encoded by the vectorised helpers above and
        # spliced in; the rest is plain json (every number a finite Python float/int: the
        # solvers refuse overflow). The bytes are json.dumps' of the same object (tested).
        out = {
            "shape": list(world.shape),
            "horizon": sol.horizon,
            "discount": sol.discount,
            "stochastic": bool(sol.stochastic),
            "converged": converged,
            "values": _json_matrix(values),
            "policy": _json_matrix(policy),
            "ties": _ties_json(optimal),
            "actions": list(gw.ACTION_NAMES),
        }
        if sol.horizon is None:
            out["iterations"] = int(sol.iterations)
            out["error_bound"] = float(sol.result.error_bound)
            out["method"] = sol.result.method
        if plots:
            out["files"] = plots
        encoded = ("values", "policy", "ties")
        sys.stdout.write("{" + ", ".join(f"{json.dumps(k)}: {v if k in encoded else json.dumps(v)}"
                                         for k, v in out.items()) + "}\n")
    else:
        head = sol.describe()
        if sol.horizon is None:
            head += (f", {sol.iterations} iterations ({sol.result.method}), "
                     f"||V - V*||_inf <= {sol.result.error_bound:.2g}")
        lines = [head,
                 "values" + (f" ({sol.horizon} steps left)" if sol.horizon else "") + ":",
                 _text_table(values),
                 "policy (v down, > right, ^ up, < left, o stay; lowest id among ties):",
                 gw.policy_text(policy),
                 f"{int(np.count_nonzero(optimal.sum(axis=2) > 1))} cells with tied optimal actions"]
        lines += [f"wrote {p}" for p in plots]
        if not converged:
            lines.append("NOT CONVERGED (see stderr)")
        sys.stdout.write("\n".join(lines) + "\n")
    if not converged:
        sys.stdout.flush()
        print_error(_not_converged(sol.result, args))
        return EXIT_NOT_CONVERGED
    return 0


def _sweep(args) -> int:
    from robolearn import validate
    from robolearn.gridworld import ACTION_NAMES
    from robolearn.gridworld.analysis import horizon_sweep
    from robolearn.io import dumps

    validate.positive_int("--max-horizon", args.max_horizon)
    world = _load(args)
    r, c = args.state
    world.check_cell(r, c, name="--state")
    try:
        sw = horizon_sweep(world, (r, c), args.max_horizon, stochastic=args.stochastic)
    except ParameterError as exc:
        if exc.name == "horizon":  # the sweep's horizon is --max-horizon
            raise ParameterError("--max-horizon", exc.message) from None
        raise _as_flag(exc) from None
    if args.json:
        print(dumps({**sw.to_dict(), "stochastic": bool(args.stochastic)}))
        return 0
    lines = [f"cell ({r}, {c}) (course numbering ({r + 1},{c + 1})), "
             f"{'stochastic' if args.stochastic else 'deterministic'}"]
    for T, a, opt, v in zip(sw.horizons, sw.actions, sw.optimal_sets, sw.values, strict=True):
        tied = " (tied: " + ", ".join(ACTION_NAMES[o] for o in opt) + ")" if len(opt) > 1 else ""
        lines.append(f"T={T:3d}  {ACTION_NAMES[a]:5s}  V={v:12.1f}{tied}")
    lines.append(f"action changes at T = {sw.change_points or 'never'}")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


def register(subparsers) -> None:
    p = subparser(
        subparsers, "gridworld",
        help="dynamic programming on the course grid world",
        description="Finite/infinite-horizon dynamic programming on a grid world "
        "(default: the course's 9 x 10 grid). Cells are (row, column) from 0.",
        epilog=examples(
            "robolearn gridworld solve --horizon 15 --json",
            "robolearn gridworld solve --discount 0.8 --stochastic --plot figs",
            "robolearn gridworld sweep --state 8 3 --max-horizon 30 --json",
            "robolearn gridworld solve --grid my_world.txt --discount 0.9",
            "robolearn gridworld solve --horizon 15 --reward C=-10 --reward T=500",
        ),
    )
    sub = p.add_subparsers(dest="gridworld_command", metavar="SUBCOMMAND",
                           parser_class=type(p))
    sub.required = True

    s = subparser(
        sub, "solve", help="solve for a horizon or a discount",
        description="Backward induction (--horizon T, default 15) or value iteration "
        "(--discount G). JSON keys: values, policy (rows x cols; T steps left for finite "
        "horizons), ties, iterations (infinite horizon).",
        epilog=examples(
            "robolearn gridworld solve --horizon 15 --stochastic --json",
            "robolearn gridworld solve --discount 0.8 --eps 1e-8 --method vi",
        ),
    )
    g = s.add_mutually_exclusive_group()
    g.add_argument("--horizon", type=int, help="finite horizon T >= 1 (default 15)")
    g.add_argument("--discount", type=float, help="discount factor in [0, 1)")
    s.add_argument("--stochastic", action="store_true",
                   help="course slip model (0.7 success, 0.1 each side, 0.1 stay)")
    s.add_argument("--grid", metavar="FILE", help="grid text file (default: the course grid)")
    s.add_argument("--reward", type=_reward, action="append", metavar="SYMBOL=VALUE",
                   help="reward of a grid symbol, overriding or adding to the course's "
                   "(O=-1e5 D=35 W=-100 C=-3000 T=1000 0=0); repeatable")
    s.add_argument("--eps", type=float, default=1e-6,
                   help="value-iteration accuracy: ||V - V*||_inf <= eps (default 1e-6)")
    s.add_argument("--method", choices=("structured", "vi", "pi"), default="structured",
                   help="infinite-horizon solver (default structured)")
    s.add_argument("--max-iter", type=int, default=100_000,
                   help=f"value-iteration sweeps before giving up (default 100000, at most "
                   f"{MAX_ITER:.0e}); a solve that stops there is reported as not converged "
                   "(exit status 3)")
    s.add_argument("--plot", metavar="DIR", help="write value/policy and mesh figures (PNG+PDF)")
    add_common(s)
    option_rules(s, SOLVE_RULES)
    s.set_defaults(func=_solve)

    w = subparser(
        sub, "sweep", help="optimal first action of one cell for T = 1..N",
        description="Horizon analysis: the optimal first action of a cell for every horizon "
        "and the horizons where it changes.",
        epilog=examples("robolearn gridworld sweep --state 8 3 --max-horizon 30 --json"),
    )
    w.add_argument("--state", type=int, nargs=2, metavar=("R", "C"), required=True,
                   help="cell (row, column), 0-based")
    w.add_argument("--max-horizon", type=int, default=30, help="largest T (default 30)")
    w.add_argument("--stochastic", action="store_true", help="course slip model")
    w.add_argument("--grid", metavar="FILE", help="grid text file (default: the course grid)")
    w.add_argument("--reward", type=_reward, action="append", metavar="SYMBOL=VALUE",
                   help="reward of a grid symbol (repeatable), as for solve")
    add_common(w)
    option_rules(w, SWEEP_RULES)
    w.set_defaults(func=_sweep)


__all__ = ["register"]
