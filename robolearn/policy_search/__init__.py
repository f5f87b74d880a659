"""Episodic policy search over DMP parameters.

- :mod:`~robolearn.policy_search.distribution` - the diagonal Gaussian search
  distribution, its log-likelihood gradients and Fisher information;
- :mod:`~robolearn.policy_search.estimators` - likelihood-ratio gradients with
  baselines;
- :mod:`~robolearn.policy_search.optimizers` - policy gradient, natural gradient,
  reward-weighted ML (EM) and CMA-ES behind one ask/tell interface;
- :mod:`~robolearn.policy_search.runner` - the resumable, distributable experiment
  runner; :mod:`~robolearn.policy_search.plots` - the learning-curve figures;
- :mod:`~robolearn.policy_search.experiments` - the course's Figures 5-8 plus the method
  comparison as run configurations; :mod:`~robolearn.policy_search.report` - their report part.
"""

from robolearn.policy_search.distribution import DiagonalGaussian
from robolearn.policy_search.estimators import likelihood_ratio_gradient
from robolearn.policy_search.objectives import Quadratic
from robolearn.policy_search.optimizers import (
    CMAES,
    NaturalGradient,
    PolicyGradient,
    RewardWeightedML,
    make_method,
)
from robolearn.policy_search.runner import RunConfig, load_run, run_experiment

__all__ = [
    "CMAES",
    "DiagonalGaussian",
    "NaturalGradient",
    "PolicyGradient",
    "Quadratic",
    "RewardWeightedML",
    "RunConfig",
    "likelihood_ratio_gradient",
    "load_run",
    "make_method",
    "run_experiment",
]
