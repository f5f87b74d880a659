"""One entry point to solve a grid world, with results shaped like the grid."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from robolearn import validate
from robolearn.errors import ArgumentTypeError, ParameterError
from robolearn.gridworld.structured import solve_discounted
from robolearn.gridworld.world import (
    ACTION_NAMES,
    GridWorld,
    StochasticModel,
    resolve_model,
    transition_model,
)
from robolearn.mdp import (
    FiniteHorizonResult,
    InfiniteHorizonResult,
    finite_horizon,
    policy_iteration,
    value_iteration,
)

METHODS = ("structured", "vi", "pi")


@dataclass(frozen=True)
class GridSolution:
    """A solved grid world.

    For a finite horizon ``T`` the grids (``values``, ``policy``, ``optimal``) are those
    with ``T`` steps left (the start of an episode); :meth:`at` gives any other number of
    steps left.  For a discount they are ``V``, the greedy policy and its optimal sets.

    Attributes
    ----------
    values : (rows, cols) array
    policy : (rows, cols) int array
    optimal : (rows, cols, 5) bool array
    result : FiniteHorizonResult | InfiniteHorizonResult
        The underlying flat solution.
    """

    world: GridWorld
    model: StochasticModel
    horizon: int | None
    discount: float | None
    result: FiniteHorizonResult | InfiniteHorizonResult

    @property
    def stochastic(self) -> bool:
        return self.model.success != 1.0

    def at(self, steps_left: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(values, policy, optimal)`` grids; ``steps_left`` only for finite horizons."""
        n, m = self.world.shape
        res = self.result
        if isinstance(res, FiniteHorizonResult):
            k = res.horizon if steps_left is None else validate.integer("steps_left", steps_left)
            if not 1 <= k <= res.horizon:
                raise ParameterError("steps_left", f"must lie in [1, {res.horizon}], got {k}")
            return (
                res.values[k].reshape(n, m),
                res.policy[k].reshape(n, m),
                res.optimal[k].reshape(n, m, -1),
            )
        if steps_left is not None:
            validate.integer("steps_left", steps_left)
            raise ParameterError("steps_left", "only meaningful for a finite horizon")
        return res.values.reshape(n, m), res.policy.reshape(n, m), res.optimal.reshape(n, m, -1)

    @property
    def values(self) -> np.ndarray:
        return self.at()[0]

    @property
    def policy(self) -> np.ndarray:
        return self.at()[1]

    @property
    def optimal(self) -> np.ndarray:
        return self.at()[2]

    @property
    def iterations(self) -> int | None:
        return self.result.iterations if isinstance(self.result, InfiniteHorizonResult) else None

    def ties(self, steps_left: int | None = None) -> list[dict]:
        """Cells with more than one optimal action: ``[{"cell": [r, c], "actions": [...]}]``."""
        optimal = self.at(steps_left)[2]
        rows, cols = np.nonzero(optimal.sum(axis=2) > 1)
        return [
            {"cell": [int(r), int(c)], "actions": [int(a) for a in np.flatnonzero(optimal[r, c])]}
            for r, c in zip(rows, cols, strict=True)
        ]

    def describe(self) -> str:
        """Short title, e.g. ``"finite horizon T=15, deterministic"``."""
        kind = "stochastic" if self.stochastic else "deterministic"
        if self.horizon is not None:
            return f"finite horizon T={self.horizon}, {kind}"
        return f"infinite horizon gamma={self.discount:g}, {kind}"


def solve(
    world: GridWorld,
    *,
    horizon: int | None = None,
    discount: float | None = None,
    stochastic: bool | StochasticModel = False,
    eps: float = 1e-6,
    method: str = "structured",
    max_iter: int | None = None,
) -> GridSolution:
    """Solve ``world`` for a finite ``horizon`` or a ``discount`` (exactly one of them).

    Parameters
    ----------
    method
        Infinite horizon only: ``"structured"`` (grid-structured value iteration, the
        default), ``"vi"`` (sparse value iteration on the general MDP) or ``"pi"``
        (policy iteration with exact linear solves).  ``eps`` is the guaranteed
        sup-norm accuracy of value iteration.
    max_iter
        Infinite horizon only: the most sweeps (value iteration, default 100000) or
        improvement steps (policy iteration, default 1000).  A solve that reaches it has
        ``result.converged == False``.
    """
    if (horizon is None) == (discount is None):
        raise ParameterError("horizon/discount", "give exactly one of them")
    model = resolve_model(stochastic)
    if horizon is not None:
        res = finite_horizon(transition_model(world, model), horizon)
        return GridSolution(world, model, res.horizon, None, res)
    if method not in METHODS:
        raise ParameterError("method", f"must be one of {METHODS}, got {method!r}")
    limit: dict[str, Any] = {} if max_iter is None else {"max_iter": max_iter}
    assert discount is not None  # exactly one of horizon, discount (checked above)
    inf: InfiniteHorizonResult
    if method == "structured":
        inf = solve_discounted(world, discount, stochastic=model, eps=eps, **limit)
    elif method == "vi":
        inf = value_iteration(transition_model(world, model), discount, eps=eps, **limit)
    else:
        inf = policy_iteration(transition_model(world, model), discount, **limit)
    return GridSolution(world, model, None, float(discount), inf)


def policy_text(policy: np.ndarray) -> str:
    """The policy grid as arrows (v > ^ < o)."""
    from robolearn.gridworld.world import ACTION_ARROWS

    if policy is None or isinstance(policy, str | bytes):
        raise ArgumentTypeError("policy", f"must be an array of actions, got {type(policy).__name__}")
    policy = np.asarray(policy)
    if policy.dtype.kind not in "iu" or policy.ndim != 2:
        raise ParameterError("policy", f"must be a 2-D grid of integer actions, got {policy.dtype} "
                             f"of shape {policy.shape}")
    if policy.size and (policy.min() < 0 or policy.max() >= len(ACTION_ARROWS)):
        raise ParameterError("policy", f"actions must lie in [0, {len(ACTION_ARROWS) - 1}]")
    arrows = np.array(ACTION_ARROWS)[policy]  # vectorised: 1e6 cells in ~0.1 s
    return "\n".join(" ".join(row) for row in arrows.tolist())


__all__ = ["ACTION_NAMES", "METHODS", "GridSolution", "policy_text", "solve"]
