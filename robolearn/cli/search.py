"""``robolearn search``: episodic policy search on the throwing task.

``robolearn search run`` runs (or resumes) an experiment into a run directory,
``robolearn search plot`` draws learning curves of one or more run directories.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from robolearn import validate
from robolearn.cli import ALWAYS, Rule, add_common, examples, option_rules, subparser
from robolearn.errors import ParameterError
from robolearn.io import dumps, output_dir, output_file

__all__ = ["register", "summary_line"]


def _hyper_help() -> dict[str, tuple[str, str, type, tuple | None]]:
    """Flag -> (help, defaults per method, type, choices), generated from the method configs.

    A name that several methods take with different help texts shows each method's.
    """
    from dataclasses import fields

    from robolearn.policy_search.config import METHOD_CONFIGS

    out: dict[str, tuple[dict[str, str], dict[str, object], type, tuple | None]] = {}
    for method, cls in METHOD_CONFIGS.items():
        for f in fields(cls):
            helps, defaults, typ, ch = out.get(f.name, ({}, {}, type(f.default),
                                                        f.metadata.get("choices")))
            helps[method] = f.metadata["help"]
            defaults[method] = f.default
            out[f.name] = (helps, defaults, typ, ch)
    return {name: (_joined(h), "; ".join(f"{m} {_fmt(v)}" for m, v in d.items()), t, ch)
            for name, (h, d, t, ch) in out.items()}


def _joined(helps: dict[str, str]) -> str:
    texts = list(dict.fromkeys(helps.values()))
    if len(texts) == 1:
        return texts[0]
    return "; ".join(f"{', '.join(m for m, h in helps.items() if h == t)}: {t}" for t in texts)


def _fmt(v: object) -> str:
    if isinstance(v, bool):
        return "on" if v else "off"
    return f"{v:g}" if isinstance(v, float) else str(v)


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def register(subparsers) -> None:
    from robolearn.policy_search.config import METHODS, run_fields

    p = subparser(subparsers, "search", help="policy search on the ball-throwing task",
                  epilog=examples(
                      "robolearn search run --baseline mean --alpha 0.1 --out runs/mean01",
                      "robolearn search plot runs/mean01 runs/mean04 --out curves.png"))
    sub = p.add_subparsers(dest="search_command", metavar="ACTION")
    sub.required = True

    r = subparser(sub, "run", help="run or resume a policy-search experiment",
                  description="Trials x iterations x episodes of a search method on the throwing "
                  "task; writes config.json, log/iter_*.json, manifest.json (the verified checkpoint), "
                  "results.npz and summary.json into --out (locked while it runs). An option that does not "
                  "apply to the chosen method is an error.",
                  epilog=examples(
                      "robolearn search run --method pg --baseline none --alpha 0.1 --out runs/nb",
                      "robolearn search run --alpha 0.4 --learn-sigma --sigma-min 0.1 --out runs/ls",
                      "robolearn search run --method cma --out runs/cma",
                      "robolearn search run --out runs/nb --resume",
                      "robolearn search run --out runs/x --scheduler tcp://10.0.0.5:8786 --json"))
    r.add_argument("--method", choices=METHODS, default=None,
                   help="search method (default pg)")
    for name, (help_, defaults, typ, choices) in _hyper_help().items():
        text = f"{help_} (default: {defaults})"
        if typ is bool:
            r.add_argument(_flag(name), action=argparse.BooleanOptionalAction, default=None,
                           help=text)
        else:
            r.add_argument(_flag(name), type=typ, default=None, choices=choices,
                           metavar=None if choices else name.upper(), help=text)
    from robolearn.policy_search.config import MAX_EPISODES
    from robolearn.policy_search.executor import MAX_WORKER_TIMEOUT, MAX_WORKERS
    from robolearn.validate import SEED_MAX

    for f in run_fields():
        bound = {"count": f"; trials x iterations x samples at most {MAX_EPISODES:.0e} episodes",
                 "seed": f"; 0 .. {SEED_MAX}"}.get(f.metadata.get("check"), "")
        r.add_argument(_flag(f.name), type=type(f.default), default=None,
                       choices=f.metadata.get("choices"),
                       metavar=None if f.metadata.get("choices") else f.name.upper(),
                       help=f"{f.metadata['help']}{bound} (default {_fmt(f.default)})")
    r.add_argument("--out", required=True, type=Path, help="run directory")
    r.add_argument("--resume", action="store_true",
                   help="continue the run in --out (omitted options come from it)")
    par = r.add_mutually_exclusive_group()
    par.add_argument("--workers", type=int, default=None,
                     help=f"local worker processes, 1 .. {MAX_WORKERS} (default 1: one batched, "
                     "multi-threaded call per iteration; more pay only for very large batches)")
    par.add_argument("--scheduler", default=None, metavar="ADDRESS",
                     help="Dask scheduler address, tcp://HOST:PORT")
    r.add_argument("--worker-timeout", type=float, default=None, metavar="SECONDS",
                   help="fail (resumably) after this long without any Dask worker (default 60, "
                   f"at most {MAX_WORKER_TIMEOUT:g})")
    add_common(r)
    method_rule = Rule(text="applies to the methods named above; refused for the others")
    option_rules(r, {
        **{_flag(n): method_rule for n in _hyper_help()}, "--method": ALWAYS,
        **{_flag(f.name): ALWAYS for f in run_fields()}, "--out": ALWAYS, "--resume": ALWAYS,
        "--workers": ALWAYS, "--scheduler": ALWAYS,
        "--worker-timeout": Rule({"--scheduler": None}),
    })
    r.set_defaults(func=_run)

    pl = subparser(sub, "plot", help="learning curves of run directories",
                   epilog=examples("robolearn search plot runs/nb --out fig5.png",
                                   "robolearn search plot runs/a runs/b --out cmp.pdf --symlog"))
    pl.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR",
                    help="finished run directories (each holds summary.json, results.npz)")
    pl.add_argument("--out", required=True, type=Path,
                    help="figure file; PNG and PDF are both written (suffix .png or .pdf)")
    pl.add_argument("--symlog", action="store_true", help="symmetric-log y axis")
    pl.add_argument("--title", default=None, help="figure title (default: none)")
    add_common(pl)
    option_rules(pl, {"runs": ALWAYS, "--out": ALWAYS, "--symlog": ALWAYS, "--title": ALWAYS})
    pl.set_defaults(func=_plot)


def _given(args: argparse.Namespace) -> dict[str, object]:
    from robolearn.policy_search.config import hyper_names, run_fields

    names = ["method", *hyper_names(), *(f.name for f in run_fields())]
    return {n: getattr(args, n) for n in names if getattr(args, n, None) is not None}


def _check_applicable(given: dict[str, object], method: str) -> None:
    """Refuse an option the chosen method would silently ignore.

    A hyper-parameter whose declaration ``needs`` a switch (``sigma_min`` needs
    ``learn_sigma`` for the Gaussian methods) is refused unless the switch is given on.
    """
    from dataclasses import fields

    from robolearn.policy_search.config import METHOD_CONFIGS, method_config

    method_config(method, **{k: v for k, v in given.items()
                             if k not in ("method",) and k in _hyper_help()})
    for f in fields(METHOD_CONFIGS[method]):
        switch = f.metadata.get("needs")
        if switch and f.name in given and not given.get(switch):
            raise ParameterError(f.name.replace("_", "-"),
                                 f"applies only with {_flag(switch)} (method {method})")


def _run(args: argparse.Namespace) -> int:
    from robolearn.policy_search.config import RunConfig
    from robolearn.policy_search.executor import MAX_WORKER_TIMEOUT, MAX_WORKERS, check_scheduler_address
    from robolearn.policy_search.rundir import RunDir
    from robolearn.policy_search.runner import run_experiment

    output_dir(args.out, "--out")  # before any work: refuse a file, '.', a path under a file
    given = _given(args)
    if args.workers is not None:
        validate.positive_int("--workers", args.workers, maximum=MAX_WORKERS)
    if args.scheduler is not None:
        check_scheduler_address(args.scheduler)
    timeout = 60.0 if args.worker_timeout is None else args.worker_timeout
    # an infinite wait hangs on lost workers
    validate.positive("--worker-timeout", timeout, maximum=MAX_WORKER_TIMEOUT)
    if args.resume:
        base = RunDir(args.out).stored_config()
        for k, v in given.items():
            if getattr(base, k) != v:
                raise ParameterError(
                    k.replace("_", "-"),
                    f"{v} differs from the run being resumed ({getattr(base, k)})")
        cfg = base
    else:
        method = str(given.get("method", "pg"))
        _check_applicable(given, method)
        cfg = RunConfig(**given)
    RunDir(args.out).check_writable("--out")
    summary = run_experiment(cfg, args.out, resume=args.resume, workers=args.workers or 1,
                             scheduler=args.scheduler, worker_timeout=timeout)
    keys = ("final_mean_return", "final_ci95", "final_mean_return_finite", "final_ci95_finite",
            "finite_trials", "diverged", "wall_seconds", "episodes")
    if args.json:
        out = {k: summary[k] for k in keys} | {
            "method": cfg.method, "run_dir": str(args.out),
            "diverged_trials": summary["diverged_trials"],
            "best_theta": summary["best_theta"], "best_theta_return": summary["best_theta_return"],
        }
        print(dumps(out))
    else:
        print(summary_line(summary, str(args.out)))
    return 0


def summary_line(summary: dict, out: str) -> str:
    """The one-line report of a finished run: finite trials' statistics and divergences."""
    lo, hi = summary["final_ci95_finite"]
    n, nf = summary["config"]["trials"], summary["finite_trials"]
    over = f"over {n} trials" if nf == n else f"over the {nf} finite of {n} trials"
    stats = (f"final mean return {summary['final_mean_return_finite']:.6g} "
             f"(95% CI {lo:.6g} .. {hi:.6g}) {over}" if nf else
             f"no trial finished with a finite return ({n} trials)")
    return (f"{summary['method']}: {stats}; diverged: {summary['diverged_trials']}/{n}; "
            f"{summary['episodes']} episodes in {summary['wall_seconds']:.1f} s -> {out}")


def _check_figure_out(out: Path) -> None:
    """Refuse a figure path that cannot be written, before any run is loaded."""
    if str(out) in ("", ".") or out.name in ("", ".", ".."):
        raise ParameterError("out", f"{str(out)!r} is not a figure file name")
    if out.suffix.lower() not in (".png", ".pdf"):
        raise ParameterError("out", f"{out}: the suffix must be .png or .pdf (both are written)")
    for p in (out.with_suffix(".png"), out.with_suffix(".pdf")):
        if p.is_dir():
            raise ParameterError("out", f"{p} is a directory")
        output_file(p, "--out")  # under a file, unwritable, a symbolic-link loop


def _plot(args: argparse.Namespace) -> int:
    from robolearn.policy_search.plots import plot_runs

    _check_figure_out(args.out)

    paths = plot_runs(args.runs, args.out, symlog=args.symlog, title=args.title)
    if args.json:
        print(dumps({"files": [str(p) for p in paths]}))
    else:
        sys.stdout.write("wrote " + ", ".join(str(p) for p in paths) + "\n")
    return 0
