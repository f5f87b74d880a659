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
# # Policy search for the ball throw
#
# The upper-level policy is a Gaussian N(mu, diag sigma^2) over the 10 DMP weights of
# the throwing arm. Each iteration samples episodes, evaluates them in MuJoCo (batched)
# and updates (mu, sigma). We reproduce the course's policy-gradient experiments and
# compare with the natural gradient, EM and CMA-ES. `ROBOLEARN_QUICK=1` runs a
# reduced setting.

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, display

from robolearn.policy_search import Quadratic, RunConfig, make_method, run_experiment
from robolearn.policy_search.plots import draw_curves

QUICK = os.environ.get("ROBOLEARN_QUICK") == "1"
TRIALS, ITERATIONS = (4, 60) if QUICK else (10, 100)
OUT = Path(os.environ.get("ROBOLEARN_OUT", "notebook_output"))
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The ask/tell interface on a quadratic
# Every method samples parameter vectors (`ask`) and learns from their returns (`tell`).

# %%
q = Quadratic(center=np.full(4, 3.0))
for name in ["pg", "natural", "em", "cma"]:
    m = make_method(name, dim=4, samples=20, sigma0=1.0, alpha=0.05, learn_sigma=name != "em",
                    epsilon=0.5, seed=0)
    for _ in range(60):
        th = m.ask()
        m.tell(th, q(th))
    print(f"{name:8s} mean {np.round(m.mean, 2)}  distance to optimum "
          f"{np.linalg.norm(m.mean - 3):.3f}")
    assert np.linalg.norm(m.mean - 3) < np.linalg.norm(np.zeros(4) - 3)  # every method moved closer

# %% [markdown]
# ## The course's experiments
# Mean baseline at alpha 0.1 and 0.4, no baseline, and a learned (log) sigma.

# %%
budget = {"trials": TRIALS, "iterations": ITERATIONS}
configs = {
    "no baseline, alpha 0.1": RunConfig(baseline="none", alpha=0.1, **budget),
    "mean baseline, alpha 0.1": RunConfig(alpha=0.1, **budget),
    "mean baseline, alpha 0.4": RunConfig(alpha=0.4, **budget),
    "learned sigma, alpha 0.4": RunConfig(alpha=0.4, learn_sigma=True, sigma_min=0.1, **budget),
}
results = {}
for label, cfg in configs.items():
    results[label] = run_experiment(cfg)
    s = results[label]
    # A diverged trial has no final return: the statistics are over the finite trials,
    # with the count of diverged ones beside them.
    print(f"{label:26s} final {s['final_mean_return_finite']:10.4g}  CI "
          f"{np.round(s['final_ci95_finite'], 1)} over {s['finite_trials']} finite trials, "
          f"{s['diverged_trials']} of {TRIALS} diverged  ({s['wall_seconds']:.1f} s)")

# %%
fig, ax = plt.subplots(figsize=(7, 4.4))
draw_curves(ax, [(k, v["arrays"]["mean_returns"]) for k, v in results.items()], symlog=True)
ax.set_title("Policy gradient on the course throw (mean and 95% band over trials)")
fig.savefig(OUT / "05_policy_search_curves.png", dpi=100, bbox_inches="tight")  # legend right of the axes
plt.close(fig)
display(Image(filename=str(OUT / "05_policy_search_curves.png")))

# %% [markdown]
# Reading the curves: each line printed above gives a configuration's final mean return
# and its 95% interval over the trials. In the course's setting (10 trials x 100
# iterations, as `robolearn reproduce` runs it) the report shows: without a baseline
# some trials diverge (Figure 5 gives the rate over 30 trials and three seeds, beside
# the mean baseline's); with the mean baseline alpha 0.1 learns steadily and
# alpha 0.4 faster, up to a plateau near -60 that the fixed sigma = 10 sets; learning
# sigma goes past that plateau (Figure 8). A reduced run (`ROBOLEARN_QUICK=1`: 4 trials
# x 60 iterations) is too short for the divergence (it needs more trials: the report runs
# 30 over three seeds); the next cell prints the divergence counts and checks that the
# larger step and the learned sigma win in this run too.

# %%
final = {k: v["final_mean_return_finite"] for k, v in results.items()}
diverged = {k: v["diverged_trials"] for k, v in results.items()}
print(f"no baseline: diverged in {diverged['no baseline, alpha 0.1']} of {TRIALS} trials, "
      f"mean baseline: {diverged['mean baseline, alpha 0.1']} of {TRIALS}")
alpha = final["mean baseline, alpha 0.4"] > final["mean baseline, alpha 0.1"]
sigma = final["learned sigma, alpha 0.4"] > final["mean baseline, alpha 0.4"]
print("alpha 0.4 beats alpha 0.1 (mean baseline, finite trials):", alpha)
print("learned sigma beats fixed sigma at alpha 0.4 (finite trials):", sigma)
assert all(np.isfinite(v) for k, v in final.items() if k != "no baseline, alpha 0.1")
assert diverged["mean baseline, alpha 0.1"] == 0 and alpha and sigma

# %% [markdown]
# The best throw found:

# %%
best = results["learned sigma, alpha 0.4"]
print("best theta", np.round(best["best_theta"], 1), "return", round(best["best_theta_return"], 2))
