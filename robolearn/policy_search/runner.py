"""Experiment runner: trials x iterations x episodes, batched, resumable and distributable.

A run is described by a frozen :class:`~robolearn.policy_search.config.RunConfig`.
This module orchestrates runs; one trial's state and stepping live in
:mod:`~robolearn.policy_search.trial`, a run's statistics in
:mod:`~robolearn.policy_search.summary` and its files in
:mod:`~robolearn.policy_search.rundir`.

Batching
--------
Trials advance in lockstep, one iteration at a time. :func:`run_many` steps several
configurations together: every round, all live trials of all configurations that
share an objective ask for their episodes, and those are evaluated in *one* batched
call (:func:`~robolearn.policy_search.trial.step_group`; the course figure set: 6
configurations x 10 trials x 25 episodes = 1500 episodes per call); then each trial is
told its own rows. The objective's reward of a row depends only on that row
(:class:`~robolearn.policy_search.objectives.Objective`), so the numbers are bitwise
those of evaluating each trial on its own. A local pool (``workers=N``) or a Dask
cluster (``scheduler=ADDRESS``) splits the round's trials into one group per worker,
for what does not fit one call; the client process owns the run directories
(:mod:`~robolearn.policy_search.rundir`) and writes after every iteration, so workers
need no shared disk.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robolearn import validate
from robolearn.errors import ArgumentTypeError, ParameterError
from robolearn.policy_search.config import RunConfig
from robolearn.policy_search.executor import Executor, check_scheduler_address
from robolearn.policy_search.objectives import as_objective, from_spec
from robolearn.policy_search.rundir import RunDir
from robolearn.policy_search.summary import summarise
from robolearn.policy_search.trial import Trial, make_trials, step_group, step_payload
from robolearn.progress import bar

__all__ = ["run_experiment", "run_many"]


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
    validate.instance("config", config, RunConfig)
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
            state = folder.load_checkpoint(cfg, make_trials(cfg, dim), step_group)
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
        Seconds between checkpoints (iteration logs, then ``manifest.json``, which
        commits them); also at the last iteration, and after every iteration when a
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
    if isinstance(configs, str | bytes | RunConfig) or not isinstance(configs, Sequence):
        raise ArgumentTypeError("configs", f"must be a sequence of RunConfig, got {type(configs).__name__}")
    if not configs:
        raise ParameterError("configs", "need at least one configuration")
    if out_dirs is not None and (isinstance(out_dirs, str | bytes | os.PathLike)
                                 or not isinstance(out_dirs, Sequence)):
        raise ArgumentTypeError("out_dirs", f"must be a sequence of paths (or None), got "
                                f"{type(out_dirs).__name__}")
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
            summary, arrays = summarise(run.config, run.history, run.trials or [], run.objective,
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
            trials = [t for r in members for t in r.trials or ()]
            if executor is None or executor.kind == "serial":
                trials, records = step_group(trials, members[0].objective)
            else:
                k = max(1, min(len(trials), executor.slots))
                parts = [list(a) for a in np.array_split(np.arange(len(trials)), k)]
                payloads = [pickle.dumps(([trials[i] for i in g], members[0].payload))
                            for g in parts]
                results = [pickle.loads(b) for b in executor.map(step_payload, payloads)]
                trials = [t for res in results for t in res[0]]
                records = [rec for res in results for rec in res[1]]
            pos = 0
            for r in members:
                n = len(r.trials or ())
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
    assert run.folder is not None  # called for runs with a folder only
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
