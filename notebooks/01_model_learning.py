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

from robolearn.simulate import Noise, SimulationConfig
from robolearn.spinbot import (
    closed_form_torques,
    fit_sheet_model,
    pinocchio_model,
    simulate_spinbot,
    spinbot_model,
)
from robolearn.spinbot.evaluate import evaluate
from robolearn.spinbot.model import TRUTH

try:  # figures inline under Jupyter; plain `python` just saves them
    from IPython.display import Image, display
except ImportError:  # pragma: no cover
    Image = display = None

QUICK = os.environ.get("ROBOLEARN_QUICK") == "1"
OUT = Path(os.environ.get("ROBOLEARN_OUT", "notebook_output")) / "01_model_learning"
N = 500 if QUICK else 5000

# %% [markdown]
# ## The model: MuJoCo, Pinocchio and the closed form agree

# %%
model = spinbot_model()  # the true masses and gravity, robolearn.spinbot.model.TRUTH
data = mujoco.MjData(model)
rng = np.random.default_rng(0)
q, dq, ddq = np.array([0.1, 0.4, 0.6]), rng.normal(size=3), rng.normal(size=3)
data.qpos[:], data.qvel[:], data.qacc[:] = q, dq, ddq
mujoco.mj_inverse(model, data)
pm = pinocchio_model()
print("MuJoCo     ", data.qfrc_inverse)
print("Pinocchio  ", pin.rnea(pm, pm.createData(), q, dq, ddq))
print("closed form", closed_form_torques(q, dq, ddq))
assert np.allclose(data.qfrc_inverse, closed_form_torques(q, dq, ddq), atol=1e-8)
assert np.allclose(pin.rnea(pm, pm.createData(), q, dq, ddq), closed_form_torques(q, dq, ddq), atol=1e-8)

# %% [markdown]
# ## A simulated data set: PD control with gravity compensation at 500 Hz
# Three fits of the same motion: noise-free, noise on the torques only, and the noise
# of a real rig, which also disturbs the measured positions, velocities and, above all,
# accelerations. The truth is m1 = 0.5 kg, m2 = 1.5 kg, g = 9.81 m/s^2.

# %%
datasets = {
    "noise-free": simulate_spinbot(SimulationConfig(N, seed=1)),
    "torque noise (0.2)": simulate_spinbot(SimulationConfig(N, seed=1, noise=Noise(u=0.2))),
    "rig noise (q, dq, ddq 0.5, u)": simulate_spinbot(
        SimulationConfig(N, seed=1, noise=Noise(q=1e-4, dq=1e-2, ddq=0.5, u=0.2))),
}
fits = {name: fit_sheet_model(ds) for name, ds in datasets.items()}
covers = {}
for name, fit in fits.items():
    estimate = {k: round(float(v), 3) for k, v in fit.physical_.items()}
    if name == "noise-free":  # zero-width intervals: compare the estimate itself
        error = max(abs(float(fit.physical_[k]) - TRUTH[k]) for k in TRUTH)
        print(f"{name:30s}", estimate, f" largest error {error:.1e}")
        assert error < 1e-6, error
        continue
    ci = fit.confidence_intervals()
    covers[name] = all(ci[k][0] <= TRUTH[k] <= ci[k][1] for k in TRUTH)
    print(f"{name:30s}", estimate, " 95% intervals contain the truth:", covers[name])
noisy = datasets["rig noise (q, dq, ddq 0.5, u)"]
fit_noisy = fits["rig noise (q, dq, ddq 0.5, u)"]

# %% [markdown]
# Noise-free data give the truth to rounding, and torque noise alone leaves the
# estimate unbiased: its 95% intervals contain the true values. With the rig's noise
# the estimate is far off (g well above 9.81, m1 too small or negative) and the
# intervals miss the truth. The acceleration noise is noise *in the features*
# (errors in variables): least squares then shrinks the coefficient of ddq1, theta1 =
# m1 + m2, so g = theta3 / theta1 rises, and the intervals, which model noise in the
# torques only, cannot account for it. Better accelerations (filtered, or
# estimated from the encoder signal with `--estimate-derivatives`) are the remedy, not a
# better torque sensor. The next cell checks these statements on the numbers.

# %%
print("torque-noise fit contains the truth:", covers["torque noise (0.2)"])
print("rig-noise fit: g =", round(float(fit_noisy.physical_["g"]), 2), "m/s^2, contains the truth:",
      covers["rig noise (q, dq, ddq 0.5, u)"])
assert covers["torque noise (0.2)"] and not covers["rig noise (q, dq, ddq 0.5, u)"]
assert fit_noisy.physical_["g"] > 9.81

# %% [markdown]
# ## Friction: the sheet's model no longer fits

# %%
rough = simulate_spinbot(SimulationConfig(N, seed=1, viscous=1.0, coulomb=0.5))
fit_rough = fit_sheet_model(rough)
print("nMSE with friction:", fit_rough.nmse_, "warnings:", fit_rough.violations_)

# %% [markdown]
# ## The course's own measurements
# On the real recording (shipped with the package) ordinary least squares gives a
# negative m1, which no physical robot has: the data are noisy and the sheet's model is
# incomplete. Notebook 02 (and `robolearn identify --method physical`) fits a physically
# consistent model instead.

# %%
from robolearn.spinbot import course_dataset

fit_course = fit_sheet_model(course_dataset())
print("theta =", np.round(fit_course.coef_, 4), "->", fit_course.physical_)
print("m1 =", round(float(fit_course.physical_["m1"]), 4), "kg; plausible:", fit_course.plausible_)
print("warnings:", fit_course.violations_)
assert fit_course.physical_["m1"] < 0 and not fit_course.plausible_

# %% [markdown]
# ## Figure 1: measured vs predicted torques, on training and held-out data
# The sheet's figure for the torque-noise data set: fitted on the first 70 % of the
# samples, predicted on the rest. The figures are saved under `$ROBOLEARN_OUT`.

# %%
data1 = datasets["torque noise (0.2)"]
split = int(0.7 * data1.n_samples)
train1, test1 = data1.subset(slice(0, split)), data1.subset(slice(split, None))
result = evaluate(train1, test1, fit_sheet_model(train1), OUT, test_start=split)
print("held-out nMSE per joint:", np.round(result["nmse_test"], 4))
for png in (p for p in result["figures"] if p.suffix == ".png"):
    print("saved", png)
    if display is not None:
        display(Image(filename=str(png)))
