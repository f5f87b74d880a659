"""Experiment runner: trials x iterations x episodes, resumable and distributable.

A run is described by a :class:`RunConfig`. Each trial gets its own search method
whose generator is seeded from ``numpy.random.SeedSequence(seed).spawn(trials)``, so a
trial's numbers depend only on the run seed and its index - not on how trials are
spread over processes. Trials are stepped in lockstep, one iteration at a time, by
"groups": every group evaluates the episodes of all its live trials in one batched
call to the objective. Serial runs use one group, a local pool (``workers=N``) or a
Dask cluster (``scheduler=ADDRESS``) one group per worker; the client process owns the
run directory and writes after every iteration, so workers need no shared disk.

Run directory
-------------
``config.json``
    the configuration (hyper-parameters, objective spec, seeds).
``log/iter_0001.json`` ...
    per iteration and trial: mean return, per-episode returns, mu and sigma of the
    distribution that generated the episodes, divergence flags.
``checkpoint.pkl``
    pickled state of every trial (method, generator) after the last finished
    iteration; ``resume=True`` continues from it to exactly the numbers of an
    uninterrupted run.
``results.npz``, ``summary.json``
    the arrays and the summary when the run finishes.

Every file is written atomically (temporary file + rename).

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
trials, n = 10 by default).
"""

from __future__ import annotations

import json
import math
import os
import pickle
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field, fields
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from robolearn import __version__
from robolearn.errors import ParameterError, RobolearnError
from robolearn.io import atomic_write_bytes, from_json_number, write_json
from robolearn.policy_search.estimators import BASELINES
from robolearn.policy_search.objectives import PROFILES, as_objective, from_spec
from robolearn.policy_search.optimizers import METHODS, SearchMethod, make_method
from robolearn.progress import bar

CHECKPOINT = "checkpoint.pkl"
CONFIG = "config.json"
SUMMARY = "summary.json"
RESULTS = "results.npz"
LOG_DIR = "log"


@dataclass
class RunConfig:
    """Hyper-parameters of one experiment (defaults: the course's)."""

    method: str = "pg"
    baseline: str = "mean"
    alpha: float = 0.1
    learn_sigma: bool = False
    sigma_min: float = 0.1
    alpha_sigma: float = 0.1
    epsilon: float = 2.0
    temperature: float = 7.0
    leave_one_out: bool = False
    trials: int = 10
    iterations: int = 100
    samples: int = 25
    mu0: float = 0.0
    sigma0: float = 10.0
    profile: str = "course"
    seed: int = 0
    divergence_factor: float = 1e3
    objective: dict[str, Any] | None = field(default=None)

    def validate(self) -> RunConfig:
        """Check every hyper-parameter; raise :class:`ParameterError` naming it."""
        if self.method not in METHODS:
            raise ParameterError("method", f"unknown method {self.method!r}; choose one of "
                                 f"{', '.join(METHODS)}")
        if self.baseline not in BASELINES:
            raise ParameterError("baseline", f"unknown baseline {self.baseline!r}; choose one "
                                 f"of {', '.join(BASELINES)}")
        if self.profile not in PROFILES:
            raise ParameterError("profile", f"unknown profile {self.profile!r}; choose one of "
                                 f"{', '.join(PROFILES)}")
        for name in ("alpha", "alpha_sigma", "epsilon", "temperature", "sigma0",
                     "divergence_factor"):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v <= 0:
                raise ParameterError(name, f"must be a finite number > 0, got {v:g}")
        if not math.isfinite(float(self.sigma_min)) or self.sigma_min < 0:
            raise ParameterError("sigma_min", f"must be >= 0, got {self.sigma_min:g}")
        if not math.isfinite(float(self.mu0)):
            raise ParameterError("mu0", "must be finite")
        for name in ("trials", "iterations", "samples"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or int(v) < 1:
                raise ParameterError(name, f"must be an integer >= 1, got {v}")
        needs_two = (self.method in ("pg", "natural") and self.baseline != "none") or (
            self.method in ("em", "cma"))
        if needs_two and self.samples < 2:
            what = f"a {self.baseline} baseline" if self.method in ("pg", "natural") else (
                f"method {self.method}")
            raise ParameterError("samples", f"{what} needs at least 2 episodes, got {self.samples}")
        if isinstance(self.seed, bool) or int(self.seed) != self.seed or self.seed < 0:
            raise ParameterError("seed", f"must be an integer >= 0, got {self.seed}")
        return self

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunConfig:
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in known})

    @property
    def episodes(self) -> int:
        return self.trials * self.iterations * self.samples


