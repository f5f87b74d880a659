"""Spinbot torque data sets, recorded as the course did (PD + gravity compensation)."""

from __future__ import annotations

import numpy as np

from robolearn.dataset import TorqueDataset
from robolearn.simulate import Noise, simulate
from robolearn.spinbot.model import M1, M2, WORKSPACE, G, spinbot_spec


def simulate_spinbot(
    n_samples: int = 1000,
    *,
    rate: float = 500.0,
    seed: int | np.random.Generator = 0,
    m1: float = M1,
    m2: float = M2,
    g: float = G,
    noise: Noise | None = None,
    viscous=0.0,
    coulomb=0.0,
    estimate_derivatives: bool = False,
    **kwargs,
) -> TorqueDataset:
    """Simulated Spinbot data set; see :func:`robolearn.simulate.simulate` for the options.

    Targets are drawn in :data:`robolearn.spinbot.model.WORKSPACE`; joint names are
    ``q1, q2, q3`` with units m, rad, m (forces N, Nm, N).
    """
    kwargs.setdefault("workspace", WORKSPACE)
    return simulate(
        spinbot_spec(m1, m2, g),
        n_samples,
        rate=rate,
        seed=seed,
        noise=noise,
        viscous=viscous,
        coulomb=coulomb,
        estimate_derivatives=estimate_derivatives,
        **kwargs,
    )
