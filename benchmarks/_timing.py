"""Timing helper shared by the benchmarks: best of several repeats."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_time(fn: Callable[[], object], repeat: int = 3) -> float:
    """Minimum wall time of ``repeat`` calls of ``fn`` (seconds); the minimum is the least noisy."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def row(benchmark: str, case: str, value: float, unit: str, baseline: str = "",
        ratio: float | None = None, target: str = "") -> dict:
    return {"benchmark": benchmark, "case": case, "value": float(value), "unit": unit,
            "baseline": baseline, "ratio": None if ratio is None else float(ratio),
            "target": target}
