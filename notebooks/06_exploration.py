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
# # Exploration strategies: step-based versus episode-based
#
# The ball-throwing arm (course profile, simulated in MuJoCo) learns its 10 DMP
# weights in two ways, from the same number of episodes per iteration:
#
# * **episode-based** exploration perturbs the weights once per episode,
#   `theta ~ N(mu, 10^2 I)`, and uses the parameter-space likelihood ratio with the
#   mean baseline (the course's estimator);
# * **step-based** exploration throws the mean weights with Gaussian **torque**
#   noise at each of the 99 control steps and uses the per-step score of the
#   Gaussian policy around the PD law, `M_t^T eps_t / sigma_u^2` (closed form: the
#   PD mean torque is linear in theta), either as REINFORCE or as G(PO)MDP with
#   reward-to-go.
#
# With `ROBOLEARN_QUICK=1` everything runs in a reduced setting; files go to
# `$ROBOLEARN_OUT` (default `notebook_output/`).

# %%
import os
from pathlib import Path

import numpy as np
from IPython.display import Image, display

from robolearn.exploration import (
    StepBasedThrow,
    gradient_variance,
    match_noise,
    step_gradient,
    true_gradient,
)
from robolearn.throw import ThrowEnv

QUICK = os.environ.get("ROBOLEARN_QUICK") == "1"
OUT = Path(os.environ.get("ROBOLEARN_OUT", "notebook_output")) / "06_exploration"
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## Noisy throws in MuJoCo
# A torque `eps_t` added to the PD law is a PD-target offset of `eps_t / Kp`, so a
# batch of noisy episodes is one native `mujoco.rollout` call. With zero noise the
# returns are `ThrowEnv`'s.

# %%
env, sb = ThrowEnv("course"), StepBasedThrow("course")
theta = np.random.default_rng(0).normal(0, 80, 10)
noisefree = sb.simulate(theta, np.zeros((1, sb.n_steps, 2))).rewards[0]
print("noise-free:", noisefree, " ThrowEnv:", env.reward(theta))
assert np.isclose(noisefree, env.reward(theta), rtol=1e-9)
batch = sb.sample(theta, 5.0, rng=1, n=200)
print(f"sigma_u = 5 N m: mean return {batch.rewards.mean():.1f}, std {batch.rewards.std():.1f}")

# %% [markdown]
# ## Matching the noise levels
# sigma_u is chosen to spread the ball's final position as much as sigma_theta = 10.

# %%
noise = match_noise(10.0, episodes=500 if QUICK else 2000)
noise

# %% [markdown]
# ## One batch of 25 episodes: the gradient estimates

# %%
grad = true_gradient(np.zeros(10))
rng = np.random.default_rng(2)
nb = sb.sample(np.zeros(10), noise["sigma_u"], rng, 25)
scores = sb.scores(nb.noise, noise["sigma_u"])
for name in ("reinforce", "gpomdp"):
    g = step_gradient(name, scores, nb.step_rewards)
    print(name, "cosine to the finite-difference gradient:",
          round(float(g @ grad / np.linalg.norm(g) / np.linalg.norm(grad)), 3))

# %% [markdown]
# ## Gradient variance over independent batches

# %%
batches = 20 if QUICK else 150
rows = gradient_variance("episode", np.zeros(10), 10.0, batches=batches, reference=grad)
rows += gradient_variance("step", np.zeros(10), noise["sigma_u"], batches=batches, reference=grad)
for r in rows:
    print(f"{r['method']:9s} tr Cov / ||grad||^2 = {r['relative_variance']:8.3g}   "
          f"E cos = {r['cosine']:.3f} ± {1.96 * r['cosine_se']:.3f}")
episode_rv = min(r["relative_variance"] for r in rows if r["method"] == "episode")
step_rv = min(r["relative_variance"] for r in rows if r["method"] != "episode")
assert episode_rv < step_rv  # the episode-based estimate is the less noisy one here

# %% [markdown]
# ## The whole comparison: learning curves and the variance sweep

# %%
from robolearn.exploration.compare import run_comparison
from robolearn.exploration.report import report

res = report(run_comparison(quick=QUICK), OUT)
for sentence in res["summary"]:
    print("-", sentence)
for f in res["figures"]:
    print("saved", f["path"])
    display(Image(filename=str(f["path"])))
