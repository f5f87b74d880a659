"""Spinbot torque data sets, recorded as the course did (PD + gravity compensation)."""

from __future__ import annotations

import dataclasses

from robolearn.dataset import TorqueDataset
from robolearn.simulate.config import SimulationConfig
from robolearn.simulate.tracking import simulate
from robolearn.spinbot.model import M1, M2, WORKSPACE, G, spinbot_spec

__all__ = ["simulate_spinbot"]


def simulate_spinbot(
    config: SimulationConfig | None = None, *, m1: float = M1, m2: float = M2, g: float = G
) -> TorqueDataset:
    """Simulated Spinbot data set; see :func:`robolearn.simulate.simulate` for the run.

    ``config`` defaults to ``SimulationConfig(1000)``; without a workspace of its own
    the targets are drawn in :data:`robolearn.spinbot.model.WORKSPACE`. Joint names are
    ``q1, q2, q3`` with units m, rad, m (forces N, Nm, N).
    """
    config = SimulationConfig(1000) if config is None else config
    if config.workspace is None:
        config = dataclasses.replace(config, workspace=WORKSPACE)
    return simulate(spinbot_spec(m1, m2, g), config)
