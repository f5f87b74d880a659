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
# # 01 - Model learning on the Spinbot
#
# The Spinbot has three joints: q1 lifts everything along z, q2 spins the arm
# about z, q3 slides the end effector radially. Point mass m1 sits at joint 2,
# m2 at the end effector. Its inverse dynamics are linear in
# theta = [m1 + m2, m2, g (m1 + m2)]:
#
# u1 = (m1 + m2)(ddq1 + g),  u2 = m2 (2 dq3 dq2 q3 + q3^2 ddq2),  u3 = m2 (ddq3 - q3 dq2^2)
#
# This notebook builds the model, checks it against the closed form, simulates a
# data set the way the course recorded its own, fits theta by least squares and
# plots measured against predicted torques.

# %%
import os
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from robolearn.simulate import Noise
from robolearn.spinbot import (
    closed_form_torques,
    fit_sheet_model,
    pinocchio_model,
    simulate_spinbot,
    spinbot_model,
)
from robolearn.spinbot.evaluate import evaluate

QUICK = os.environ.get("ROBOLEARN_QUICK") == "1"
OUT = Path(os.environ.get("ROBOLEARN_OUT", "notebook_output")) / "01_model_learning"
N = 500 if QUICK else 5000

# %% [markdown]
# ## The model: MuJoCo, Pinocchio and the closed form agree

# %%
model = spinbot_model(m1=0.5, m2=1.5, g=9.81)
data = mujoco.MjData(model)
rng = np.random.default_rng(0)
q, dq, ddq = np.array([0.1, 0.4, 0.6]), rng.normal(size=3), rng.normal(size=3)
data.qpos[:], data.qvel[:], data.qacc[:] = q, dq, ddq
mujoco.mj_inverse(model, data)
pm = pinocchio_model()
print("MuJoCo     ", data.qfrc_inverse)
print("Pinocchio  ", pin.rnea(pm, pm.createData(), q, dq, ddq))
print("closed form", closed_form_torques(q, dq, ddq))

# %% [markdown]
# ## A simulated data set: PD control with gravity compensation at 500 Hz

# %%
clean = simulate_spinbot(N, seed=1)
noisy = simulate_spinbot(N, seed=1, noise=Noise(q=1e-4, dq=1e-2, ddq=0.5, u=0.2))
fit_clean = fit_sheet_model(clean)
fit_noisy = fit_sheet_model(noisy)
print("noise-free:", {k: round(v, 6) for k, v in fit_clean.physical.items()})
print("noisy:     ", {k: round(v, 4) for k, v in fit_noisy.physical.items()})
print("95% CI (noisy):", {k: tuple(round(x, 4) for x in v)
                          for k, v in fit_noisy.confidence_intervals().items()})

# %% [markdown]
# ## Friction: the sheet's model no longer fits

# %%
rough = simulate_spinbot(N, seed=1, viscous=1.0, coulomb=0.5)
fit_rough = fit_sheet_model(rough)
print("nMSE with friction:", fit_rough.nmse, "warnings:", fit_rough.warnings)

# %% [markdown]
# ## The course's own measurements
# On the real recording (shipped with the package) ordinary least squares gives a
# negative m1: the data are noisy and the model is incomplete. The physically
# consistent estimator of `robolearn.identification` fixes that.

# %%
from robolearn.spinbot import course_dataset

fit_course = fit_sheet_model(course_dataset())
print("theta =", np.round(fit_course.theta, 4), "->", fit_course.physical)
print("warnings:", fit_course.warnings)

# %% [markdown]
# ## Figure 1: measured vs predicted torques, on training and held-out data

# %%
split = int(0.7 * noisy.n_samples)
result = evaluate(noisy.subset(slice(0, split)), noisy.subset(slice(split, None)),
                  fit_sheet_model(noisy.subset(slice(0, split))), OUT)
print("held-out nMSE:", result["nmse_test"])
print("figures:", [str(p) for p in result["figures"] if p.suffix == ".png"])
