"""Data files shipped inside the package (see ``README.md`` beside this file)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["KINOVA_GEN3_IDENTIFICATION", "KINOVA_GEN3_VALIDATION", "kinova_gen3_path"]

#: The real Kinova Gen3 logs fitted on (``robolearn/data/kinova_gen3/``) ...
KINOVA_GEN3_IDENTIFICATION = ("RunTrajectory1.csv", "Trajectory1.csv", "RecordTrajectory_quadratic.csv")
#: ... and the one validated on (a different motion).
KINOVA_GEN3_VALIDATION = "opti_traj_testing1.csv"


def kinova_gen3_path(name: str) -> Path:
    """The path of one shipped Kinova Gen3 log (a name of the two constants above)."""
    from robolearn.errors import ParameterError

    known = (*KINOVA_GEN3_IDENTIFICATION, KINOVA_GEN3_VALIDATION)
    if name not in known:
        raise ParameterError("name", f"unknown {name!r} (choose from {', '.join(known)})")
    return Path(__file__).resolve().parent / "kinova_gen3" / name
