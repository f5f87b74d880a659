"""The course grid world: dynamic programming, plots, horizon analysis, model-free learning.

Quick start::

    from robolearn import gridworld as gw

    world = gw.course_world()
    sol = gw.solve(world, horizon=15)                 # finite horizon, deterministic
    sol.values, sol.policy, sol.ties()
    gw.solve(world, discount=0.8, stochastic=True)    # infinite horizon, course slip model

See :mod:`robolearn.mdp` for the general solvers and their conventions.

The names below are loaded on first use (:mod:`robolearn.lazy`).
"""

from robolearn import lazy

__getattr__, __dir__, __all__ = lazy.exports(__name__, {
    "solver": ("GridSolution", "policy_text", "solve"),
    "structured": ("grid_q_values", "solve_discounted"),
    "world": ("ACTION_ARROWS", "ACTION_DELTAS", "ACTION_NAMES", "COURSE_REWARDS", "COURSE_SLIP",
        "DETERMINISTIC", "DOWN", "LEFT", "RIGHT", "STAY", "UP", "GridWorld", "StochasticModel",
        "course_grid_path", "course_world", "neighbours", "transition_model"),
})
