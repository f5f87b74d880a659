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
# # 02 - Identification of any MJCF chain
#
# The sheet's three hand-derived Spinbot features are one model. Here the joint-torque
# regressor comes from the MJCF itself (Pinocchio's recursive algorithm, vectorised), is
# reduced to its identifiable base parameters, and fitted by ordinary, weighted and
# physically consistent least squares, and by a rigid-body + Gaussian-process hybrid.
# Finally an optimised Fourier excitation is compared with random point-to-point data.

# %%
import os
import warnings
from pathlib import Path

import numpy as np
from IPython.display import Image, display

from robolearn.identification import (
    OLS,
    WLS,
    HybridGP,
    PhysicalLS,
    TorqueRegressor,
    base_parameters,
    nmse,
    random_states,
)
from robolearn.identification.excitation import optimize_excitation, track
from robolearn.identification.study import plot_study, sample_size_study
from robolearn.simulate import Noise, SimulationConfig, simulate

QUICK = os.environ.get("ROBOLEARN_QUICK") == "1"
OUT = Path(os.environ.get("ROBOLEARN_OUT", "notebook_output")) / "02_identification"
OUT.mkdir(parents=True, exist_ok=True)
N = 1000 if QUICK else 5000

# %% [markdown]
# ## The regressor reproduces MuJoCo's inverse dynamics
# `Y(q, dq, ddq) pi` with the model's own parameters equals `mj_inverse`.

# %%
for model in ("spinbot", "pend2d"):
    reg = TorqueRegressor(model)
    q, dq, ddq = random_states(reg.robot, 200, 0)
    err = np.abs(reg(q, dq, ddq) @ reg.true_parameters() - reg.robot.mj_inverse(q, dq, ddq)).max()
    print(f"{model}: {reg.n_parameters} standard parameters, max |Y pi - mj_inverse| = {err:.1e}")
    assert err < 1e-8, err

# %% [markdown]
# ## Base parameters: what the joint torques can tell apart

# %%
for model in ("spinbot", "pend2d"):
    base = base_parameters(TorqueRegressor(model))
    print(f"{model}: {base.n_standard} -> {base.n_base} base parameters")
    for name in base.names:
        print("   ", name)

# %% [markdown]
# ## Estimators on simulated pendulum data with friction
# The simulation has viscous and Coulomb joint friction. OLS, WLS and the physically
# consistent fit know nothing of it; "OLS + friction columns" has exactly the model class
# of the simulation; the hybrid adds a Gaussian-process model of the rigid-body model's
# residuals (sparse predictor over all training samples). Each is scored on its training
# data and on a held-out trajectory.

# %%
friction = {"viscous": 0.5, "coulomb": 0.3}
train = simulate("pend2d", SimulationConfig(N, seed=1, noise=Noise(u=0.05), **friction))
test = simulate("pend2d", SimulationConfig(1000, seed=2, **friction))
estimators = {
    "OLS": OLS("pend2d"),
    "WLS": WLS("pend2d"),
    "physical (SDP, CLARABEL)": PhysicalLS("pend2d", solver="CLARABEL"),
    "OLS + friction columns": OLS("pend2d", viscous=True, coulomb=True),
    "hybrid RBD + GP": HybridGP("pend2d", n_subset=150 if QUICK else 300,
                                n_inducing=200 if QUICK else 500),
}
scores = {}
for name, est in estimators.items():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        est.fit(train.X, train.u)
    scores[name] = {"train": nmse(train.u, est.predict(train.X)),
                    "held-out": nmse(test.u, est.predict(test.X))}
    print(f"{name:26s} nMSE per joint: training {np.round(scores[name]['train'], 6)}, "
          f"held-out {np.round(scores[name]['held-out'], 6)}")

# %% [markdown]
# What the numbers show:
#
# * The model with friction columns is the best on held-out data by orders of
#   magnitude: when the missing physics is known, adding it as regressor columns wins.
# * On its *training* data the hybrid's GP absorbs the friction, and its nMSE falls far
#   below OLS's.
# * On the held-out trajectory that advantage does not carry over everywhere: on at least
#   one joint the hybrid's held-out nMSE, relative to OLS's, is many times its training
#   ratio (printed below; which joints depends on the GP's subset size, quick or full).
#   The GP learned the residual near the training states, and the held-out motion visits
#   others. A GP residual helps when test motions stay close to
#   the training data; it is no substitute for the physics.
#
# The next cell checks each statement on the numbers above.

# %%
ols, fric, hyb = scores["OLS"], scores["OLS + friction columns"], scores["hybrid RBD + GP"]
print("friction columns best held-out on every joint:",
      all(bool(np.all(fric["held-out"] <= s["held-out"])) for s in scores.values()))
print("hybrid / OLS training nMSE per joint:", np.round(hyb["train"] / ols["train"], 3))
print("hybrid / OLS held-out nMSE per joint:", np.round(hyb["held-out"] / ols["held-out"], 3),
      "-> held-out ratio / training ratio:",
      np.round((hyb["held-out"] / ols["held-out"]) / (hyb["train"] / ols["train"]), 1))
assert all(bool(np.all(fric["held-out"] <= s["held-out"])) for s in scores.values())
assert np.all(hyb["train"] < ols["train"])
assert np.any(hyb["held-out"] / ols["held-out"] > 5 * hyb["train"] / ols["train"])

# %% [markdown]
# ## Excitation design
# Fourier coefficients minimising the base regressor's condition number within the
# joint, velocity and acceleration limits; the trajectory is then tracked in MuJoCo.

# %%
exc = optimize_excitation("pend2d", n_starts=1, max_iter=20 if QUICK else 100)
print(f"condition number: best random start {exc.initial_condition_number:.3g}, "
      f"optimised {exc.condition_number:.3g}")
assert exc.condition_number <= exc.initial_condition_number
print("limits:", exc.limits.to_dict())
ds = track("pend2d", exc.trajectory, 1000)
print("tracked: |q| max", np.abs(ds.q).max(0).round(3), " |dq| max", np.abs(ds.dq).max(0).round(2))

# %%
study = sample_size_study("pend2d", (250, 1000) if QUICK else (250, 500, 1000, 2000, 5000),
                          repeats=2 if QUICK else 5, n_test=300 if QUICK else 2000, excitation=exc)
table = study.table()
print(table["title"])
print(" | ".join(table["header"]))
for row in table["rows"]:
    print(" | ".join(f"{v:.3g}" for v in row))
paths = plot_study(study, OUT, "excitation_study_pend2d")
for path in paths:
    print("saved", path)
    if str(path).endswith(".png"):
        display(Image(filename=str(path)))
