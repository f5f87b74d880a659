"""``robolearn gridworld``: solve the course grid world (or your own) and sweep horizons."""

from __future__ import annotations

from robolearn.cli import add_common, examples, subparser
from robolearn.errors import ParameterError
from robolearn.io import output_dir


def _reward(text: str) -> tuple[str, float]:
    """argparse type of ``--reward SYMBOL=VALUE``."""
    import argparse
    import math

    symbol, sep, value = text.partition("=")
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not sep or not symbol.strip() or not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"expected SYMBOL=VALUE with a finite value, got {text!r}")
    return symbol.strip(), number


def _load(args):
    from robolearn.gridworld import GridWorld, course_grid_path
    from robolearn.gridworld.world import COURSE_REWARDS

    rewards = dict(COURSE_REWARDS) | dict(args.reward or [])
    return GridWorld.load(course_grid_path() if args.grid is None else args.grid, rewards)


def _solve(args) -> int:
    from robolearn import gridworld as gw
    from robolearn.io import dumps

    if args.horizon is not None and args.horizon < 1:
        raise ParameterError("--horizon", f"must be >= 1, got {args.horizon}")
    if args.discount is not None and not 0.0 <= args.discount < 1.0:
        raise ParameterError("--discount", f"must lie in [0, 1), got {args.discount:g}")
    if not args.eps > 0:
        raise ParameterError("--eps", f"must be positive, got {args.eps:g}")
    if args.plot is not None:
        output_dir(args.plot, "--plot")  # before the solve: refuse a file, '.', a path under a file
    world = _load(args)
    horizon = args.horizon if args.discount is None and args.horizon is not None else None
    if args.discount is None and horizon is None:
        horizon = 15  # the course's finite horizon
    sol = gw.solve(world, horizon=horizon, discount=args.discount,
                   stochastic=args.stochastic, eps=args.eps, method=args.method)
    plots = []
    if args.plot is not None:
        from robolearn.gridworld import plots as gp

        stem = f"finite_T{sol.horizon}" if sol.horizon else f"infinite_gamma{sol.discount:g}"
        stem = f"gridworld_{stem}_{'stochastic' if sol.stochastic else 'deterministic'}"
        for p in gp.save_figure(gp.course_figure(sol), args.plot, stem):
            plots.append(str(p))
        for p in gp.save_figure(gp.plot_mesh(world, sol.values), args.plot, stem + "_mesh"):
            plots.append(str(p))
    ties = sol.ties()
    if args.json:
        out = {
            "shape": list(world.shape),
            "horizon": sol.horizon,
            "discount": sol.discount,
            "stochastic": sol.stochastic,
            "values": sol.values,
            "policy": sol.policy,
            "ties": ties,
            "actions": list(gw.ACTION_NAMES),
        }
        if sol.horizon is None:
            out["iterations"] = sol.iterations
            out["error_bound"] = sol.result.error_bound
            out["method"] = sol.result.method
        if plots:
            out["files"] = plots
        print(dumps(out))
        return 0
    print(sol.describe() + (f", {sol.iterations} iterations" if sol.iterations else ""))
    print("values" + (f" ({sol.horizon} steps left)" if sol.horizon else "") + ":")
    for row in sol.values:
        print(" ".join(f"{v:10.1f}" for v in row))
    print("policy (v down, > right, ^ up, < left, o stay; lowest id among ties):")
    print(gw.policy_text(sol.policy))
    print(f"{len(ties)} cells with tied optimal actions")
    for p in plots:
        print(f"wrote {p}")
    return 0


def _sweep(args) -> int:
    from robolearn.gridworld import ACTION_NAMES
    from robolearn.gridworld.analysis import horizon_sweep
    from robolearn.io import dumps

    if args.max_horizon < 1:
        raise ParameterError("--max-horizon", f"must be >= 1, got {args.max_horizon}")
    world = _load(args)
    r, c = args.state
    world.check_cell(r, c, name="--state")
    sw = horizon_sweep(world, (r, c), args.max_horizon, stochastic=args.stochastic)
    if args.json:
        print(dumps({**sw.to_dict(), "stochastic": bool(args.stochastic)}))
        return 0
    print(f"cell ({r}, {c}) (course numbering ({r + 1},{c + 1})), "
          f"{'stochastic' if args.stochastic else 'deterministic'}")
    for T, a, opt, v in zip(sw.horizons, sw.actions, sw.optimal_sets, sw.values, strict=True):
        tied = " (tied: " + ", ".join(ACTION_NAMES[o] for o in opt) + ")" if len(opt) > 1 else ""
        print(f"T={T:3d}  {ACTION_NAMES[a]:5s}  V={v:12.1f}{tied}")
    print(f"action changes at T = {sw.change_points or 'never'}")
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
            "robolearn gridworld solve --discount 0.8 --eps 1e-8 --method pi",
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
    s.add_argument("--plot", metavar="DIR", help="write value/policy and mesh figures (PNG+PDF)")
    add_common(s)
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
    w.set_defaults(func=_sweep)


__all__ = ["register"]
