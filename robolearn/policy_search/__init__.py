"""Episodic policy search over DMP parameters.

- :mod:`~robolearn.policy_search.methods` - the search methods, one file each (policy
  gradient, the course's sigma update, natural gradient, EM, CMA-ES, REPS, MORE, PoWER,
  PGPE), each declaring its frozen configuration; :mod:`~robolearn.policy_search.registry`
  collects them and :mod:`~robolearn.policy_search.method` is what they declare;
- :mod:`~robolearn.policy_search.config` - the run's :class:`RunConfig`, built on the
  methods' configurations (:class:`PGConfig`, :class:`NaturalConfig`, :class:`EMConfig`,
  :class:`CMAConfig`, ...);
- :mod:`~robolearn.policy_search.distribution` - the diagonal Gaussian search
  distribution, its log-likelihood gradients and Fisher information;
- :mod:`~robolearn.policy_search.gradients` - likelihood-ratio gradients with
  baselines;
- :mod:`~robolearn.policy_search.optimizers` - the methods' face: :func:`make_method` by
  name, the ask/tell interface;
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

The names below are loaded on first use (:mod:`robolearn.lazy`).
"""

from robolearn import lazy

__getattr__, __dir__, __all__ = lazy.exports(__name__, {
    "config": ("CMAConfig", "EMConfig", "NaturalConfig", "PGConfig", "RunConfig"),
    "distribution": ("DiagonalGaussian", "FullGaussian"),
    "methods.reps": ("REPS",),
    "methods.more": ("MORE",),
    "methods.power": ("PoWER",),
    "methods.pgpe": ("PGPE",),
    "methods.pg_course": ("CoursePG",),
    "gradients": ("likelihood_ratio_gradient",),
    "objectives": ("Objective", "Quadratic"),
    "optimizers": ("CMAES", "NaturalGradient", "PolicyGradient", "RewardWeightedML", "make_method"),
    "rundir": ("load_run",),
    "runner": ("run_experiment", "run_many"),
})
