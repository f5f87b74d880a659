"""Episodic policy search over DMP parameters.

- :mod:`~robolearn.policy_search.config` - every default: one frozen configuration per
  method (:class:`PGConfig`, :class:`NaturalConfig`, :class:`EMConfig`,
  :class:`CMAConfig`) and the run's :class:`RunConfig`;
- :mod:`~robolearn.policy_search.distribution` - the diagonal Gaussian search
  distribution, its log-likelihood gradients and Fisher information;
- :mod:`~robolearn.policy_search.gradients` - likelihood-ratio gradients with
  baselines;
- :mod:`~robolearn.policy_search.optimizers` - policy gradient, natural gradient,
  reward-weighted ML (EM) and CMA-ES behind one ask/tell interface;
- :mod:`~robolearn.policy_search.objectives` - the objective protocol
  ``evaluate(thetas) -> (rewards, diverged)`` and its implementations;
- :mod:`~robolearn.policy_search.runner` - the batched, resumable experiment runner
  (:func:`run_experiment`, :func:`run_many`): it steps trials
  (:mod:`~robolearn.policy_search.trial`), summarises them
  (:mod:`~robolearn.policy_search.summary`, intervals from :mod:`robolearn.stats`) and
  writes the run directory (:mod:`~robolearn.policy_search.rundir`), locally or through
  the executors (:mod:`~robolearn.policy_search.executor`);
- :mod:`~robolearn.policy_search.experiments` - the course's Figures 5-8 plus the method
  comparison as run configurations; :mod:`~robolearn.policy_search.report` - their report part.
"""

from robolearn.policy_search.config import (
    CMAConfig,
    EMConfig,
    NaturalConfig,
    PGConfig,
    RunConfig,
)
from robolearn.policy_search.distribution import DiagonalGaussian
from robolearn.policy_search.gradients import likelihood_ratio_gradient
from robolearn.policy_search.objectives import Objective, Quadratic
from robolearn.policy_search.optimizers import (
    CMAES,
    NaturalGradient,
    PolicyGradient,
    RewardWeightedML,
    make_method,
)
from robolearn.policy_search.rundir import load_run
from robolearn.policy_search.runner import run_experiment, run_many

__all__ = [
    "CMAES",
    "CMAConfig",
    "DiagonalGaussian",
    "EMConfig",
    "NaturalConfig",
    "NaturalGradient",
    "Objective",
    "PGConfig",
    "PolicyGradient",
    "Quadratic",
    "RewardWeightedML",
    "RunConfig",
    "likelihood_ratio_gradient",
    "load_run",
    "make_method",
    "run_experiment",
    "run_many",
]
