"""The ball-throwing 2-link pendulum of the course's policy-search exercise.

- :class:`ThrowEnv` - batched rewards and full rollouts (profiles ``course`` and ``physical``);
- :mod:`robolearn.throw.profiles` - every constant of both profiles;
- :func:`filmstrip` / :func:`animation` - headless renders (:mod:`robolearn.throw.render`);
- :mod:`robolearn.throw.gym_env` - Gymnasium ``ThrowEpisodicEnv`` and ``ThrowStepEnv``;
- :mod:`robolearn.throw.dmc` - the step-based task as a dm_control environment;
- :mod:`robolearn.throw.stepping` - the per-step engine both step-based versions share.

The Gymnasium and dm_control modules are imported on demand (dm_control is slow to import).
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
from robolearn.throw.render import RenderError, animation, filmstrip

__all__ = [
    "COURSE",
    "DIVERGENCE_PENALTY",
    "PHYSICAL",
    "PROFILES",
    "RenderError",
    "ThrowBatch",
    "ThrowEnv",
    "ThrowProfile",
    "ThrowRollout",
    "animation",
    "build_model",
    "filmstrip",
    "forward_kinematics",
    "get_profile",
    "jacobian",
]
