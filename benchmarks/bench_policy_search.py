"""Benchmark: the course's whole policy-search experiment set on the course profile.

The six runs of Figures 5-8 (10 trials x 100 iterations x 25 episodes each, 150k
episodes, through the runner with run directories, checkpoints and logs), against the
environment's own batched cost per episode measured in the same process (``ThrowEnv
.evaluate`` on batches of 25 and 250, the sizes the runner uses). Targets: the set in
under 60 s on the 2-core machine (the course's implementation: about 14 minutes), and
the runner's cost per episode within 2x of the environment's.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from robolearn.policy_search.experiments import COURSE_SET, run_set


def _env_cost(batch: int, repeats: int) -> float:
    from robolearn.throw import ThrowEnv

    env = ThrowEnv(profile="course")
    rng = np.random.default_rng(0)
    thetas = 10.0 * rng.standard_normal((batch, 10))
    env.evaluate(thetas)
    t = time.perf_counter()
    for _ in range(repeats):
        env.evaluate(thetas)
    return (time.perf_counter() - t) / (repeats * batch)


def run(quick: bool) -> list[dict]:
    trials, iterations = (10, 20) if quick else (10, 100)
    names = list(COURSE_SET)
    env25 = _env_cost(25, 20 if quick else 100)
    env250 = _env_cost(250, 4 if quick else 20)
    env_cost = min(env25, env250)
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        runs = run_set(names, Path(tmp), trials=trials, iterations=iterations, samples=25,
                       reuse_duplicates=False)
        wall = time.perf_counter() - t
    episodes = sum(r["episodes"] for r in runs.values())
    per_episode = wall / episodes
    scale = 150_000 / episodes
    rows = [
        {"benchmark": "policy_search", "case": f"course set, {len(names)} runs x {trials} x "
         f"{iterations} x 25 ({episodes} episodes)", "value": wall, "unit": "s",
         "baseline": "course implementation ~840 s for 150k episodes",
         "ratio": 840.0 / (wall * scale), "target": "< 60 s for 150k episodes"},
        {"benchmark": "policy_search", "case": "runner cost per episode (all included)",
         "value": per_episode * 1e3, "unit": "ms",
         "baseline": f"ThrowEnv.evaluate per episode, best of batch 25/250 "
         f"({env_cost * 1e3:.3f} ms)",
         "ratio": per_episode / env_cost, "target": "ratio <= 2"},
        {"benchmark": "policy_search", "case": "env batched cost per episode, batch 25",
         "value": env25 * 1e3, "unit": "ms", "baseline": "batch 250",
         "ratio": env25 / env250, "target": "info"},
        {"benchmark": "policy_search", "case": "projected 150k-episode set",
         "value": wall * scale, "unit": "s", "baseline": "60 s target",
         "ratio": wall * scale / 60.0, "target": "ratio < 1"},
    ]
    return rows


if __name__ == "__main__":  # pragma: no cover
    import sys

    for row in run("--quick" in sys.argv):
        print(row)
