"""A search run stopped part-way, as a killed process leaves it (for the resume tests)."""

from __future__ import annotations

from pathlib import Path

import pytest

from robolearn.policy_search.config import RunConfig
from robolearn.policy_search.runner import run_experiment


class Stop(Exception):
    """Raised from the iteration callback: the run stops like an interrupted process."""


def interrupted(path: Path, cfg: RunConfig, objective, at: int = 3) -> None:
    """Run ``cfg`` into ``path`` and stop it after iteration ``at``."""
    def cb(it, _):
        if it == at:
            raise Stop

    with pytest.raises(Stop):
        run_experiment(cfg, path, objective=objective, callback=cb)