@dataclass
class Trial:
    """The state of one trial between iterations (picklable)."""

    index: int
    method: SearchMethod
    diverged: bool = False
    nonfinite_at: int | None = None
    first_mean: float | None = None


def trial_seeds(seed: int, trials: int) -> list[np.random.SeedSequence]:
    """Independent per-trial seed sequences: ``SeedSequence(seed).spawn(trials)``."""
    return np.random.SeedSequence(int(seed)).spawn(int(trials))


def make_trials(cfg: RunConfig, dim: int) -> list[Trial]:
    out = []
    for i, ss in enumerate(trial_seeds(cfg.seed, cfg.trials)):
        method = make_method(
            cfg.method, dim=dim, samples=cfg.samples, mu0=cfg.mu0, sigma0=cfg.sigma0,
            alpha=cfg.alpha, baseline=cfg.baseline, learn_sigma=cfg.learn_sigma,
            sigma_min=cfg.sigma_min, alpha_sigma=cfg.alpha_sigma, epsilon=cfg.epsilon,
            temperature=cfg.temperature, leave_one_out=cfg.leave_one_out,
            seed=np.random.default_rng(ss),
        )
        out.append(Trial(i, method))
    return out


def step_group(
    trials: list[Trial], objective: Any, iteration: int, divergence_factor: float
) -> tuple[list[Trial], list[dict[str, Any]]]:
    """Advance every trial of a group by one iteration (one batched evaluation).

    Returns the (mutated) trials and one record per trial. ``objective`` is an
    objective object or a spec (rebuilt and cached in this process).
    """
    if isinstance(objective, dict):
        objective = from_spec(objective)
    asked: list[np.ndarray | None] = []
    for t in trials:
        th = None
        if t.nonfinite_at is None:  # frozen trials are not evaluated again
            th = t.method.ask()
            if not np.all(np.isfinite(th)):
                t.diverged, t.nonfinite_at = True, iteration
                th = None
        asked.append(th)
    live = [a for a in asked if a is not None]
    if live:
        rewards, bad = objective.evaluate(np.vstack(live))
        rewards = np.asarray(rewards, float)
        bad = np.asarray(bad, bool) | ~np.isfinite(rewards)
    records = []
    pos = 0
    for t, th in zip(trials, asked, strict=True):
        mu, sigma = t.method.mean.copy(), t.method.sigma.copy()
        n = t.method.samples
        if th is None:
            records.append({"mean_return": math.nan, "returns": np.full(n, np.nan),
                            "mu": mu, "sigma": sigma, "diverged": True})
            continue
        r, b = rewards[pos:pos + n], bad[pos:pos + n]
        pos += n
        with np.errstate(all="ignore"):
            mean = float(np.mean(r))
        if b.any():
            t.diverged, t.nonfinite_at = True, iteration
            mean = math.nan
        else:
            if t.first_mean is None:
                t.first_mean = mean
            floor = t.first_mean - divergence_factor * max(abs(t.first_mean), 1.0)
            if mean < floor:
                t.diverged = True
            t.method.tell(th, r)
            if not (np.all(np.isfinite(t.method.mean)) and np.all(np.isfinite(t.method.sigma))):
                t.diverged, t.nonfinite_at = True, iteration + 1
        records.append({"mean_return": mean, "returns": np.where(b, np.nan, r), "mu": mu,
                        "sigma": sigma, "diverged": bool(t.diverged)})
    return trials, records


def _step_task(payload: bytes) -> bytes:
    """Worker entry point (process pool / Dask): pickled in, pickled out."""
    trials, objective, iteration, factor = pickle.loads(payload)
    return pickle.dumps(step_group(trials, objective, iteration, factor))


def confidence_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """Mean over trials and the Student-t ``level`` interval (lo, hi) along axis 0.

    Works on arrays (trials, ...) and returns arrays; non-finite trials make the
    result non-finite (divergence is reported, not averaged away).
    """
    from scipy import stats

    values = np.asarray(values, float)
    n = values.shape[0]
    with np.errstate(all="ignore"):
        mean = np.mean(values, axis=0)
        if n < 2:
            half = np.full_like(mean, np.nan)
        else:
            half = stats.t.ppf(0.5 + level / 2, n - 1) * np.std(values, axis=0, ddof=1) / np.sqrt(n)
    return mean, mean - half, mean + half


