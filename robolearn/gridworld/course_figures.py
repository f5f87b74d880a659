"""Reproduce the course's grid-world figures and answers in one call."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
from pathlib import Path

import matplotlib.pyplot as plt

from robolearn.gridworld import analysis, model_free, plots
from robolearn.gridworld.solver import solve
from robolearn.gridworld.world import ACTION_NAMES, course_world, transition_model
from robolearn.mdp import policy_iteration

#: The course's state "(9,4)" (1-based) in 0-based (row, column).
COURSE_STATE = (8, 3)
#: Start cell of the Monte Carlo check (its stochastic T=15 return has real variance).
MC_START = (4, 7)


def _sweep_figure(sweeps: dict[str, analysis.HorizonSweep]) -> plt.Figure:
    fig, ax = plt.subplots(figsize=(8.0, 3.8))
    for i, (label, sw) in enumerate(sweeps.items()):
        T = sw.horizons
        for t, opt in zip(T, sw.optimal_sets, strict=True):
            ax.scatter([t] * len(opt), opt, s=14, color=f"C{i}", alpha=0.35, lw=0)
        ax.step(T, sw.actions, where="mid", color=f"C{i}", lw=1.8,
                label=f"{label}: reported action (changes at T = "
                f"{', '.join(map(str, sw.change_points)) or 'never'})")
    ax.set_yticks(range(5), ACTION_NAMES)
    ax.set_xlabel("horizon T (steps left at the start)")
    ax.set_ylabel("first action")
    r, c = next(iter(sweeps.values())).cell
    ax.set_title(f"Optimal first action in cell ({r},{c}) = course state ({r + 1},{c + 1}); "
                 "dots: all tied optimal actions")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="center right")
    fig.tight_layout()
    return fig


def reproduce(out_dir: str | Path, quick: bool = False) -> dict:
    """Write the course's grid-world figures into ``out_dir`` and return the key numbers.

    Figures (each as ``.png`` and ``.pdf``): ``gridworld_world``,
    ``gridworld_fig2_finite_T15_deterministic``, ``gridworld_fig3_infinite_gamma0.8``,
    ``gridworld_fig4_finite_T15_stochastic``, ``gridworld_mesh_gamma0.8``,
    ``gridworld_horizon_sweep``, ``gridworld_model_free_convergence``.

    Parameters
    ----------
    out_dir
        Created if needed.
    quick
        Fewer learning episodes, Monte Carlo samples and horizons (seconds instead of
        ten-odd seconds); the dynamic-programming answers are identical.

    Returns
    -------
    dict
        ``state``: the analysed cell ``[8, 3]`` (course "(9,4)");
        ``horizon_sweep``: per model (``deterministic``, ``stochastic``) the sweep dict of
        :meth:`HorizonSweep.to_dict` (``actions`` for T = 1..N, ``optimal_sets``,
        ``change_points``, ``set_change_points``, ``values``);
        ``first_change``: per model, the first horizon at which the reported action changes;
        ``values_T15``: ``V_15`` of the cell per model;
        ``greedy_path``: deterministic T=15 path from the cell (``cells``, ``actions``,
        ``return``);
        ``expected_return``: stochastic T=15 from ``MC_START``: ``start``, ``exact``,
        ``monte_carlo_mean``, ``monte_carlo_stderr``, ``episodes``;
        ``most_common_action``: :func:`analysis.most_common_action` of the stochastic T=15
        policy (``most_common_name`` etc., ties counted explicitly) and, under
        ``discounted``, of the stochastic gamma=0.8 policy;
        ``iterations``: value-iteration sweeps at gamma=0.8, eps=1e-6 (``deterministic``,
        ``stochastic``) and policy-iteration steps (``*_pi``);
        ``ties``: number of tied cells per course case;
        ``model_free``: final relative errors of each learning curve and ``episodes``;
        ``figures``: list of ``{"path": png, "pdf": pdf, "caption": str}``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    world = course_world()
    figures: list[dict] = []

    def emit(fig, stem: str, caption: str) -> None:
        png, pdf = plots.save_figure(fig, out, stem)
        figures.append({"path": str(png), "pdf": str(pdf), "caption": caption})

    emit(plots.plot_world(world, title="Course grid world (O dangerous, dark)"),
         "gridworld_world", "The course grid world: T toy, C cat, D dirt, W water, dark O "
         "dangerous (passable) cells.")

    fin_det = solve(world, horizon=15)
    inf_det = solve(world, discount=0.8)
    fin_sto = solve(world, horizon=15, stochastic=True)
    inf_sto = solve(world, discount=0.8, stochastic=True)
    cases = [
        (fin_det, "gridworld_fig2_finite_T15_deterministic", "Figure 2"),
        (inf_det, "gridworld_fig3_infinite_gamma0.8", "Figure 3"),
        (fin_sto, "gridworld_fig4_finite_T15_stochastic", "Figure 4"),
    ]
    for sol, stem, name in cases:
        emit(plots.course_figure(sol, title=f"{name}: {sol.describe()}"), stem,
             f"{name} of the course: values (clipped at 0) and optimal policy, "
             f"{sol.describe()}.")

    fig = plt.figure(figsize=(13.0, 5.5))
    plots.plot_mesh(world, inf_det.values, fig.add_subplot(1, 2, 1, projection="3d"),
                    clip=True, title="V*, gamma=0.8, clipped at 0")
    plots.plot_mesh(world, inf_det.values, fig.add_subplot(1, 2, 2, projection="3d"),
                    clip=False, title="V*, gamma=0.8, unclipped")
    fig.tight_layout()
    emit(fig, "gridworld_mesh_gamma0.8", "Mesh plot of the deterministic gamma=0.8 value "
         "function, clipped at 0 (left) and unclipped (right).")

    max_h = 25 if quick else 40
    sweeps = {
        "deterministic": analysis.horizon_sweep(world, COURSE_STATE, max_h),
        "stochastic": analysis.horizon_sweep(world, COURSE_STATE, max_h, stochastic=True),
    }
    emit(_sweep_figure(sweeps), "gridworld_horizon_sweep",
         "Optimal first action of course state (9,4) for every horizon T: where the robot "
         "acts differently.")

    path = analysis.greedy_path(fin_det, COURSE_STATE)
    mc_episodes = 2_000 if quick else 20_000
    exact = analysis.expected_return(fin_sto, MC_START)
    mc_mean, mc_se = analysis.monte_carlo_return(fin_sto, MC_START, episodes=mc_episodes,
                                                 seed=0)

    episodes = 4_000 if quick else 20_000
    curves, final = {}, {}
    ep_axis = None
    for label, stochastic in (("deterministic", False), ("stochastic", True)):
        mdp = transition_model(world, stochastic)
        exact_pi = policy_iteration(mdp, 0.8)
        q = model_free.q_learning(mdp, 0.8, exact_pi.values, episodes=episodes, seed=1)
        td = model_free.td0_linear(mdp, exact_pi.policy, 0.8,
                                   model_free.one_hot_features(mdp.n_states), exact_pi.values,
                                   episodes=episodes, seed=2)
        curves[f"Q-learning, {label}"] = q.errors
        curves[f"TD(0) one-hot features, {label}"] = td.errors
        final[f"q_learning_{label}"] = float(q.errors[-1])
        final[f"td0_{label}"] = float(td.errors[-1])
        ep_axis = q.episodes
    final["episodes"] = episodes
    emit(plots.plot_convergence(ep_axis, curves,
                                title="Model-free learning vs. value iteration (gamma=0.8)"),
         "gridworld_model_free_convergence",
         "Relative sup-norm error of Q-learning (max_a Q) and TD(0) (evaluating the optimal "
         "policy) against V* from value iteration, gamma=0.8.")

    return {
        "state": list(COURSE_STATE),
        "horizon_sweep": {k: v.to_dict() for k, v in sweeps.items()},
        "first_change": {
            k: (v.change_points[0] if v.change_points else None) for k, v in sweeps.items()
        },
        "values_T15": {
            "deterministic": float(fin_det.values[COURSE_STATE]),
            "stochastic": float(fin_sto.values[COURSE_STATE]),
        },
        "greedy_path": {
            "cells": [list(c) for c in path.cells],
            "actions": path.actions,
            "return": path.total,
        },
        "expected_return": {
            "start": list(MC_START),
            "exact": exact,
            "monte_carlo_mean": mc_mean,
            "monte_carlo_stderr": mc_se,
            "episodes": mc_episodes,
        },
        "most_common_action": {
            **analysis.most_common_action(fin_sto),
            "discounted": analysis.most_common_action(inf_sto),
        },
        "iterations": {
            "deterministic": inf_det.iterations,
            "stochastic": inf_sto.iterations,
            "deterministic_pi": solve(world, discount=0.8, method="pi").iterations,
            "stochastic_pi": solve(world, discount=0.8, stochastic=True, method="pi").iterations,
        },
        "ties": {
            "finite_T15_deterministic": len(fin_det.ties()),
            "infinite_gamma0.8_deterministic": len(inf_det.ties()),
            "finite_T15_stochastic": len(fin_sto.ties()),
            "infinite_gamma0.8_stochastic": len(inf_sto.ties()),
        },
        "model_free": final,
        "figures": figures,
        "answers": {
            "horizon_change": "deterministic: the robot in (9,4) acts differently from T = "
            f"{sweeps['deterministic'].change_points}; stochastic: from T = "
            f"{sweeps['stochastic'].change_points}",
            "most_common_stochastic_action": analysis.most_common_action(fin_sto)[
                "most_common_name"
            ],
        },
    }
