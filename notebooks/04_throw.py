# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 04 - The ball-throwing pendulum in MuJoCo
#
# A planar 2-link arm, each joint driven by a DMP with five basis functions
# (10 parameters theta), throws a ball released at 0.5 s toward the target (2, 1).
# `robolearn.throw.ThrowEnv` simulates it in MuJoCo, batched through
# `mujoco.rollout`, in two profiles:
#
# * `course` - exactly the course's numpy simulation (unit-inertia joints, no gravity
#   on the arm, explicit-Euler ball flight under g = 10); theta = 0 scores -210403.84;
# * `physical` - 1 m / 1 kg rods, gravity 9.81, a 0.1 kg ball rigidly part of link 2
#   until the release, native gravity compensation.
#
# `ROBOLEARN_QUICK=1` shrinks the sweeps so the notebook runs in seconds.

# %%
import os
import time

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, display

from robolearn import dmp
from robolearn.throw import ThrowEnv

QUICK = os.environ.get("ROBOLEARN_QUICK") == "1"
OUT = os.path.join(os.environ.get("ROBOLEARN_OUT", "notebook_output"), "04_throw")
os.makedirs(OUT, exist_ok=True)
rng = np.random.default_rng(0)

# %% [markdown]
# ## DMP reference trajectories
# The course DMP is linear in its weights, so a batch of (B, 10) parameter vectors
# becomes (B, 100, 2) desired angles and velocities in one matrix product.

# %%
thetas = rng.normal(scale=300.0, size=(4, 10))
traj = dmp.trajectories(thetas)
print("q shape", traj.q.shape, " max |fast - literal recursion|:",
      float(np.abs(traj.q - dmp.integrate(thetas).q).max()))
assert np.allclose(traj.q, dmp.integrate(thetas).q, atol=1e-9)
t = dmp.COURSE_DMP.time
fig, axes = plt.subplots(1, 2, figsize=(9, 3.2), sharex=True)
for k in range(len(thetas)):
    for j, ax in enumerate(axes):
        ax.plot(t, traj.q[k, :, j], label=f"theta #{k}")
for j, ax in enumerate(axes):
    ax.set_title(f"joint {j + 1} desired angle")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("angle (rad)")
axes[0].legend(fontsize=7)
fig.tight_layout()
fig.savefig(f"{OUT}/dmp.png", dpi=150)
plt.close(fig)
display(Image(filename=f"{OUT}/dmp.png"))

# %% [markdown]
# ## Rewards: the course reference and a batch

# %%
course = ThrowEnv("course")
print("theta = 0:", round(course.reward(np.zeros(10)), 2), "(course: -210403.84)")
assert round(course.reward(np.zeros(10)), 2) == -210403.84
batch = course.evaluate(rng.normal(scale=300.0, size=(25, 10)))
print(f"batch of 25: best reward {batch.rewards.max():.1f}, diverged {batch.diverged.sum()}")

# %% [markdown]
# ## One throw in detail, both profiles

# %%
theta = np.array([300.0, 100.0, -200.0, 500.0, 200.0, -300.0, 400.0, 100.0, 0.0, -100.0])
physical = ThrowEnv("physical")
fig, ax = plt.subplots(figsize=(5.5, 4.5))
for env, style in ((course, "-"), (physical, "--")):
    r = env.rollout(theta)
    print(f"{env.profile.name:9s} reward {r.reward:12.1f}  ball at {np.round(r.ball_final, 3)}")
    ax.plot(*r.ball_pos.T, style, label=f"ball, {env.profile.name}")
    ax.plot(*r.ee_pos.T, style, alpha=0.5, label=f"end effector, {env.profile.name}")
ax.plot(2.0, 1.0, "r*", ms=14, label="target")
ax.set_xlabel("x (m)")
ax.set_ylabel("z (m)")
ax.set_title("Ball and end-effector paths")
ax.axis("equal")
ax.legend(fontsize=7)
fig.tight_layout()
fig.savefig(f"{OUT}/paths.png", dpi=150)
plt.close(fig)
display(Image(filename=f"{OUT}/paths.png"))

# %% [markdown]
# ## Throughput: batched rewards per episode

# %%
for b in (25,) if QUICK else (25, 250, 1000):
    th = rng.normal(scale=100.0, size=(b, 10))
    course.rewards(th)
    reps = 3 if QUICK else 10
    t0 = time.perf_counter()
    for _ in range(reps):
        course.rewards(th)
    print(f"B={b:5d}: {(time.perf_counter() - t0) / (reps * b) * 1e6:7.1f} us per episode")

# %% [markdown]
# ## A random search on the course profile
# Not the course's policy-search algorithms (see the policy-search strand), just a
# sanity check that better parameters are found by sampling around the best so far.

# %%
best = np.zeros(10)
best_r = course.reward(best)
history = [best_r]
for _ in range(5 if QUICK else 40):
    cands = best + rng.normal(scale=100.0, size=(25, 10))
    rew = course.rewards(cands)
    if rew.max() > best_r:
        best, best_r = cands[rew.argmax()], float(rew.max())
    history.append(best_r)
print(f"random search: {history[0]:.1f} -> {history[-1]:.1f}")
assert np.all(np.diff(history) >= 0)  # keeps the best so far

# %% [markdown]
# ## Step-based environments
# The same task step by step: Gymnasium (`ThrowStepEnv`) and dm_control (`dmc.load`).

# %%
from robolearn.throw.render import gl_backend

# dm_control picks its GL backend when imported and, left alone, tries GLFW first (a
# window system), which warns on a headless machine. Hand it the backend that works.
os.environ.setdefault("MUJOCO_GL", gl_backend() or "disable")
from robolearn.throw import dmc
from robolearn.throw.gym_env import ThrowStepEnv

env = ThrowStepEnv("course", base_theta=best)
obs, _ = env.reset(seed=0)
total = sum(env.step(np.zeros(2))[1] for _ in range(99))
print(f"Gymnasium step env, zero offsets: {total:.1f} (episodic {best_r:.1f})")
denv = dmc.load("throw_offset", profile="course", base_theta=best)
ts = denv.reset()
ret = 0.0
while not ts.last():
    ts = denv.step(np.zeros(2))
    ret += ts.reward
print(f"dm_control return: {ret:.1f}")
assert np.isclose(total, best_r, rtol=1e-6) and np.isclose(ret, best_r, rtol=1e-6)

# %% [markdown]
# ## Filmstrip (needs a headless GL backend: EGL or OSMesa)

# %%
from robolearn.throw.render import RenderError, filmstrip

try:
    path = filmstrip(best, "course", f"{OUT}/filmstrip.png",
                     height=120 if QUICK else 240, width=160 if QUICK else 320)
    print("wrote", path)
    display(Image(filename=str(path)))
except RenderError as exc:
    print("no rendering:", exc)
