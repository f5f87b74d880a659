"""The ball-throwing 2-link pendulum of the course's policy-search exercise.

One engine, thin users:

- :mod:`~robolearn.throw.profiles` - every constant of both profiles (``course``, ``physical``);
- :mod:`~robolearn.throw.kinematics` - forward kinematics, Jacobian, end-effector velocity,
  the ball hand-over at the release;
- :mod:`~robolearn.throw.model` - build/configure the MJCF, :class:`ThrowLayout` (named
  addresses), the initial state;
- :mod:`~robolearn.throw.hold` - the physical profile's rigid hold and release;
- :mod:`~robolearn.throw.scoring` - :func:`score` ``-> (reward, parts)`` and the one
  divergence rule;
- :class:`RolloutEngine` (private module ``_engine``) - runners, buffers, packing
  (:mod:`~robolearn.throw.packed`), the course's two-segment rollout;
- users: :class:`ThrowEnv` (batched rewards and full rollouts),
  :class:`robolearn.exploration.StepBasedThrow` (noisy throws),
  :mod:`~robolearn.throw.stepping` (one control step at a time) and the Gymnasium
  (:mod:`~robolearn.throw.gym_env`) and dm_control (:mod:`~robolearn.throw.dmc`) envs;
- :func:`filmstrip` / :func:`animation` - headless renders (:mod:`robolearn.throw.render`).

The Gymnasium and dm_control modules are imported on demand (dm_control is slow to import);
the Gymnasium ids are registered on ``import robolearn``.

The names below are loaded on first use (:mod:`robolearn.lazy`).
"""

from robolearn import lazy

__getattr__, __dir__, __all__ = lazy.exports(__name__, {
    "_engine": ("EngineUser", "RolloutEngine", "Simulation", "check_nthread"),
    "env": ("ThrowBatch", "ThrowEnv", "ThrowRollout"),
    "kinematics": ("ee_velocity", "forward_kinematics", "jacobian", "release_ball"),
    "model": ("ThrowLayout", "build_model", "configure_model", "initial_state"),
    "profiles": ("COURSE", "PHYSICAL", "PROFILES", "ThrowProfile", "get_profile"),
    "render": ("RenderError", "animation", "filmstrip"),
    "scoring": ("DIVERGENCE_BOUND", "DIVERGENCE_PENALTY", "diverged", "score"),
})