def _write_iteration(run_dir: Path, it: int, records: list[dict[str, Any]]) -> None:
    write_json(run_dir / LOG_DIR / f"iter_{it + 1:04d}.json", {
        "iteration": it + 1,
        "trials": [dict(r, trial=i) for i, r in enumerate(records)],
    })


def _load_iterations(run_dir: Path, upto: int, trials: int) -> list[list[dict[str, Any]]]:
    out = []
    for it in range(upto):
        path = run_dir / LOG_DIR / f"iter_{it + 1:04d}.json"
        data = json.loads(path.read_text())
        recs = []
        for r in data["trials"][:trials]:
            recs.append({
                "mean_return": _num(r["mean_return"]),
                "returns": np.array([_num(v) for v in r["returns"]]),
                "mu": np.array([_num(v) for v in r["mu"]]),
                "sigma": np.array([_num(v) for v in r["sigma"]]),
                "diverged": bool(r["diverged"]),
            })
        out.append(recs)
    return out


def _num(v: Any) -> float:
    return from_json_number(v)  # JSON holds non-finite values as null


class _Executor:
    """Serial, local process pool, or Dask client: ``map(payloads) -> results``."""

    def __init__(self, workers: int, scheduler: str | None) -> None:
        self.kind = "serial"
        self.pool = None
        self.client = None
        self.slots = 1
        if scheduler:
            try:
                from distributed import Client
            except ImportError as exc:  # pragma: no cover
                raise RobolearnError(f"--scheduler needs dask.distributed: {exc}") from exc
            try:
                self.client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise ParameterError("scheduler", f"cannot connect to {scheduler}: {exc}") from exc
            self.kind = "dask"
            nthreads = self.client.nthreads()
            self.slots = max(1, sum(nthreads.values()))
        elif workers > 1:
            self.kind = "pool"
            self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"))
            self.slots = workers

    def map(self, func: Callable[[bytes], bytes], payloads: list[bytes]) -> list[bytes]:
        if self.pool is not None:
            return list(self.pool.map(func, payloads))
        if self.client is not None:
            futures = [self.client.submit(func, p, pure=False) for p in payloads]
            return self.client.gather(futures)
        return [func(p) for p in payloads]  # pragma: no cover - serial path steps directly

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()
        if self.client is not None:
            self.client.close()


def _groups(n: int, slots: int) -> list[list[int]]:
    k = max(1, min(n, slots))
    return [list(a) for a in np.array_split(np.arange(n), k)]


