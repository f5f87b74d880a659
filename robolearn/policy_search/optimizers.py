"""Episodic search methods behind one ask/tell interface: the public face of the registry.

Every method keeps a search distribution over parameter vectors theta and its own
seeded generator. One iteration is::

    thetas = method.ask()            # (N, D) parameter vectors to try
    method.tell(thetas, returns)     # returns: (N,), higher is better

The methods live one per file in :mod:`robolearn.policy_search.methods` and register
themselves (:mod:`~robolearn.policy_search.registry`); :func:`make_method` builds one
by name. The first four classes stay importable from here under their names
(:class:`PolicyGradient`, :class:`NaturalGradient`, :class:`RewardWeightedML`,
:class:`CMAES`); every other method is reached through :func:`make_method` or its own
module.

The methods are plain objects whose state follows from their seed and the returns they
were told: the experiment runner resumes a run by replaying the logged iterations
(:mod:`~robolearn.policy_search.rundir`), never by unpickling them.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.policy_search.method import SearchMethod
from robolearn.policy_search.methods.cma import CMAES
from robolearn.policy_search.methods.em import RewardWeightedML
from robolearn.policy_search.methods.natural import NaturalGradient
from robolearn.policy_search.methods.pg import PolicyGradient
from robolearn.policy_search.registry import method_class, methods

__all__ = ["CMAES", "METHODS", "NaturalGradient", "PolicyGradient", "RewardWeightedML",
           "SearchMethod", "make_method"]

#: Every registered method's name, in rank order.
METHODS: tuple[str, ...] = tuple(methods())


def make_method(
    method: str,
    *,
    dim: int,
    samples: int,
    mu0: float | np.ndarray = 0.0,
    sigma0: float | np.ndarray = 10.0,
    seed: int | np.random.Generator = 0,
    **hyper: Any,
) -> SearchMethod:
    """Build a search method by name from flat hyper-parameters.

    ``hyper`` may hold any hyper-parameter of any method (the runner's flat set);
    those ``method`` does not take are ignored here, ``None`` means the method's
    default. The runner's :class:`~robolearn.policy_search.config.RunConfig` refuses
    inapplicable ones before this is called.
    """
    if not isinstance(method, str) or method not in methods():
        raise ParameterError("method", f"unknown method {method!r}; choose one of {METHODS}")
    cls = method_class(method)
    known = {f.name for f in fields(cls.Config)}
    kw = {k: v for k, v in hyper.items() if k in known and v is not None}
    dim = validate.positive_int("dim", dim)
    validate.check_memory("dim", 8.0 * dim * (validate.positive_int("samples", samples) + 8),
                          f"a search distribution of {dim} dimensions")
    mu0 = validate.array("mu0", mu0, finite=False)
    if mu0.size not in (1, dim) or (mu0.size > 1 and mu0.ndim > 1):
        raise ParameterError("mu0", f"needs one value or {dim}, got shape {mu0.shape}")
    mu0 = np.broadcast_to(mu0.reshape(-1), (dim,)).copy()
    return cls(mu0, sigma0, samples, seed=seed, **kw)
