"""CMA-ES from the ``cma`` package (pycma), sampling from the method's own generator."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from robolearn import validate
from robolearn.policy_search.method import MethodConfig, SearchMethod, param
from robolearn.policy_search.registry import register

__all__ = ["CMAES", "CMAConfig"]


@dataclass(frozen=True)
class CMAConfig(MethodConfig):
    """CMA-ES (pycma) with population ``samples``."""

    sigma_min: float = param(0.0, "floor on every coordinate's spread (pycma minstd; 0: none)",
                             check="non_negative")

    def min_samples(self) -> tuple[int, str]:
        return 2, "method cma"

    def label(self) -> str:
        return "CMA-ES"


class _GeneratorRandn:
    """``randn(*shape)`` for cma, drawn from a numpy Generator (picklable)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


@register
class CMAES(SearchMethod):
    """CMA-ES (``cma.CMAEvolutionStrategy``) with population N, *maximising* the return.

    Samples come from this object's generator (cma's ``randn`` option), so the global
    numpy RNG is never used and a replayed checkpoint resumes exactly. The interface
    follows pycma's ``OOOptimizer``: :meth:`ask`, :meth:`tell`, :meth:`stop` (pycma's
    own termination criteria, which the runner does not consult: it runs a fixed number
    of iterations), :attr:`result` and :meth:`optimize`. The only sign flip is here:
    pycma minimises ``-return``.

    ``sigma0`` may be a vector: its largest entry is pycma's step size and the ratios
    its ``CMA_stds``. :attr:`sigma` is pycma's true per-coordinate sampling spread
    ``es.stds`` (step size x ``sigma_vec`` x sqrt(diag C)). ``sigma_min`` is pycma's
    ``minstd`` floor on that spread; 0 (the default) disables it, so CMA-ES converges
    as finely as pycma's own ``cma.fmin``.
    """

    name = "cma"
    rank = 40
    Config = CMAConfig
    config: CMAConfig

    def _setup(self) -> None:
        import cma

        s0 = self.dist.sigma
        opts = {
            "popsize": self.samples,
            "randn": _GeneratorRandn(self.dist.rng),
            "seed": float("nan"),
            "verbose": -9,
            "CMA_stds": (s0 / s0.max()).tolist(),
        }
        if self.config.sigma_min > 0:
            opts["minstd"] = self.config.sigma_min
        self.es = cma.CMAEvolutionStrategy(self.dist.mu.tolist(), float(s0.max()), opts)
        self._asked: list[np.ndarray] | None = None

    @property
    def mean(self) -> np.ndarray:
        return np.asarray(self.es.mean, float).copy()

    @property
    def sigma(self) -> np.ndarray:
        """Per-coordinate sampling spread, pycma's ``es.stds`` (shape (D,))."""
        return np.asarray(self.es.stds, float).copy()

    def ask(self) -> np.ndarray:
        self._asked = self.es.ask()
        return np.array(self._asked, dtype=float)

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        # cma minimises; non-finite returns become a cost worse than every finite one.
        cost = -returns
        bad = ~np.isfinite(cost)
        if bad.all():
            return
        if bad.any():
            worst = np.max(np.abs(cost[~bad]))
            cost = np.where(bad, 10.0 * worst + 1.0, cost)
        asked = self._asked
        if asked is None or len(asked) != len(thetas) or not np.array_equal(
            np.asarray(asked), thetas
        ):
            asked = [row.copy() for row in thetas]
        self.es.tell(asked, cost.tolist())
        self._asked = None

    def stop(self) -> dict[str, Any]:
        """pycma's termination criteria that hold now (empty: keep going)."""
        return dict(self.es.stop())

    @property
    def result(self) -> dict[str, Any]:
        """Best parameters found and their return (maximised), evaluations, iterations."""
        r = self.es.result
        return {"xbest": None if r.xbest is None else np.asarray(r.xbest, float),
                "fbest": -float(r.fbest) if r.fbest is not None else math.nan,
                "evaluations": int(r.evaluations), "iterations": int(r.iterations),
                "mean": self.mean, "stds": self.sigma, "stop": self.stop()}

    def optimize(self, objective, iterations: int | None = None) -> CMAES:
        """Ask/tell on ``objective(thetas) -> returns`` until :meth:`stop` (or ``iterations``)."""
        validate.instance("objective", objective, Callable, "callable")
        if iterations is not None:
            validate.integer("iterations", iterations, minimum=0)
        n = 0
        while not self.stop() and (iterations is None or n < iterations):
            th = self.ask()
            self.tell(th, np.asarray(objective(th), float))
            n += 1
        return self
