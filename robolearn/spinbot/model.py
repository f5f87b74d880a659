"""The Spinbot model: MJCF variants, the matching Pinocchio model, and the closed form.

This module is the one home of the Spinbot's true parameters (:data:`M1`, :data:`M2`,
:data:`G`, together :data:`TRUTH`); MuJoCo and Pinocchio are imported where used, so the
constants cost nothing to import.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from robolearn import validate
from robolearn.assets import model_path
from robolearn.errors import ParameterError

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "FORCE_UNITS",
    "M1",
    "M2",
    "TRUTH",
    "UNITS",
    "WORKSPACE",
    "G",
    "check_parameters",
    "closed_form_torques",
    "pinocchio_model",
    "spinbot_model",
    "spinbot_spec",
]

#: The true masses (kg) and gravity (m/s^2), as written in ``models/spinbot.xml``: the defaults
#: of every Spinbot variant, simulation and CLI option.
M1 = 0.5
M2 = 1.5
G = 9.81
#: The same values by name, as the sheet's fit reports them (``physical_``).
TRUTH = {"m1": M1, "m2": M2, "g": G}

#: Per-joint target box of the generated movements: q1 [m], q2 [rad], q3 [m].
#: The course recording stayed in q1 0..0.2 m, q2 0.2..0.35 rad, q3 0.5..0.7 m.
WORKSPACE = np.array([[0.0, 0.25], [-1.0, 1.0], [0.3, 0.8]])

UNITS = ("m", "rad", "m")
FORCE_UNITS = ("N", "Nm", "N")


def check_parameters(m1: float, m2: float, g: float) -> None:
    """Masses must be positive (MuJoCo needs positive mass), g finite and >= 0."""
    for name, value in (("m1", m1), ("m2", m2)):
        if not np.isfinite(value) or value <= 0:
            raise ParameterError(name, f"must be a positive mass in kg, got {value}")
    if not np.isfinite(g) or g < 0:
        raise ParameterError("g", f"must be a finite gravity >= 0 in m/s^2, got {g}")


def spinbot_spec(m1: float = M1, m2: float = M2, g: float = G) -> mujoco.MjSpec:
    """``models/spinbot.xml`` as an editable spec with the given masses and gravity."""
    from robolearn.mjcf import load_spec

    check_parameters(m1, m2, g)
    spec = load_spec("spinbot")
    spec.body("carriage").mass = float(m1)
    spec.body("arm").mass = float(m2)
    spec.option.gravity = [0.0, 0.0, -float(g)]
    return spec


def spinbot_model(m1: float = M1, m2: float = M2, g: float = G) -> mujoco.MjModel:
    """Compiled MuJoCo model of a Spinbot variant."""
    from robolearn.mjcf import compile_spec

    return compile_spec(spinbot_spec(m1, m2, g), "spinbot")


def pinocchio_model(m1: float = M1, m2: float = M2, g: float = G):
    """Pinocchio model of a Spinbot variant, parsed from the same MJCF file.

    ``pinocchio.buildModelFromMJCF`` reads ``models/spinbot.xml``; the two point
    masses and gravity are then set to the variant's values.
    """
    import pinocchio as pin

    check_parameters(m1, m2, g)
    model = pin.buildModelFromMJCF(str(model_path("spinbot")))
    for joint, mass in (("q1", m1), ("q3", m2)):
        inertia = model.inertias[model.getJointId(joint)]
        inertia.mass = float(mass)
        model.inertias[model.getJointId(joint)] = inertia
    model.gravity.linear = np.array([0.0, 0.0, -float(g)])
    return model


def closed_form_torques(
    q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, m1: float = M1, m2: float = M2, g: float = G
) -> np.ndarray:
    """The sheet's inverse dynamics, vectorised over samples: arrays (..., 3) -> (..., 3)."""
    q, dq, ddq = (validate.array(name, a, shape=(..., 3))
                  for name, a in (("q", q), ("dq", dq), ("ddq", ddq)))
    if not q.shape == dq.shape == ddq.shape:
        raise ParameterError("dq", f"q, dq and ddq differ in shape: {q.shape}, {dq.shape}, {ddq.shape}")
    m1, m2, g = (validate.finite(name, v) for name, v in (("m1", m1), ("m2", m2), ("g", g)))
    u1 = (m1 + m2) * (ddq[..., 0] + g)
    u2 = m2 * (2 * dq[..., 2] * dq[..., 1] * q[..., 2] + q[..., 2] ** 2 * ddq[..., 1])
    u3 = m2 * (ddq[..., 2] - q[..., 2] * dq[..., 1] ** 2)
    return np.stack([u1, u2, u3], axis=-1)
