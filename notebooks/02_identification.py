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
from robolearn.simulate import Noise, simulate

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
# The rigid-body model knows nothing of the joint friction; the hybrid's GP learns it
# from the residuals (sparse predictor over all training samples).

# %%
friction = {"viscous": 0.5, "coulomb": 0.3}
train = simulate("pend2d", N, seed=1, noise=Noise(u=0.05), **friction)
test = simulate("pend2d", 1000, seed=2, **friction)
estimators = {
    "OLS": OLS("pend2d"),
    "WLS": WLS("pend2d"),
    "physical (SDP, CLARABEL)": PhysicalLS("pend2d", solver="CLARABEL"),
    "OLS + friction columns": OLS("pend2d", viscous=True, coulomb=True),
    "hybrid RBD + GP": HybridGP("pend2d", n_subset=150 if QUICK else 300,
                                n_inducing=200 if QUICK else 500),
}
for name, est in estimators.items():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        est.fit(train.X, train.u)
    print(f"{name:26s} held-out nMSE per joint: {np.round(nmse(test.u, est.predict(test.X)), 6)}")

# %% [markdown]
# ## Excitation design
# Fourier coefficients minimising the base regressor's condition number within the
# joint, velocity and acceleration limits; the trajectory is then tracked in MuJoCo.

# %%
exc = optimize_excitation("pend2d", n_starts=1, max_iter=20 if QUICK else 100)
print(f"condition number: best random start {exc.initial_condition_number:.3g}, "
      f"optimised {exc.condition_number:.3g}")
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
print("wrote", *paths)
