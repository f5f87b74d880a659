"""Benchmark: the course's policy-search figure set, batched across trials and configurations.

The six runs of Figures 5-8 (10 trials x 100 iterations x 25 episodes each, 150 000
episodes) end to end through :func:`run_many` with run directories, checkpoints and
logs: every iteration evaluates all 6 x 10 x 25 = 1500 episodes in one call. Baselines
in the same process: each trial stepped on its own (25 episodes per call, the
per-trial runner) and each configuration on its own (250 per call). Target: the set
in under 6 s on the 2-core machine. The physical profile's set is measured on a few
iterations and projected to 150 000 episodes.

Part ``methods`` (issue 29): every search method side by side at the course's budget
(10 trials x 100 iterations x 25 episodes, mu_0 = 0, sigma_0 = 10, default settings):
final mean return with its 95% interval and divergence count, and the wall time of the
run (25 000 episodes), on both profiles. Part ``ablation``: REPS, MORE, PoWER and PGPE
faithful against adapted, one adaptation at a time, on both profiles.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np

from robolearn.policy_search.config import RunConfig
from robolearn.policy_search.experiments import ABLATION, COMPARISON, COURSE_SET, COURSE_VARIANTS, LAB_METHODS
from robolearn.policy_search.objectives import from_spec
from robolearn.policy_search.runner import run_experiment, run_many
from robolearn.policy_search.trial import make_trials, step_group


def _configs(profile: str, iterations: int) -> list[RunConfig]:
    return [RunConfig(profile=profile, trials=10, iterations=iterations, samples=25, **kw)
            for _, kw in COURSE_SET.values()]


def _batched(configs: list[RunConfig]) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        run_many(configs, [Path(tmp) / str(i) for i in range(len(configs))])
        return time.perf_counter() - t


def _per_trial(configs: list[RunConfig]) -> float:
    """Each trial alone: one 25-episode call per trial and iteration (in memory)."""
    t = time.perf_counter()
    for cfg in configs:
        obj = from_spec({"kind": "throw", "profile": cfg.profile})
        for trial in make_trials(cfg, 10):
            for _ in range(cfg.iterations):
                step_group([trial], obj)
    return time.perf_counter() - t


def _per_config(configs: list[RunConfig]) -> float:
    t = time.perf_counter()
    for cfg in configs:
        run_experiment(cfg, None)
    return time.perf_counter() - t


def _interleaved(profile: str, iterations: int, reps: int) -> tuple[float, float, float, int]:
    """Batched, per-trial and per-configuration times, measured in alternation.

    Each of ``reps`` rounds runs all three on ``iterations`` iterations, so a change of
    the machine's load during the benchmark affects the three alike.
    """
    configs = _configs(profile, iterations)
    times = [0.0, 0.0, 0.0]
    for _ in range(reps):
        for k, f in enumerate((_batched, _per_trial, _per_config)):
            times[k] += f(configs)
    return times[0], times[1], times[2], reps * sum(c.episodes for c in configs)


PARTS = ("set", "methods", "ablation")

#: The methods of the side-by-side rows: the best gradient run, the course's own sigma
#: update, the comparison and the lab's four, each at its default settings.
SIDE_BY_SIDE = {k: v for k, v in (COURSE_SET | COURSE_VARIANTS | COMPARISON | LAB_METHODS).items()
                if k in ("fig8_learned_sigma_a0.4", "fig8_course_sigma_a0.4", *COMPARISON,
                         *LAB_METHODS)}


def bootstrap_interval(finals: np.ndarray, resamples: int = 10_000) -> list[float] | None:
    """95% percentile-bootstrap interval of the mean final return (seeded: the same numbers
    every run). Means of negative returns are negative, so it cannot cross 0 (issue 30).

    None with fewer than two finite trials.
    """
    r = np.asarray(finals, float)
    r = r[np.isfinite(r)]
    if r.size < 2:
        return None
    rng = np.random.default_rng(0)
    means = r[rng.integers(0, r.size, (resamples, r.size))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return [float(lo), float(hi)]


def _method_rows(table: dict, quick: bool, tag: str) -> list[dict]:
    trials, iterations = (2, 10) if quick else (10, 100)
    rows = []
    for profile in ("course", "physical"):
        run_experiment(RunConfig(profile=profile, trials=1, iterations=1), None)  # warm-up
        for name, (label, kw) in table.items():
            cfg = RunConfig(profile=profile, trials=trials, iterations=iterations, samples=25, **kw)
            t = time.perf_counter()
            s = run_experiment(cfg, None)
            wall = time.perf_counter() - t
            finals = np.asarray(s["arrays"]["mean_returns"], float)[:, -1]
            ok = finals[np.isfinite(finals)]
            ci = bootstrap_interval(finals)
            k = int(s["diverged_trials"])
            rows.append({
                "benchmark": f"policy_search {tag}",
                "case": f"{profile}: {label}",
                "value": float(ok.mean()) if ok.size else math.nan,
                "unit": f"final mean return ({trials} x {iterations} x 25)",
                "baseline": ("95% interval " + (f"[{ci[0]:.4g}, {ci[1]:.4g}]" if ci else "n/a")
                             + f"; diverged {k}/{trials}; {wall * 25_000 / cfg.episodes:.1f} s "
                             "per 25k episodes"),
                "target": "> -1800, two > -100 (course)" if name in LAB_METHODS else "info",
                "name": name, "profile": profile, "ci95": ci, "diverged": k, "trials": trials,
                "seconds_per_25k": wall * 25_000 / cfg.episodes,
                "finals": [float(v) for v in finals],
            })
    return rows


def run(quick: bool, parts=PARTS) -> list[dict]:
    rows = _set_rows(quick) if "set" in parts else []
    if "methods" in parts:
        rows += _method_rows(SIDE_BY_SIDE, quick, "methods")
    if "ablation" in parts:
        rows += _method_rows(ABLATION, quick, "ablation")
    return rows


def _set_rows(quick: bool) -> list[dict]:
    # Two halves of the set's 100 iterations: each full run's fixed costs (run folders,
    # results, summary) count as often as in the real set plus once, and the baselines
    # still alternate with ours.
    iterations, reps = (10, 1) if quick else (50, 2)
    _batched(_configs("course", 2))  # warm-up: model building, packing, imports
    batched, per_trial, per_config, episodes = _interleaved("course", iterations, reps)
    scale = 150_000 / episodes
    rows = [
        {"benchmark": "policy_search", "case": f"course set, 6 runs x 10 trials x 25 episodes, "
         f"{reps} x {iterations} iterations ({episodes} episodes), 1500 episodes per call, "
         "run folders included", "value": batched * scale, "unit": "s (per 150k episodes)",
         "baseline": f"each trial on its own, 25 episodes per call ({per_trial * scale:.1f} s)",
         "ratio": per_trial / batched, "target": "< 6 s for 150k episodes"},
        {"benchmark": "policy_search", "case": "course set, batched across configurations",
         "value": batched * scale, "unit": "s (per 150k episodes)",
         "baseline": f"each configuration on its own, 250 per call ({per_config * scale:.1f} s)",
         "ratio": per_config / batched, "target": "info"},
    ]
    _batched(_configs("physical", 1))
    p_batched, p_trial, p_config, p_eps = _interleaved("physical", 1, 1 if quick else 2)
    p_scale = 150_000 / p_eps
    rows.append({"benchmark": "policy_search", "case": f"physical set, 6 x 10 x 25 episodes on "
                 f"{p_eps // 1500} iterations, projected to 150k episodes",
                 "value": p_batched * p_scale, "unit": "s (per 150k episodes)",
                 "baseline": f"each trial on its own ({p_trial * p_scale:.0f} s; each "
                 f"configuration on its own {p_config * p_scale:.0f} s)",
                 "ratio": p_trial / p_batched, "target": "info"})
    return rows


if __name__ == "__main__":  # pragma: no cover
    import sys

    for row in run("--quick" in sys.argv):
        print(row)
