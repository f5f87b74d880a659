# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Grid-world dynamic programming
#
# The course's 9 x 10 grid world: a robot collects rewards per cell (toy T = 1000, cat
# C = -3000, dirt D = 35, water W = -100, dangerous O = -1e5). Cells are (row, column)
# from 0, so the course's state "(9,4)" is (8, 3) here. `ROBOLEARN_QUICK=1` shortens the
# learning runs.

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, display

from robolearn import gridworld as gw
from robolearn.gridworld import analysis, model_free, plots
from robolearn.mdp import policy_iteration

QUICK = os.environ.get("ROBOLEARN_QUICK") == "1"
OUT = Path(os.environ.get("ROBOLEARN_OUT", "notebook_output")) / "03_gridworld"
OUT.mkdir(parents=True, exist_ok=True)


def show(fig, name):
    """Save ``fig`` as OUT/name.png and show that image inline (whatever the backend)."""
    path = OUT / f"{name}.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    display(Image(filename=str(path)))


world = gw.course_world()
print(world.to_text())

# %% [markdown]
# ## Finite horizon T = 15, deterministic (course Figure 2)

# %%
fin = gw.solve(world, horizon=15)
print(gw.policy_text(fin.policy))
print("tied cells:", fin.ties())
show(plots.course_figure(fin), "fig2_finite_T15_deterministic")

# %% [markdown]
# ## Infinite horizon, gamma = 0.8 (Figure 3) and the mesh plot
# Value iteration stops once `||V_{n+1} - V_n|| < eps (1 - gamma) / gamma`, which
# guarantees `||V - V*|| <= eps`; policy iteration gives the exact answer as a check.

# %%
inf = gw.solve(world, discount=0.8)
exact = gw.solve(world, discount=0.8, method="pi")
print("VI sweeps:", inf.iterations, " max |V_VI - V_PI| =",
      np.max(np.abs(inf.values - exact.values)))
assert np.max(np.abs(inf.values - exact.values)) <= 1e-6  # the stopping rule's guarantee (eps = 1e-6)
show(plots.course_figure(inf), "fig3_infinite_gamma0.8")
show(plots.plot_mesh(world, inf.values, clip=True), "mesh_gamma0.8")

# %% [markdown]
# ## Finite horizon T = 15, stochastic (Figure 4) and the most common action

# %%
sto = gw.solve(world, horizon=15, stochastic=True)
show(plots.course_figure(sto), "fig4_finite_T15_stochastic")
counts = analysis.most_common_action(sto)
print("most common action:", counts["most_common_name"], counts["reported"],
      "tied cells:", counts["tied_cells"])

# %% [markdown]
# ## When does the robot in (9,4) act differently?

# %%
for stochastic in (False, True):
    sw = analysis.horizon_sweep(world, (8, 3), 40, stochastic=stochastic)
    print("stochastic" if stochastic else "deterministic", "changes at T =", sw.change_points)

# %% [markdown]
# ## Paths and returns

# %%
path = analysis.greedy_path(fin, (8, 3))
print("greedy path:", path.cells, "return", path.total)
exact_ret = analysis.expected_return(sto, (4, 7))
mc = analysis.monte_carlo_return(sto, (4, 7), episodes=2000 if QUICK else 20000, seed=0)
print(f"stochastic T=15 from (4,7): exact {exact_ret:.1f}, Monte Carlo {mc[0]:.1f} +- {mc[1]:.1f}")
assert abs(mc[0] - exact_ret) < 5 * mc[1]  # Monte Carlo agrees within five standard errors

# %% [markdown]
# ## Model-free: Q-learning and TD(0) against value iteration

# %%
mdp = gw.transition_model(world)
ref = policy_iteration(mdp, 0.8)
episodes = 2000 if QUICK else 20000
q = model_free.q_learning(mdp, 0.8, ref.values, episodes=episodes, seed=0)
td = model_free.td0_linear(mdp, ref.policy, 0.8, model_free.one_hot_features(90),
                           ref.values, episodes=episodes, seed=0)
print("final relative errors:", q.errors[-1], td.errors[-1])
assert q.errors[-1] < q.errors[0] and td.errors[-1] < td.errors[0]
show(plots.plot_convergence(q.episodes, {"Q-learning": q.errors, "TD(0)": td.errors}), "model_free")
