"""Exploration strategies on the throwing task: step-based against episode-based.

- :mod:`~robolearn.exploration.step_based` - batched MuJoCo throws with Gaussian
  torque noise at every control step and the closed-form per-step scores;
- :mod:`~robolearn.exploration.gradients` - REINFORCE, G(PO)MDP and the
  parameter-space likelihood ratio;
- :mod:`~robolearn.exploration.compare` - the experiment (noise matching,
  step-size tuning, learning curves, gradient-variance study);
- :mod:`~robolearn.exploration.plots` - its figures;
- :mod:`~robolearn.exploration.report` - its part of ``robolearn reproduce``.
"""

from __future__ import annotations

from robolearn.exploration.compare import (
    METHODS,
    SETTINGS,
    LearnConfig,
    curve_summary,
    gradient_variance,
    learn,
    match_noise,
    run_comparison,
    true_gradient,
)
from robolearn.exploration.gradients import (
    episode_gradient,
    gpomdp_gradient,
    reinforce_gradient,
    reward_to_go,
    step_gradient,
)
from robolearn.exploration.step_based import NoisyBatch, StepBasedThrow, score_jacobian

__all__ = [
    "METHODS",
    "SETTINGS",
    "LearnConfig",
    "NoisyBatch",
    "StepBasedThrow",
    "curve_summary",
    "episode_gradient",
    "gpomdp_gradient",
    "gradient_variance",
    "learn",
    "match_noise",
    "reinforce_gradient",
    "reward_to_go",
    "run_comparison",
    "score_jacobian",
    "step_gradient",
    "true_gradient",
]
