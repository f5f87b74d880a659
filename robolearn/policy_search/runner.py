"""Experiment runner: trials x iterations x episodes, batched, resumable and distributable.

A run is described by a frozen :class:`~robolearn.policy_search.config.RunConfig`.
Each trial gets its own search method whose generator is seeded from
``numpy.random.SeedSequence(seed).spawn(trials)``, so a trial's numbers depend only on
the run seed and its index.

Batching
--------
Trials advance in lockstep, one iteration at a time. :func:`run_many` steps several
configurations together: every round, all live trials of all configurations that
share an objective ask for their episodes, and those are evaluated in *one* batched
call (the course figure set: 6 configurations x 10 trials x 25 episodes = 1500
episodes per call); then each trial is told its own rows. The objective's reward of a
row depends only on that row (:class:`~robolearn.policy_search.objectives.Objective`),
so the numbers are bitwise those of evaluating each trial on its own. A local pool
(``workers=N``) or a Dask cluster (``scheduler=ADDRESS``) splits the round's trials
into one group per worker, for what does not fit one call; the client process owns the
run directories (:mod:`~robolearn.policy_search.rundir`) and writes after every
iteration, so workers need no shared disk.

Divergence
----------
A trial is flagged ``diverged`` when an episode return or the distribution becomes
non-finite, when the objective reports a diverged simulation, or when an iteration's
mean return falls below ``R_0 - divergence_factor * max(|R_0|, 1)`` (R_0 the first
iteration's mean return; the no-baseline course run falls from -2e5 to -1e65). A
non-finite trial is frozen: its later iterations record NaN and it is not evaluated
again. Nothing in here raises on overflow.

Confidence interval
-------------------
Per iteration, each trial contributes its average return over the episodes; the
curve is the mean over trials and the 95% interval is the Student-t interval
``mean +- t_{0.975, n-1} s / sqrt(n)`` (s the sample standard deviation over the n
trials, n = 10 by default). The summary also gives the statistics of the finite
trials alone, with the number of diverged ones.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pickle
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.policy_search.config import RunConfig
from robolearn.policy_search.executor import Executor, check_scheduler_address
from robolearn.policy_search.objectives import as_objective, from_spec
from robolearn.policy_search.optimizers import SearchMethod, make_method
from robolearn.policy_search.rundir import (
    CHECKPOINT,
    CONFIG,
    LOG_DIR,
    RESULTS,
    SUMMARY,
    RunDir,
    load_run,
)
from robolearn.progress import bar

__all__ = ["CHECKPOINT", "CONFIG", "LOG_DIR", "RESULTS", "SUMMARY", "RunConfig", "Trial",
           "confidence_interval", "load_run", "make_trials", "run_experiment", "run_many",
           "step_group", "summarise", "trial_seeds"]


@dataclass
class Trial:
    """The state of one trial between iterations (picklable)."""

    index: int
    method: SearchMethod
    divergence_factor: float
    iteration: int = 0
    diverged: bool = False
    nonfinite_at: int | None = None
    first_mean: float | None = None


def trial_seeds(seed: int, trials: int) -> list[np.random.SeedSequence]:
    """Independent per-trial seed sequences: ``SeedSequence(seed).spawn(trials)``."""
    return np.random.SeedSequence(int(seed)).spawn(int(trials))


def make_trials(cfg: RunConfig, dim: int) -> list[Trial]:
    hyper = cfg.hyper.to_dict()
    return [Trial(i, make_method(cfg.method, dim=dim, samples=cfg.samples, mu0=cfg.mu0,
                                 sigma0=cfg.sigma0, seed=np.random.default_rng(ss), **hyper),
                  float(cfg.divergence_factor))
            for i, ss in enumerate(trial_seeds(cfg.seed, cfg.trials))]


def step_group(trials: list[Trial], objective: Any) -> tuple[list[Trial], list[dict[str, Any]]]:
    """Advance every trial by one iteration, all episodes in one batched evaluation.

    The trials may belong to different configurations (each carries its own
    iteration count and divergence factor). Returns the (mutated) trials and one
    record per trial. ``objective`` is an objective or a spec (rebuilt and cached in
    this process).
    """
    if isinstance(objective, dict):
        objective = from_spec(objective)
    asked: list[np.ndarray | None] = []
    for t in trials:
        th = None
        if t.nonfinite_at is None:  # frozen trials are not evaluated again
            th = t.method.ask()
            if not np.isfinite(th).all():
                t.diverged, t.nonfinite_at = True, t.iteration
                th = None
        asked.append(th)
    live = [a for a in asked if a is not None]
    if live:
        rewards, bad = objective.evaluate(np.vstack(live))
        rewards = np.asarray(rewards, float)
        bad = np.asarray(bad, bool) | ~np.isfinite(rewards)
    records = []
    pos = 0
    with np.errstate(all="ignore"):  # once for all trials (a context per trial costs)
        for t, th in zip(trials, asked, strict=True):
            it = t.iteration
            t.iteration += 1
            mu, sigma = t.method.mean.copy(), t.method.sigma.copy()
            n = t.method.samples
            if th is None:
                records.append({"mean_return": math.nan, "returns": np.full(n, np.nan),
                                "mu": mu, "sigma": sigma, "diverged": True})
                continue
            r, b = rewards[pos:pos + n], bad[pos:pos + n]
            pos += n
            mean = float(r.mean())
            if b.any():
                t.diverged, t.nonfinite_at = True, it
                mean = math.nan
                returns = np.where(b, np.nan, r)
            else:
                if t.first_mean is None:
                    t.first_mean = mean
                floor = t.first_mean - t.divergence_factor * max(abs(t.first_mean), 1.0)
                if mean < floor:
                    t.diverged = True
                t.method.tell(th, r)
                if not (np.isfinite(t.method.mean).all() and np.isfinite(t.method.sigma).all()):
                    t.diverged, t.nonfinite_at = True, it + 1
                returns = r.copy()
            records.append({"mean_return": mean, "returns": returns, "mu": mu,
                            "sigma": sigma, "diverged": bool(t.diverged)})
    return trials, records


def _step_task(payload: bytes) -> bytes:
    """Worker entry point (process pool / Dask): pickled in, pickled out."""
    trials, objective = pickle.loads(payload)
    return pickle.dumps(step_group(trials, objective))


def confidence_interval(values: np.ndarray, level: float = 0.95) -> tuple[Any, Any, Any]:
    """Mean over trials and the Student-t ``level`` interval (lo, hi) along axis 0.

    Works on arrays (trials, ...) and returns arrays; non-finite trials make the
    result non-finite (divergence is reported, not averaged away).
    """
    # scipy.special.stdtrit is what scipy.stats.t.ppf evaluates (same numbers), without
    # the seconds that importing scipy.stats costs every process
    from scipy.special import stdtrit

    values = np.asarray(values, float)
    n = values.shape[0]
    with np.errstate(all="ignore"):
        mean = np.mean(values, axis=0)
        if n < 2:
            half = np.full_like(mean, np.nan)
        else:
            half = stdtrit(n - 1, 0.5 + level / 2) * np.std(values, axis=0, ddof=1) / np.sqrt(n)
    return mean, mean - half, mean + half


@dataclass
class _Run:
    """One configuration while it runs."""

    config: RunConfig
    objective: Any
    payload: Any  # what a worker rebuilds the objective from (spec, or the object)
    folder: RunDir | None
    trials: list[Trial] | None = None
    history: list[list[dict[str, Any]]] = dataclasses.field(default_factory=list)
    start: int = 0
    elapsed: float = 0.0
    started: float = 0.0
    saved: int = 0  # iterations whose logs are on disk
    flushed: float = 0.0  # perf_counter of the last checkpoint


def _resolve(config: RunConfig, objective: Any) -> tuple[RunConfig, Any, Any]:
    """The configuration with its objective spec filled in once, the objective, its payload."""
    if not isinstance(config, RunConfig):
        raise ParameterError("config", f"must be a RunConfig, got {type(config).__name__}")
    if objective is None:
        spec = config.objective or {"kind": "throw", "profile": config.profile}
        obj = from_spec(spec)
    else:
        obj = as_objective(objective, config.profile)
        spec = obj.spec()
    if config.objective != spec:
        config = dataclasses.replace(config, objective=spec)
    payload = spec if spec["kind"] in ("throw", "quadratic") else obj
    return config, obj, payload


def _open(run: _Run, resume: bool) -> None:
    """Lock the folder and load the checkpoint (resume) or write the configuration."""
    cfg, folder = run.config, run.folder
    dim = int(getattr(run.objective, "dim", 10))
    if folder is not None:
        folder.acquire()
        if resume and folder.holds_run():
            stored = folder.stored_config()
            if stored.to_dict() != cfg.to_dict():
                diff = [k for k, v in cfg.to_dict().items() if stored.to_dict().get(k) != v]
                raise ParameterError("resume", f"{folder.path}: configuration differs from the "
                                     f"stored run in {', '.join(diff)}")
            state = folder.load_checkpoint(cfg)
            if state is not None:
                run.start, run.trials, run.elapsed = (state["iteration"], state["trials"],
                                                      state["elapsed"])
                run.history = folder.load_iterations(run.start, cfg.trials)
        elif folder.holds_run():
            raise ParameterError(
                "out", f"{folder.path} already holds a run; pass --resume to continue it or "
                "choose another directory")
        else:
            folder.write_config(cfg)
    if run.trials is None:
        run.trials = make_trials(cfg, dim)


def run_many(
    configs: Sequence[RunConfig],
    out_dirs: Sequence[str | os.PathLike | None] | None = None,
    *,
    objective: Any = None,
    resume: bool = False,
    workers: int = 1,
    scheduler: str | None = None,
    worker_timeout: float = 60.0,
    checkpoint_every: float = 2.0,
    callback: Callable[[int, int, list[dict[str, Any]]], None] | None = None,
    desc: str | None = None,
) -> list[dict[str, Any]]:
    """Run several configurations in lockstep, batching all their episodes per round.

    Parameters
    ----------
    configs : sequence of RunConfig
    out_dirs : sequence of path or None, optional
        One run directory per configuration (None: in memory). See :func:`run_experiment`.
    objective : optional
        One objective for every configuration (default: each configuration's spec, or
        the throwing task of its profile). Configurations with equal specs share one
        batched call per round.
    resume, workers, scheduler : see :func:`run_experiment`.
    worker_timeout : float
        Dask: seconds without any worker before the run fails (resumable).
    checkpoint_every : float
        Seconds between checkpoints (iteration logs and ``checkpoint.pkl``, written
        together); also at the last iteration, and after every iteration when a
        ``callback`` is given. A killed run resumes from its last checkpoint to the
        same numbers; 0 checkpoints every iteration.
    callback : callable, optional
        ``callback(config_index, iteration, records)`` after each finished (and
        checkpointed) iteration, 1-based; an exception raised there interrupts the run.

    Returns
    -------
    list of dict
        One summary per configuration (:func:`summarise`).
    """
    validate.positive_int("workers", workers)
    if scheduler is not None:
        check_scheduler_address(scheduler)
    validate.non_negative("checkpoint_every", checkpoint_every)
    validate.positive("worker_timeout", worker_timeout)  # an infinite wait hangs on lost workers
    if not configs:
        raise ParameterError("configs", "need at least one configuration")
    out_dirs = list(out_dirs) if out_dirs is not None else [None] * len(configs)
    if len(out_dirs) != len(configs):
        raise ParameterError("out_dirs", f"{len(out_dirs)} folders for {len(configs)} configs")
    runs = []
    for cfg, d in zip(configs, out_dirs, strict=True):
        cfg, obj, payload = _resolve(cfg, objective)
        folder = RunDir(d) if d is not None else None
        if folder is not None:
            folder.check_writable()
        runs.append(_Run(cfg, obj, payload, folder))
    paths = [str(Path(r.folder.path).resolve()) for r in runs if r.folder is not None]
    if len(set(paths)) != len(paths):
        raise ParameterError("out_dirs", "two configurations share one run directory")
    executor = None
    out = []
    try:
        # connect (Dask) before the first write: a bad address leaves nothing behind
        executor = Executor(int(workers), scheduler, worker_timeout=worker_timeout)
        for run in runs:
            _open(run, resume)
        _loop(runs, executor, callback, desc, float(checkpoint_every))
        for run in runs:
            summary, arrays = summarise(run.config, run.history, run.trials, run.objective,
                                        run.elapsed)
            if run.folder is not None:
                run.folder.write_results(summary, arrays)
            else:
                summary["arrays"] = arrays
            out.append(summary)
    finally:
        if executor is not None:
            executor.close()
        for run in runs:
            if run.folder is not None:
                run.folder.release()
    return out


def _loop(runs: list[_Run], executor: Executor | None, callback, desc,
          checkpoint_every: float) -> None:
    rounds = max((r.config.iterations - r.start for r in runs), default=0)
    if rounds <= 0:
        return
    label = desc or ("search " + "+".join(sorted({r.config.method for r in runs})))
    pbar = bar(rounds, label)
    t0 = time.perf_counter()
    for run in runs:
        run.started = run.elapsed
        run.saved, run.flushed = len(run.history), time.perf_counter()
    for _ in range(rounds):
        active = [r for r in runs if r.start + _it_done(r) < r.config.iterations]
        # one batched call per shared objective (equal specs share; objects by identity)
        groups: dict[Any, list[_Run]] = {}
        for r in active:
            key = (repr(r.payload) if isinstance(r.payload, dict) else id(r.payload))
            groups.setdefault(key, []).append(r)
        for members in groups.values():
            trials = [t for r in members for t in r.trials]
            if executor is None or executor.kind == "serial":
                trials, records = step_group(trials, members[0].objective)
            else:
                k = max(1, min(len(trials), executor.slots))
                parts = [list(a) for a in np.array_split(np.arange(len(trials)), k)]
                payloads = [pickle.dumps(([trials[i] for i in g], members[0].payload))
                            for g in parts]
                results = [pickle.loads(b) for b in executor.map(_step_task, payloads)]
                trials = [t for res in results for t in res[0]]
                records = [rec for res in results for rec in res[1]]
            pos = 0
            for r in members:
                n = len(r.trials)
                r.trials, recs = trials[pos:pos + n], records[pos:pos + n]
                pos += n
                it = r.start + _it_done(r)
                r.history.append(recs)
                r.elapsed = r.started + time.perf_counter() - t0
                last = it + 1 == r.config.iterations
                due = time.perf_counter() - r.flushed >= checkpoint_every
                if r.folder is not None and (callback is not None or last or due):
                    _flush(r)
                if callback is not None:
                    callback(runs.index(r), it + 1, recs)
        pbar.update(1)
    pbar.close()


def _flush(run: _Run) -> None:
    """Write the iteration logs not yet on disk, then the checkpoint of the current state."""
    done = len(run.history)
    for it in range(run.saved, done):
        run.folder.write_iteration(it, run.history[it])
    run.folder.save_checkpoint(run.config, {"iteration": done, "trials": run.trials,
                                            "elapsed": run.elapsed})
    run.saved = done
    run.flushed = time.perf_counter()


def _it_done(run: _Run) -> int:
    """Iterations finished in this session (the history also holds the loaded ones)."""
    return len(run.history) - run.start


def run_experiment(
    config: RunConfig,
    out_dir: str | os.PathLike | None = None,
    *,
    objective: Any = None,
    resume: bool = False,
    workers: int = 1,
    scheduler: str | None = None,
    worker_timeout: float = 60.0,
    checkpoint_every: float = 2.0,
    callback: Callable[[int, list[dict[str, Any]]], None] | None = None,
    desc: str | None = None,
) -> dict[str, Any]:
    """Run (or resume) one experiment.

    Parameters
    ----------
    config : RunConfig
        Not modified (frozen); the summary's ``config`` holds the objective spec.
    out_dir : path, optional
        Run directory (see :mod:`~robolearn.policy_search.rundir`); None runs in memory.
    objective : optional
        An objective (:class:`~robolearn.policy_search.objectives.Objective`), a
        spec dict, or a callable with a ``dim``; default: the throwing task of
        ``config.profile`` (or ``config.objective``).
    resume : bool
        Continue the run stored in ``out_dir`` (its configuration must match);
        without it an existing run directory is an error.
    workers : int
        Local worker processes (1: in this process, one batched call per iteration).
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``); overrides ``workers``.
    worker_timeout : float
        Dask: seconds without any worker before the run fails (resumable).
    checkpoint_every : float
        Seconds between checkpoints (see :func:`run_many`).
    callback : callable, optional
        ``callback(iteration, records)`` after each finished (and checkpointed)
        iteration, 1-based; an exception raised there interrupts the run.

    Returns
    -------
    dict
        See :func:`summarise`; the arrays are in ``summary["arrays"]`` when run in
        memory, and in ``results.npz`` otherwise.
    """
    cb = None if callback is None else (lambda _i, it, recs: callback(it, recs))
    return run_many([config], [out_dir], objective=objective, resume=resume, workers=workers,
                    scheduler=scheduler, worker_timeout=worker_timeout,
                    checkpoint_every=checkpoint_every, callback=cb,
                    desc=desc)[0]


def _finite_stats(final: np.ndarray) -> tuple[float, list[float], int]:
    ok = np.isfinite(final)
    if not ok.any():
        return math.nan, [math.nan, math.nan], 0
    m, lo, hi = confidence_interval(final[ok])
    return float(m), [float(lo), float(hi)], int(ok.sum())


def summarise(
    config: RunConfig,
    history: list[list[dict[str, Any]]],
    trials: list[Trial],
    objective: Any,
    elapsed: float,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Summary dict and arrays (trials x iterations [x episodes | x D]) of a run."""
    n_it, n_tr = len(history), config.trials
    returns = np.array([[rec[t]["returns"] for rec in history] for t in range(n_tr)])
    mean_returns = np.array([[rec[t]["mean_return"] for rec in history] for t in range(n_tr)])
    mus = np.array([[rec[t]["mu"] for rec in history] for t in range(n_tr)])
    sigmas = np.array([[rec[t]["sigma"] for rec in history] for t in range(n_tr)])
    final_mu = np.array([t.method.mean for t in trials])
    final_sigma = np.array([t.method.sigma for t in trials])
    diverged = np.array([t.diverged for t in trials])
    finite_mu = np.all(np.isfinite(final_mu), axis=1)
    mu_return = np.full(n_tr, np.nan)
    if finite_mu.any():
        r, b = objective.evaluate(final_mu[finite_mu])
        mu_return[finite_mu] = np.where(b, np.nan, r)
    curve, lo, hi = confidence_interval(mean_returns)
    best = int(np.nanargmax(mu_return)) if np.isfinite(mu_return).any() else 0
    final = float(curve[-1]) if n_it else math.nan
    last = mean_returns[:, -1] if n_it else np.full(n_tr, np.nan)
    f_mean, f_ci, f_n = _finite_stats(last)
    summary = {
        "method": config.method,
        "config": config.to_dict(),
        "final_mean_return": final,
        "final_ci95": [float(lo[-1]), float(hi[-1])] if n_it else [math.nan, math.nan],
        "final_mean_return_finite": f_mean,
        "final_ci95_finite": f_ci,
        "finite_trials": f_n,
        "diverged": bool(diverged.any()),
        "diverged_trials": int(diverged.sum()),
        "nonfinite_at": [t.nonfinite_at for t in trials],
        "wall_seconds": float(elapsed),
        "episodes": int(n_tr * n_it * config.samples),
        "iterations_done": n_it,
        "curve_mean": curve,
        "curve_ci95_low": lo,
        "curve_ci95_high": hi,
        "final_mean_return_per_trial": last,
        "final_mu_return_per_trial": mu_return,
        "best_trial": best,
        "best_theta": final_mu[best],
        "best_theta_return": float(mu_return[best]),
        "ci_method": "Student-t 95% interval over trials of the per-trial average return",
    }
    arrays = {"returns": returns, "mean_returns": mean_returns, "mu": mus, "sigma": sigmas,
              "final_mu": final_mu, "final_sigma": final_sigma, "diverged": diverged}
    return summary, arrays