def run_experiment(
    config: RunConfig,
    out_dir: str | os.PathLike | None = None,
    *,
    objective: Any = None,
    resume: bool = False,
    workers: int = 1,
    scheduler: str | None = None,
    callback: Callable[[int, list[dict[str, Any]]], None] | None = None,
    desc: str | None = None,
) -> dict[str, Any]:
    """Run (or resume) an experiment; return its summary (also ``summary.json``).

    Parameters
    ----------
    config : RunConfig
        Hyper-parameters; validated here.
    out_dir : path, optional
        Run directory. ``None`` keeps everything in memory (no checkpoints).
    objective : optional
        ``None`` for the throwing task of ``config.profile``, an objective object
        (``evaluate(thetas) -> (returns, diverged)`` and ``spec()``, e.g.
        :class:`~robolearn.policy_search.objectives.Quadratic`), a spec dict, or a
        callable ``f(thetas) -> returns`` with a ``dim`` attribute.
    resume : bool
        Continue the run stored in ``out_dir`` from its checkpoint. Without it an
        existing run directory is an error.
    workers : int
        Local worker processes (1: serial in this process).
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``); overrides ``workers``.
    callback : callable, optional
        ``callback(iteration, records)`` after each finished (and checkpointed)
        iteration, 1-based; an exception raised there interrupts the run.

    Returns
    -------
    dict
        See :func:`summarise`; the arrays are in ``summary["arrays"]`` when run in
        memory, and in ``results.npz`` otherwise.
    """
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ParameterError("workers", f"must be an integer >= 1, got {workers}")
    run_dir = Path(out_dir) if out_dir is not None else None
    if config.objective is None and objective is not None:
        obj = as_objective(objective, config.profile)
        config.objective = obj.spec()
    elif config.objective is not None and objective is None:
        obj = as_objective(config.objective)
    else:
        obj = as_objective(objective, config.profile)
        config.objective = obj.spec()
    config.validate()
    dim = int(getattr(obj, "dim", 10))

    start_it, elapsed = 0, 0.0
    history: list[list[dict[str, Any]]] = []
    trials: list[Trial] | None = None
    if run_dir is not None:
        cfg_path = run_dir / CONFIG
        if resume and (run_dir / CHECKPOINT).is_file():
            stored = RunConfig.from_dict(json.loads(cfg_path.read_text()))
            if stored.to_dict() != config.to_dict():
                diff = [k for k, v in config.to_dict().items() if stored.to_dict().get(k) != v]
                raise ParameterError(
                    "resume", f"{run_dir}: configuration differs from the stored run in "
                    f"{', '.join(diff)}")
            state = pickle.loads((run_dir / CHECKPOINT).read_bytes())
            start_it, trials, elapsed = state["iteration"], state["trials"], state["elapsed"]
            history = _load_iterations(run_dir, start_it, config.trials)
        elif cfg_path.exists() and not resume:
            raise ParameterError(
                "out", f"{run_dir} already holds a run; pass --resume to continue it or choose "
                "another directory")
        else:
            write_json(cfg_path, config.to_dict() | {"robolearn_version": __version__})
    if trials is None:
        trials = make_trials(config, dim)

    payload_obj = config.objective if config.objective["kind"] in ("throw", "quadratic") else obj
    executor = _Executor(int(workers), scheduler) if start_it < config.iterations else None
    t0 = time.perf_counter()
    try:
        groups = _groups(config.trials, executor.slots if executor else 1)
        pbar = bar(config.iterations - start_it, desc or f"search {config.method}")
        for it in range(start_it, config.iterations):
            if executor is None or executor.kind == "serial":
                trials, records = step_group(trials, obj, it, config.divergence_factor)
            else:
                payloads = [pickle.dumps(([trials[i] for i in g], payload_obj, it,
                                          config.divergence_factor)) for g in groups]
                results = [pickle.loads(r) for r in executor.map(_step_task, payloads)]
                trials = [t for res in results for t in res[0]]
                records = [r for res in results for r in res[1]]
            history.append(records)
            if run_dir is not None:
                _write_iteration(run_dir, it, records)
                atomic_write_bytes(run_dir / CHECKPOINT, pickle.dumps({
                    "iteration": it + 1, "trials": trials,
                    "elapsed": elapsed + time.perf_counter() - t0,
                }))
            pbar.update(1)
            if callback is not None:
                callback(it + 1, records)
        pbar.close()
    finally:
        if executor is not None:
            executor.close()
    elapsed += time.perf_counter() - t0
    summary, arrays = summarise(config, history, trials, obj, elapsed)
    if run_dir is not None:
        buf = _npz_bytes(arrays)
        atomic_write_bytes(run_dir / RESULTS, buf)
        write_json(run_dir / SUMMARY, summary)
    else:
        summary["arrays"] = arrays
    return summary


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    import io

    bio = io.BytesIO()
    np.savez(bio, **arrays)
    return bio.getvalue()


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
    summary = {
        "method": config.method,
        "config": config.to_dict(),
        "final_mean_return": final,
        "final_ci95": [float(lo[-1]), float(hi[-1])] if n_it else [math.nan, math.nan],
        "diverged": bool(diverged.any()),
        "diverged_trials": int(diverged.sum()),
        "nonfinite_at": [t.nonfinite_at for t in trials],
        "wall_seconds": float(elapsed),
        "episodes": int(n_tr * n_it * config.samples),
        "iterations_done": n_it,
        "curve_mean": curve,
        "curve_ci95_low": lo,
        "curve_ci95_high": hi,
        "final_mean_return_per_trial": mean_returns[:, -1] if n_it else [],
        "final_mu_return_per_trial": mu_return,
        "best_trial": best,
        "best_theta": final_mu[best],
        "best_theta_return": float(mu_return[best]),
        "ci_method": "Student-t 95% interval over trials of the per-trial average return",
    }
    arrays = {"returns": returns, "mean_returns": mean_returns, "mu": mus, "sigma": sigmas,
              "final_mu": final_mu, "final_sigma": final_sigma, "diverged": diverged}
    return summary, arrays


def load_run(run_dir: str | os.PathLike) -> dict[str, Any]:
    """Load a finished run: ``{"config", "summary", "arrays"}``."""
    run_dir = Path(run_dir)
    summary_path = run_dir / SUMMARY
    if not summary_path.is_file():
        raise ParameterError("run_dir", f"{run_dir}: no {SUMMARY} (not a finished run directory)")
    summary = json.loads(summary_path.read_text())
    with np.load(run_dir / RESULTS) as data:
        arrays = {k: data[k] for k in data.files}
    return {"config": summary["config"], "summary": summary, "arrays": arrays}
