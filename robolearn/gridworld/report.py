"""Reproduce the course's grid-world figures and answers in one call."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robolearn import report as rp
from robolearn.figures import save_figure
from robolearn.gridworld import analysis, model_free, plots
from robolearn.gridworld.solver import solve
from robolearn.gridworld.world import ACTION_NAMES, course_world, transition_model
from robolearn.mdp import policy_iteration
from robolearn.report import Options, Part
from robolearn.settings import Settings

__all__ = ["COURSE_STATE", "MC_START", "SETTINGS", "TITLE", "course_results", "part", "parts"]

TITLE = "Grid world: dynamic programming"
#: The course's state "(9,4)" (1-based) in 0-based (row, column).
COURSE_STATE = (8, 3)
#: Start cell of the Monte Carlo check (its stochastic T=15 return has real variance).
MC_START = (4, 7)
#: Longest horizon of the sweep, Monte Carlo episodes, Q-learning / TD(0) episodes.
SETTINGS = Settings(quick={"max_horizon": 25, "mc_episodes": 2_000, "episodes": 4_000},
                    full={"max_horizon": 40, "mc_episodes": 20_000, "episodes": 20_000})


def _k(value: float) -> str:
    """A value for a caption, as the cells label it (``-125k``, ``3.8k``, ``525``)."""
    return plots.value_label(float(value))


def _actions(names: list[int]) -> str:
    return " or ".join(ACTION_NAMES[a] for a in names)


def _horizon_answer(sw: analysis.HorizonSweep) -> str:
    """What the robot does for each run of horizons with the same optimal set, ties named."""
    runs, start = [], 1
    sets = [sorted(s) for s in sw.optimal_sets]
    for t in range(1, len(sets) + 1):
        if t == len(sets) or sets[t] != sets[start - 1]:
            opt = sets[start - 1]
            span = f"T = {start}" if t == start else f"T = {start}..{t}"
            what = _actions(opt) + (" (tied)" if len(opt) > 1 else "")
            runs.append(f"{span}: {what}")
            start = t + 1
    return "; ".join(runs)


def part(out_dir: Path, options: Options) -> Part:
    """The grid-world part of the report: Figures 2-4, the horizon analysis, model-free learning."""
    res = course_results(out_dir, quick=options.quick, seed=options.seed)
    fc, v15 = res["first_change"], res["values_T15"]
    mc, er, it = res["most_common_action"], res["expected_return"], res["iterations"]
    mf = res["model_free"]
    counts = ", ".join(f"{name} {n}" for name, n in zip(ACTION_NAMES, mc["reported"], strict=True))
    sweeps = res["horizon_sweep"]
    summary = [
        "The course world: 9 x 10 cells, rewards T 1000, C -3000, D 35, W -100, dangerous "
        "O -1e5 (passable), collected when an action starts; actions down, right, up, left, "
        "stay. Course state (9,4) is (8,3) in the 0-based indexing used here.",
        "**At which horizon does the robot in (9,4) act differently?** Optimal first actions "
        f"by horizon, ties shown as ties. Deterministic: {sweeps['deterministic']['answer']} "
        f"(V_15 = {v15['deterministic']:g}; the greedy T = 15 path returns "
        f"{res['greedy_path']['return']:g}). Stochastic: {sweeps['stochastic']['answer']} "
        f"(V_15 = {v15['stochastic']:g}). With the lowest-id tie rule the reported action "
        f"changes at T = {fc['deterministic']} (deterministic) and T = {fc['stochastic']} "
        "(stochastic).",
        f"**Most common action, stochastic model, T = 15:** {mc['most_common_name']} "
        f"(counts with the lowest-id tie rule: {counts}; {mc['tied_cells']} cells have tied "
        "actions, counted explicitly in the results).",
        f"Infinite horizon, gamma = 0.8: value iteration stops after {it['deterministic']} "
        f"sweeps (deterministic) and {it['stochastic']} (stochastic) with the sup-norm rule "
        f"||V_n+1 - V_n|| < eps (1 - gamma) / gamma, eps = 1e-6; policy iteration needs "
        f"{it['deterministic_pi']} and {it['stochastic_pi']} exact evaluations.",
        f"Expected return of the stochastic T = 15 policy from {tuple(er['start'])}: "
        f"{er['exact']:.2f} exactly; Monte Carlo over {er['episodes']} episodes (seed "
        f"{er['seed']}) {er['monte_carlo_mean']:.1f} +- {er['monte_carlo_stderr']:.1f} (one "
        "standard error; the -1e5 cells make the return heavy-tailed).",
        f"Model-free ({mf['episodes']} episodes): Q-learning reaches a relative sup-norm "
        f"error of {mf['q_learning_deterministic']:.1e} (deterministic) and "
        f"{mf['q_learning_stochastic']:.1e} (stochastic) against value iteration, TD(0) "
        f"{mf['td0_deterministic']:.1e} and {mf['td0_stochastic']:.1e}.",
    ]
    blocks = [rp.paragraph(s) for s in summary] + rp.figures(res.pop("figures"), base=out_dir)
    return Part(TITLE, blocks, res)


def course_results(out_dir: str | Path, quick: bool = False, seed: int = 0) -> dict:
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
    seed
        The Monte Carlo check uses ``seed``, Q-learning ``seed + 1``, TD(0) ``seed + 2``.

    Returns
    -------
    dict
        ``state``: the analysed cell ``[8, 3]`` (course "(9,4)");
        ``horizon_sweep``: per model (``deterministic``, ``stochastic``) the sweep dict of
        :meth:`HorizonSweep.to_dict` (``actions`` for T = 1..N, ``optimal_sets``,
        ``change_points``, ``set_change_points``, ``values``) plus ``answer``, the optimal
        sets by runs of horizons in words;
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
        png, pdf = save_figure(fig, out / stem)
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
        V = np.asarray(sol.at(None)[0], dtype=float)
        emit(plots.course_figure(sol, clip=False, title=f"{name}: {sol.describe()}"), stem,
             f"{name} of the course: values and optimal policy, {sol.describe()}. Each cell is "
             f"labelled with its value (from {_k(V.min())} to {_k(V.max())}); the colour scale is "
             f"symmetric-log, linear within +-{plots.LINTHRESH:g}, so that the dangerous cells, "
             "the dirt and the toy each read on it (the course clipped negative values at 0).")

    from robolearn.figures import new_figure

    fig = new_figure((13.0, 5.8))
    plots.plot_mesh(world, inf_det.values, fig.add_subplot(1, 2, 1, projection="3d"),
                    clip=True, title="V*, gamma=0.8, clipped at 0")
    plots.plot_mesh(world, inf_det.values, fig.add_subplot(1, 2, 2, projection="3d"),
                    clip=False, title="V*, gamma=0.8, unclipped (symlog height)")
    fig.tight_layout()
    V = np.asarray(inf_det.values, dtype=float)
    emit(fig, "gridworld_mesh_gamma0.8", "Mesh plot of the deterministic gamma=0.8 value "
         f"function: clipped at 0 on a linear axis (left, the course's picture) and unclipped on "
         f"a symmetric-log height axis (right; values from {_k(V.min())} to {_k(V.max())}, linear "
         f"within +-{plots.LINTHRESH:g}).")

    setting = SETTINGS.pick(quick)
    max_h = setting["max_horizon"]
    sweeps = {
        "deterministic": analysis.horizon_sweep(world, COURSE_STATE, max_h),
        "stochastic": analysis.horizon_sweep(world, COURSE_STATE, max_h, stochastic=True),
    }
    emit(plots.plot_horizon_sweep(sweeps), "gridworld_horizon_sweep",
         "Optimal first action of course state (9,4) for every horizon T: where the robot "
         "acts differently (hollow markers: tied optimal actions). Deterministic: "
         f"{_horizon_answer(sweeps['deterministic'])}. Stochastic: "
         f"{_horizon_answer(sweeps['stochastic'])}.")

    path = analysis.greedy_path(fin_det, COURSE_STATE)
    mc_episodes = setting["mc_episodes"]
    exact = analysis.expected_return(fin_sto, MC_START)
    mc_mean, mc_se = analysis.monte_carlo_return(fin_sto, MC_START, episodes=mc_episodes,
                                                 seed=seed)

    episodes = setting["episodes"]
    curves, final = {}, {}
    ep_axis = None
    for label, stochastic in (("deterministic", False), ("stochastic", True)):
        mdp = transition_model(world, stochastic)
        exact_pi = policy_iteration(mdp, 0.8)
        q = model_free.q_learning(mdp, 0.8, exact_pi.values, episodes=episodes, seed=seed + 1)
        td = model_free.td0_linear(mdp, exact_pi.policy, 0.8,
                                   model_free.one_hot_features(mdp.n_states), exact_pi.values,
                                   episodes=episodes, seed=seed + 2)
        curves[f"Q-learning, {label}"] = q.errors
        curves[f"TD(0) one-hot features, {label}"] = td.errors
        final[f"q_learning_{label}"] = float(q.errors[-1])
        final[f"td0_{label}"] = float(td.errors[-1])
        ep_axis = q.episodes
    final["episodes"] = episodes
    assert ep_axis is not None  # one run per model at least
    emit(plots.plot_convergence(ep_axis, curves,
                                title="Model-free learning vs. value iteration (gamma=0.8)"),
         "gridworld_model_free_convergence",
         "Relative sup-norm error of Q-learning (max_a Q) and TD(0) (evaluating the optimal "
         "policy) against V* from value iteration, gamma=0.8.")

    return {
        "state": list(COURSE_STATE),
        "horizon_sweep": {k: v.to_dict() | {"answer": _horizon_answer(v)} for k, v in sweeps.items()},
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
            "seed": seed,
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
        "model_free": final | {"seeds": {"q_learning": seed + 1, "td0": seed + 2}},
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


def parts(options: Options) -> list[rp.PartSpec]:
    """This strand's report part, its place and its gallery figures."""
    return [rp.PartSpec("gridworld", part, order=30, gallery=(
        ("gridworld_world.png", "The course grid world"),
        ("gridworld_fig2_finite_T15_deterministic.png", "Figure 2: T = 15, deterministic"),
        ("gridworld_fig3_infinite_gamma0.8.png", "Figure 3: infinite horizon, gamma = 0.8"),
        ("gridworld_fig4_finite_T15_stochastic.png", "Figure 4: T = 15, stochastic"),
        ("gridworld_mesh_gamma0.8.png", "Mesh plot of V, gamma = 0.8"),
        ("gridworld_horizon_sweep.png", "When the robot in (9,4) acts differently"),
        ("gridworld_model_free_convergence.png", "Q-learning and TD(0) converge to V*")))]
