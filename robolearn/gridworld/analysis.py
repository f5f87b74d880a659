"""The sheet's questions: horizon sweep, greedy paths and returns, the most common action."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.gridworld.solver import GridSolution
from robolearn.gridworld.world import (
    ACTION_NAMES,
    N_ACTIONS,
    GridWorld,
    StochasticModel,
    resolve_model,
    transition_model,
)
from robolearn.mdp import (
    FiniteHorizonResult,
    backward_induction,
    check_finite_values,
    default_tie_tol,
    evaluate_finite,
    greedy,
)
from robolearn.stats import mean_se

#: Bytes per horizon of a :class:`HorizonSweep` (two array entries and a small Python list,
#: plus the JSON/text the CLI makes of them): what the memory check counts.
SWEEP_BYTES_PER_HORIZON = 256


@dataclass(frozen=True)
class HorizonSweep:
    """Optimal first action of one cell for every horizon ``T = 1..max_horizon``.

    Attributes
    ----------
    cell : (row, col)
    horizons : (N,) int array, ``1..N``
    actions : (N,) int array
        Reported (lowest-id) optimal action with ``T`` steps left.
    optimal_sets : list of list of int
        All optimal actions for each ``T`` (ties explicit).
    values : (N,) array
        ``V_T(cell)``.
    change_points : list of int
        Horizons ``T >= 2`` whose reported action differs from the one at ``T - 1``.
    set_change_points : list of int
        Horizons ``T >= 2`` whose *set* of optimal actions differs from that at ``T - 1``.
    """

    cell: tuple[int, int]
    horizons: np.ndarray
    actions: np.ndarray
    optimal_sets: list[list[int]]
    values: np.ndarray
    change_points: list[int]
    set_change_points: list[int]

    def to_dict(self) -> dict:
        return {
            "state": list(self.cell),
            "max_horizon": int(self.horizons[-1]),
            "actions": self.actions,
            "action_names": [ACTION_NAMES[a] for a in self.actions],
            "optimal_sets": self.optimal_sets,
            "values": self.values,
            "change_points": self.change_points,
            "set_change_points": self.set_change_points,
        }


def horizon_sweep(
    world: GridWorld,
    cell: tuple[int, int],
    max_horizon: int,
    *,
    stochastic: bool | StochasticModel = False,
) -> HorizonSweep:
    """One backward induction to ``max_horizon``; read the cell's action at every ``T``.

    With horizon ``T`` the robot starts with ``T`` steps left, so its first action is the
    steps-left-``T`` policy: one induction answers every horizon at once.  The stages are
    streamed (:func:`robolearn.mdp.backward_induction`), so memory grows with
    ``max_horizon`` only by the per-horizon results of the one cell (checked against the
    memory budget before starting).
    """
    N = validate.positive_int("max_horizon", max_horizon)
    r, c = int(cell[0]), int(cell[1])
    s = world.state(r, c)
    validate.check_memory("max_horizon", N * SWEEP_BYTES_PER_HORIZON,
                          f"the results of {N} horizons")
    mdp = transition_model(world, stochastic)
    actions = np.empty(N, dtype=np.intp)
    values = np.empty(N)
    sets: list[list[int]] = []
    for k, Vk, Qk in backward_induction(mdp, N):
        # The tie rule of finite_horizon (tolerance from the whole stage), read at one cell.
        policy, optimal, _ = greedy(Qk[s : s + 1], default_tie_tol(Qk))
        actions[k - 1] = policy[0]
        values[k - 1] = Vk[s]
        sets.append([int(a) for a in np.flatnonzero(optimal[0])])
    check_finite_values(values)
    horizons = np.arange(1, N + 1)
    changes = [int(T) for T in horizons[1:] if actions[T - 1] != actions[T - 2]]
    set_changes = [int(T) for T in horizons[1:] if sets[T - 1] != sets[T - 2]]
    return HorizonSweep(
        cell=(r, c),
        horizons=horizons,
        actions=actions,
        optimal_sets=sets,
        values=values,
        change_points=changes,
        set_change_points=set_changes,
    )


@dataclass(frozen=True)
class Path:
    """A rollout: visited cells (``T`` of them), actions taken and the collected return."""

    cells: list[tuple[int, int]]
    actions: list[int]
    total: float


def greedy_path(solution: GridSolution, start: tuple[int, int]) -> Path:
    """Follow the deterministic time-indexed greedy policy for ``T`` steps from ``start``.

    The return is ``sum_{t=1..T} r(s_t)`` (reward collected as each action starts) and
    equals ``V_T(start)`` for the optimal policy.
    """
    res = solution.result
    if not isinstance(res, FiniteHorizonResult):
        raise ParameterError("solution", "greedy_path needs a finite-horizon solution")
    if solution.stochastic:
        raise ParameterError("solution", "greedy_path follows a deterministic model")
    world = solution.world
    mdp = transition_model(world, solution.model)
    s = world.state(*start)
    cells, actions, total = [], [], 0.0
    for k in range(res.horizon, 0, -1):
        a = int(res.policy[k, s])
        cells.append(world.cell(s))
        actions.append(a)
        total += float(world.rewards.flat[s])
        s = int(mdp.P.indices[mdp.P.indptr[a * world.n_states + s]])
    return Path(cells=cells, actions=actions, total=total)


def expected_return(solution: GridSolution, start: tuple[int, int]) -> float:
    """Exact expected ``T``-step return of the solution's time-indexed policy from ``start``."""
    res = solution.result
    if not isinstance(res, FiniteHorizonResult):
        raise ParameterError("solution", "expected_return needs a finite-horizon solution")
    world = solution.world
    W = evaluate_finite(transition_model(world, solution.model), res.policy)
    return float(W[res.horizon, world.state(*start)])


