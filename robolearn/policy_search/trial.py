"""One trial of a run and how a group of trials advances by one iteration.

Each trial gets its own search method whose generator is seeded from
``numpy.random.SeedSequence(seed).spawn(trials)`` (:func:`trial_seeds`), so a trial's
numbers depend only on the run seed and its index.

:func:`step_group` advances several trials (of one or several configurations that
share an objective) by one iteration: all their episodes are evaluated in *one*
batched call, then each trial is told its own rows. The objective's reward of a row
depends only on that row, so the numbers are bitwise those of evaluating each trial on
its own.

Divergence
----------
A trial is flagged ``diverged`` when an episode return or the distribution becomes
non-finite, when the objective reports a diverged simulation, or when an iteration's
mean return falls below ``R_0 - divergence_factor * max(|R_0|, 1)`` (R_0 the first
iteration's mean return; the no-baseline course run falls from -2e5 to -1e65). A
non-finite trial is frozen: its later iterations record NaN and it is not evaluated
again. Nothing in here raises on overflow.
"""

from __future__ import annotations

import math
import pickle
from dataclasses import dataclass
from typing import Any

import numpy as np

from robolearn.policy_search.config import RunConfig
from robolearn.policy_search.objectives import from_spec
from robolearn.policy_search.optimizers import SearchMethod, make_method

__all__ = ["Trial", "make_trials", "step_group", "step_payload", "trial_seeds"]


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
    """The fresh trials of a configuration, each with its own seeded search method."""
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


def step_payload(payload: bytes) -> bytes:
    """Worker entry point (process pool / Dask): :func:`step_group`, pickled in, pickled out."""
    trials, objective = pickle.loads(payload)
    return pickle.dumps(step_group(trials, objective))
