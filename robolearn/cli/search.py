"""``robolearn search``: episodic policy search on the throwing task.

``robolearn search run`` runs (or resumes) an experiment into a run directory,
``robolearn search plot`` draws learning curves of one or more run directories.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from robolearn.cli import add_common, examples, subparser
from robolearn.errors import ParameterError
from robolearn.io import dumps, output_dir, output_file

#: Flag name -> RunConfig field; ``None`` defaults mean "the course's value, or the
#: stored run's value with --resume".
_HYPER = {
    "method": "method", "baseline": "baseline", "alpha": "alpha", "learn_sigma": "learn_sigma",
    "sigma_min": "sigma_min", "alpha_sigma": "alpha_sigma", "epsilon": "epsilon",
    "temperature": "temperature", "trials": "trials", "iterations": "iterations",
    "samples": "samples", "profile": "profile", "seed": "seed", "sigma0": "sigma0",
    "mu0": "mu0",
}


def register(subparsers) -> None:
    p = subparser(subparsers, "search", help="policy search on the ball-throwing task",
                  epilog=examples(
                      "robolearn search run --baseline mean --alpha 0.1 --out runs/mean01",
                      "robolearn search plot runs/mean01 runs/mean04 --out curves.png"))
    sub = p.add_subparsers(dest="search_command", metavar="ACTION")
    sub.required = True

    r = subparser(sub, "run", help="run or resume a policy-search experiment",
                  description="Trials x iterations x episodes of a search method on the throwing "
                  "task; writes config.json, log/iter_*.json, checkpoint.pkl, results.npz and "
                  "summary.json into --out.",
                  epilog=examples(
                      "robolearn search run --method pg --baseline none --alpha 0.1 --out runs/nb",
                      "robolearn search run --alpha 0.4 --learn-sigma --sigma-min 0.1 --out runs/ls",
                      "robolearn search run --method cma --out runs/cma --workers 2",
                      "robolearn search run --out runs/nb --resume",
                      "robolearn search run --out runs/x --scheduler tcp://10.0.0.5:8786 --json"))
    r.add_argument("--method", choices=None, default=None,
                   help="pg | natural | em | cma (default pg)")
    r.add_argument("--baseline", default=None, help="none | mean | optimal (default mean)")
    r.add_argument("--alpha", type=float, default=None,
                   help="learning rate of pg, mu <- mu + alpha grad/N (default 0.1)")
    r.add_argument("--learn-sigma", action="store_true", default=None,
                   help="also learn sigma (pg: in log sigma; natural; em)")
    r.add_argument("--sigma-min", type=float, default=None,
                   help="lower bound on sigma when it is learned (default 0.1)")
    r.add_argument("--alpha-sigma", type=float, default=None,
                   help="pg step size on log sigma, standardised returns (default 0.1)")
    r.add_argument("--epsilon", type=float, default=None,
                   help="natural gradient: KL bound per iteration (default 2.0)")
    r.add_argument("--temperature", type=float, default=None,
                   help="em: lambda of the exponential transformation (default 7)")
    r.add_argument("--sigma0", type=float, default=None, help="initial sigma (default 10)")
    r.add_argument("--mu0", type=float, default=None, help="initial mean, every dim (default 0)")
    r.add_argument("--trials", type=int, default=None, help="independent trials (default 10)")
    r.add_argument("--iterations", type=int, default=None, help="iterations (default 100)")
    r.add_argument("--samples", type=int, default=None, help="episodes per iteration (default 25)")
    r.add_argument("--profile", default=None, help="course | physical (default course)")
    r.add_argument("--seed", type=int, default=None, help="run seed (default 0)")
    r.add_argument("--out", required=True, type=Path, help="run directory")
    r.add_argument("--resume", action="store_true", help="continue the run in --out")
    par = r.add_mutually_exclusive_group()
    par.add_argument("--workers", type=int, default=None,
                     help="local worker processes (default: CPU count, at most --trials)")
    par.add_argument("--scheduler", default=None, help="Dask scheduler address, tcp://host:port")
    add_common(r)
    r.set_defaults(func=_run)

    pl = subparser(sub, "plot", help="learning curves of run directories",
                   epilog=examples("robolearn search plot runs/nb --out fig5.png",
                                   "robolearn search plot runs/a runs/b --out cmp.pdf --symlog"))
    pl.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR")
    pl.add_argument("--out", required=True, type=Path,
                    help="figure file; PNG and PDF are both written (suffix .png or .pdf)")
    pl.add_argument("--symlog", action="store_true", help="symmetric-log y axis")
    pl.add_argument("--title", default=None)
    add_common(pl)
    pl.set_defaults(func=_plot)


def _run(args: argparse.Namespace) -> int:
    from robolearn.policy_search.runner import CONFIG, RunConfig, run_experiment

    output_dir(args.out, "--out")  # before any work: refuse a file, '.', a path under a file
    given = {field: getattr(args, flag) for flag, field in _HYPER.items()
             if getattr(args, flag) is not None}
    base = RunConfig()
    if args.resume:
        cfg_path = args.out / CONFIG
        if not cfg_path.is_file():
            raise ParameterError("resume", f"{args.out}: no {CONFIG} to resume")
        base = RunConfig.from_dict(json.loads(cfg_path.read_text()))
        for k, v in given.items():
            if getattr(base, k) != v:
                raise ParameterError(
                    k.replace("_", "-"),
                    f"{v} differs from the run being resumed ({getattr(base, k)})")
    cfg = RunConfig.from_dict(base.to_dict() | given)
    if cfg.objective is None:
        cfg.objective = {"kind": "throw", "profile": cfg.profile}
    cfg.validate()
    if args.workers is not None and args.workers < 1:
        raise ParameterError("workers", f"must be >= 1, got {args.workers}")
    workers = args.workers if args.workers is not None else min(cfg.trials, os.cpu_count() or 1)
    summary = run_experiment(cfg, args.out, resume=args.resume, workers=workers,
                             scheduler=args.scheduler)
    keys = ("final_mean_return", "final_ci95", "diverged", "wall_seconds", "episodes")
    if args.json:
        out = {k: summary[k] for k in keys} | {
            "method": cfg.method, "run_dir": str(args.out),
            "diverged_trials": summary["diverged_trials"],
            "best_theta": summary["best_theta"], "best_theta_return": summary["best_theta_return"],
        }
        print(dumps(out))
    else:
        lo, hi = summary["final_ci95"]
        print(f"{cfg.method}: final mean return {summary['final_mean_return']:.6g} "
              f"(95% CI {lo:.6g} .. {hi:.6g}) over {cfg.trials} trials; "
              f"diverged: {summary['diverged_trials']}/{cfg.trials}; "
              f"{summary['episodes']} episodes in {summary['wall_seconds']:.1f} s -> {args.out}")
    return 0


def _plot(args: argparse.Namespace) -> int:
    from robolearn.policy_search.plots import plot_runs

    output_file(args.out, "--out", suffixes=(".png", ".pdf"))
    paths = plot_runs(args.runs, args.out, symlog=args.symlog, title=args.title)
    if args.json:
        print(dumps({"files": [str(p) for p in paths]}))
    else:
        sys.stdout.write("wrote " + ", ".join(str(p) for p in paths) + "\n")
    return 0
