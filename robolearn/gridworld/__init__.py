"""The course grid world: dynamic programming, plots, horizon analysis, model-free learning.

Quick start::

    from robolearn import gridworld as gw

    world = gw.course_world()
    sol = gw.solve(world, horizon=15)                 # finite horizon, deterministic
    sol.values, sol.policy, sol.ties()
    gw.solve(world, discount=0.8, stochastic=True)    # infinite horizon, course slip model

See :mod:`robolearn.mdp` for the general solvers and their conventions.
"""

from robolearn.gridworld.solver import GridSolution, policy_text, solve
from robolearn.gridworld.structured import grid_q_values, solve_discounted
from robolearn.gridworld.world import (
    ACTION_ARROWS,
    ACTION_DELTAS,
    ACTION_NAMES,
    COURSE_REWARDS,
    COURSE_SLIP,
    DETERMINISTIC,
    DOWN,
    LEFT,
    RIGHT,
    STAY,
    UP,
    GridWorld,
    StochasticModel,
    course_grid_path,
    course_world,
    neighbours,
    transition_model,
)

__all__ = [
    "ACTION_ARROWS",
    "ACTION_DELTAS",
    "ACTION_NAMES",
    "COURSE_REWARDS",
    "COURSE_SLIP",
    "DETERMINISTIC",
    "DOWN",
    "LEFT",
    "RIGHT",
    "STAY",
    "UP",
    "GridSolution",
    "GridWorld",
    "StochasticModel",
    "course_grid_path",
    "course_world",
    "grid_q_values",
    "neighbours",
    "policy_text",
    "solve",
    "solve_discounted",
    "transition_model",
]