def monte_carlo_return(
    solution: GridSolution,
    start: tuple[int, int],
    *,
    episodes: int = 10_000,
    seed: int | np.random.Generator = 0,
) -> tuple[float, float]:
    """Mean and standard error of the simulated ``T``-step return (vectorised episodes)."""
    res = solution.result
    if not isinstance(res, FiniteHorizonResult):
        raise ParameterError("solution", "monte_carlo_return needs a finite-horizon solution")
    if int(episodes) < 2:
        raise ParameterError("episodes", "must be >= 2")
    rng = np.random.default_rng(seed)
    world = solution.world
    mdp = transition_model(world, solution.model)
    R = world.rewards.ravel()
    s = np.full(int(episodes), world.state(*start))
    total = np.zeros(int(episodes))
    for k in range(res.horizon, 0, -1):
        total += R[s]
        s = mdp.sample_next(s, res.policy[k, s], rng)
    return mean_se(total)


def action_counts(optimal: np.ndarray, policy: np.ndarray) -> dict:
    """Count actions in a policy grid, with ties explicit.

    Returns
    -------
    dict
        ``reported``: per-action count of the reported (lowest-id) policy;
        ``optimal``: per-action number of cells where the action is optimal (a tied cell
        counts for each of its optimal actions); ``unique``: per-action number of cells where
        it is the *only* optimal action; ``tied_cells``: cells with ties;
        ``most_common``: argmax of ``reported``; ``most_common_optimal``: argmax of
        ``optimal``; ``most_common_unique``: argmax of ``unique``; and their names.
    """
    optimal = np.asarray(optimal, dtype=bool).reshape(-1, N_ACTIONS)
    policy = np.asarray(policy).ravel()
    reported = np.bincount(policy, minlength=N_ACTIONS)
    counts_opt = optimal.sum(axis=0)
    single = optimal.sum(axis=1) == 1
    unique = optimal[single].sum(axis=0)
    out = {
        "reported": reported,
        "optimal": counts_opt,
        "unique": unique,
        "tied_cells": int((~single).sum()),
        "most_common": int(np.argmax(reported)),
        "most_common_optimal": int(np.argmax(counts_opt)),
        "most_common_unique": int(np.argmax(unique)),
    }
    for key in ("most_common", "most_common_optimal", "most_common_unique"):
        out[key + "_name"] = ACTION_NAMES[out[key]]
    return out


def most_common_action(solution: GridSolution, steps_left: int | None = None) -> dict:
    """:func:`action_counts` of a solution's policy (``T`` steps left by default)."""
    _, policy, optimal = solution.at(steps_left)
    return action_counts(optimal, policy)


__all__ = [
    "HorizonSweep",
    "Path",
    "action_counts",
    "expected_return",
    "greedy_path",
    "horizon_sweep",
    "monte_carlo_return",
    "most_common_action",
    "resolve_model",
]
