"""The ball-throwing 2-link pendulum of the course's policy-search exercise.

- :class:`ThrowEnv` - batched rewards and full rollouts (profiles ``course`` and ``physical``);
- :mod:`robolearn.throw.profiles` - every constant of both profiles.
"""

from robolearn.throw.env import (
    ThrowBatch,
    ThrowEnv,
    ThrowRollout,
    build_model,
    forward_kinematics,
    jacobian,
)
from robolearn.throw.profiles import (
    COURSE,
    DIVERGENCE_PENALTY,
    PHYSICAL,
    PROFILES,
    ThrowProfile,
    get_profile,
)

__all__ = [
    "COURSE",
    "DIVERGENCE_PENALTY",
    "PHYSICAL",
    "PROFILES",
    "ThrowBatch",
    "ThrowEnv",
    "ThrowProfile",
    "ThrowRollout",
    "build_model",
    "forward_kinematics",
    "get_profile",
    "jacobian",
]
