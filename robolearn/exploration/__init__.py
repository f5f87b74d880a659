"""Exploration strategies on the throwing task: step-based against episode-based.

- :mod:`~robolearn.exploration.step_based` - batched MuJoCo throws with Gaussian
  torque noise at every control step and the closed-form per-step scores;
- :mod:`~robolearn.exploration.gradients` - REINFORCE, G(PO)MDP and the
  parameter-space likelihood ratio;
- :mod:`~robolearn.exploration.compare` - the experiment (noise matching,
  step-size tuning, learning curves, gradient-variance study);
- :mod:`~robolearn.exploration.plots` - its figures;
- :mod:`~robolearn.exploration.report` - its part of ``robolearn reproduce``.

The names below are loaded on first use (:mod:`robolearn.lazy`).
"""

from __future__ import annotations

from robolearn import lazy

__getattr__, __dir__, __all__ = lazy.exports(__name__, {
    "compare": ("METHODS", "SETTINGS", "LearnConfig", "curve_summary", "gradient_variance", "learn",
                "match_noise", "run_comparison", "true_gradient"),
    "gradients": ("episode_gradient", "gpomdp_gradient", "reinforce_gradient", "reward_to_go",
                  "step_gradient"),
    "step_based": ("NoisyBatch", "StepBasedThrow", "score_jacobian"),
})
