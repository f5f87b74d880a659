"""Episodic search methods behind one ask/tell interface.

Every method keeps a search distribution over parameter vectors theta and its own
seeded generator. One iteration is::

    thetas = method.ask()            # (N, D) parameter vectors to try
    method.tell(thetas, returns)     # returns: (N,), higher is better

Methods
-------
- :class:`PolicyGradient` - likelihood-ratio gradient ascent with the course's
  update ``mu <- mu + alpha * grad / N`` and optionally a learned (log) sigma.
- :class:`NaturalGradient` - the natural gradient with the closed-form Fisher
  information of the diagonal Gaussian and a KL-bounded step.
- :class:`RewardWeightedML` - EM-style reward-weighted maximum likelihood with an
  exponential transformation of the returns (temperature lambda, 7 in the course).
- :class:`CMAES` - CMA-ES from the ``cma`` package, sampling from our generator.

The methods are plain objects whose state follows from their seed and the returns they
were told: the experiment runner resumes a run by replaying the logged iterations
(:mod:`~robolearn.policy_search.rundir`), never by unpickling them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.policy_search import distribution as dist
from robolearn.policy_search.config import (
    METHOD_CONFIGS,
    METHODS,
    CMAConfig,
    EMConfig,
    NaturalConfig,
    PGConfig,
)
from robolearn.policy_search.gradients import likelihood_ratio_gradient

__all__ = ["CMAES", "METHODS", "NaturalGradient", "PolicyGradient", "RewardWeightedML",
           "SearchMethod", "make_method"]

# The keyword defaults of the method classes are read from these (one definition each).
_PG, _NAT, _EM, _CMA = PGConfig(), NaturalConfig(), EMConfig(), CMAConfig()


def _samples(n: int, baseline: str = "none", minimum: int = 1) -> int:
    if not isinstance(baseline, str):
        raise ParameterError("baseline", f"must be a baseline name, got {baseline!r}")
    n = validate.integer("samples", n, minimum=minimum)
    if baseline != "none" and n < 2:
        raise ParameterError("samples", f"a {baseline} baseline needs at least 2 episodes, got {n}")
    return int(n)


class SearchMethod:
    """Common part: a diagonal Gaussian N(mu, diag sigma^2), N samples per iteration."""

    name = "base"

    def __init__(self, mu0, sigma0, samples: int, seed: int | np.random.Generator) -> None:
        try:
            self.dist = dist.DiagonalGaussian(mu0, sigma0, seed)
        except ParameterError as exc:  # named as this class's arguments
            raise type(exc)({"mu": "mu0", "sigma": "sigma0"}.get(exc.name, exc.name),
                            exc.message) from None
        self.samples = int(samples)
        self.iteration = 0

    @property
    def mean(self) -> np.ndarray:
        """Current mean of the search distribution, shape (D,)."""
        return self.dist.mu

    @property
    def sigma(self) -> np.ndarray:
        """Current per-dimension standard deviation, shape (D,)."""
        return self.dist.sigma

    @property
    def rng(self) -> np.random.Generator:
        return self.dist.rng

    def ask(self) -> np.ndarray:
        """Parameter vectors to evaluate this iteration, shape (N, D)."""
        return self.dist.sample(self.samples)

    def tell(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        """Update the distribution from the evaluated episodes."""
        thetas = validate.array("thetas", thetas, finite=False)
        returns = validate.array("returns", returns, finite=False).reshape(-1)
        if thetas.shape != (self.samples, self.dist.dim) or returns.shape != (self.samples,):
            raise ParameterError(
                "returns", f"expected {self.samples} returns for thetas of shape "
                f"{(self.samples, self.dist.dim)}, got {thetas.shape} and {returns.shape}"
            )
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            self._update(thetas, returns)
        self.iteration += 1

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:  # pragma: no cover
        raise NotImplementedError

    def describe(self) -> dict[str, Any]:
        return {"method": self.name, "samples": self.samples}


class PolicyGradient(SearchMethod):
    """Likelihood-ratio policy gradient, the course's exercise.

    ``mu <- mu + alpha * g_mu`` with g_mu = 1/N sum_i Sigma^-1 (theta_i - mu)(R_i - b).

    With ``learn_sigma`` the spread is learned in ``log sigma`` with its own step
    size ``alpha_sigma`` on returns standardised by their spread across the batch:

        log sigma <- log sigma + alpha_sigma * 1/N sum_i ((theta_i - mu)^2 / sigma^2 - 1) A_i,
        A_i = (R_i - b) / std(R),   sigma >= sigma_min.

    Why: the returns of the throwing task shrink by four orders of magnitude during
    learning (-2e5 to -10), so a raw-gradient step on sigma that is safe at the start
    does nothing later (measured: no gain over fixed sigma). The log parameterisation
    keeps sigma positive and makes the step relative; the standardisation makes it
    independent of the reward scale, so one ``alpha_sigma`` works over the whole run.
    The mean keeps the course's update. The sigma step uses the pre-update mean.
    """

    name = "pg"

    def __init__(
        self,
        mu0,
        sigma0,
        samples: int = 25,
        *,
        alpha: float = _PG.alpha,
        baseline: str = _PG.baseline,
        learn_sigma: bool = _PG.learn_sigma,
        sigma_min: float = _PG.sigma_min,
        alpha_sigma: float = _PG.alpha_sigma,
        leave_one_out: bool = _PG.leave_one_out,
        seed: int | np.random.Generator = 0,
    ) -> None:
        self.config = PGConfig(alpha=alpha, baseline=baseline,
                               learn_sigma=validate.flag("learn_sigma", learn_sigma),
                               sigma_min=sigma_min, alpha_sigma=alpha_sigma,
                               leave_one_out=validate.flag("leave_one_out", leave_one_out))
        super().__init__(mu0, sigma0, _samples(samples, baseline), seed)
        self.alpha = validate.finite("alpha", alpha)
        self.baseline = baseline
        self.learn_sigma = self.config.learn_sigma
        self.sigma_min = validate.finite("sigma_min", sigma_min)
        self.alpha_sigma = validate.finite("alpha_sigma", alpha_sigma)
        self.leave_one_out = self.config.leave_one_out

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        d = self.dist
        g_mu = likelihood_ratio_gradient(
            d.grad_log_mu(thetas), returns, self.baseline, leave_one_out=self.leave_one_out
        )
        if self.learn_sigma:
            spread = np.std(returns)
            if np.isfinite(spread) and spread > 0:
                g_ls = likelihood_ratio_gradient(
                    d.grad_log_spread(thetas, "log_std"),
                    returns / spread,
                    self.baseline,
                    leave_one_out=self.leave_one_out,
                )
                d.sigma = np.maximum(d.sigma * np.exp(self.alpha_sigma * g_ls), self.sigma_min)
        d.mu = d.mu + self.alpha * g_mu

    def describe(self) -> dict[str, Any]:
        out = super().describe() | {
            "alpha": self.alpha,
            "baseline": self.baseline,
            "learn_sigma": self.learn_sigma,
            "leave_one_out": self.leave_one_out,
        }
        if self.learn_sigma:
            out |= {"sigma_min": self.sigma_min, "alpha_sigma": self.alpha_sigma}
        return out


class NaturalGradient(SearchMethod):
    """Natural policy gradient over (mu, log sigma) with a KL trust region.

    The vanilla gradient g (likelihood ratio, per-component optimal baseline by default)
    is preconditioned with the closed-form Fisher information of the diagonal Gaussian,
    F = diag(1/sigma^2, 2) in (mu, log sigma). The step is scaled so that the quadratic
    model of the KL divergence equals ``epsilon``:

        omega <- omega + eta F^-1 g,   eta = sqrt(2 epsilon / (g^T F^-1 g)),

    and then halved until the exact KL(new || old) is at most ``epsilon`` (the quadratic
    model underestimates it for large sigma steps). The step is invariant to the scale
    of the returns. With ``learn_sigma=False`` only the mean is moved.
    """

    name = "natural"

    def __init__(
        self,
        mu0,
        sigma0,
        samples: int = 25,
        *,
        epsilon: float = _NAT.epsilon,
        baseline: str = _NAT.baseline,
        learn_sigma: bool = _NAT.learn_sigma,
        sigma_min: float = _NAT.sigma_min,
        seed: int | np.random.Generator = 0,
    ) -> None:
        self.config = NaturalConfig(epsilon=epsilon, baseline=baseline,
                                    learn_sigma=validate.flag("learn_sigma", learn_sigma),
                                    sigma_min=sigma_min)
        super().__init__(mu0, sigma0, _samples(samples, baseline), seed)
        self.epsilon = validate.finite("epsilon", epsilon)
        self.baseline = baseline
        self.learn_sigma = self.config.learn_sigma
        self.sigma_min = validate.finite("sigma_min", sigma_min)

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        d = self.dist
        dim = d.dim
        scores = d.grad_log_mu(thetas)
        if self.learn_sigma:
            scores = np.hstack([scores, d.grad_log_spread(thetas, "log_std")])
        g = likelihood_ratio_gradient(scores, returns, self.baseline)
        fisher = dist.fisher_diagonal(d.sigma, "log_std")[: scores.shape[1]]
        nat = g / fisher
        quad = float(g @ nat)
        if not np.isfinite(quad) or quad <= 0:
            return
        eta = math.sqrt(2.0 * self.epsilon / quad)
        mu_old, sig_old = d.mu, d.sigma
        for _ in range(30):
            step = eta * nat
            mu_new = mu_old + step[:dim]
            sig_new = sig_old * np.exp(step[dim:]) if self.learn_sigma else sig_old
            sig_new = np.maximum(sig_new, self.sigma_min)
            if dist.kl_diagonal(mu_new, sig_new, mu_old, sig_old) <= self.epsilon * (1 + 1e-9):
                break
            eta *= 0.5
        d.mu, d.sigma = mu_new, sig_new

    def describe(self) -> dict[str, Any]:
        return super().describe() | {
            "epsilon": self.epsilon,
            "baseline": self.baseline,
            "learn_sigma": self.learn_sigma,
            "sigma_min": self.sigma_min,
        }


class RewardWeightedML(SearchMethod):
    """EM-style policy search: reward-weighted maximum likelihood.

    Returns are turned into weights by the exponential transformation of the course
    (WS18/19), w_i = exp(lambda (R_i - max R) / (max R - min R)), lambda = 7, and the
    new distribution is the weighted maximum-likelihood fit:
    mu = sum w theta / sum w, sigma^2 = sum w (theta - mu)^2 / sum w (per dimension,
    around the new mean), with sigma >= sigma_min. Non-finite returns get weight 0.

    With ``learn_sigma=False`` (the default) only the mean is re-estimated: with 25
    episodes in 10 dimensions the weighted variance collapses within a few iterations
    (measured on the course task: sigma at the 0.1 floor after 10 iterations and the
    return stuck near -1.95e5), while the mean-only update keeps exploring.
    """

    name = "em"

    def __init__(
        self,
        mu0,
        sigma0,
        samples: int = 25,
        *,
        temperature: float = _EM.temperature,
        learn_sigma: bool = _EM.learn_sigma,
        sigma_min: float = _EM.sigma_min,
        seed: int | np.random.Generator = 0,
    ) -> None:
        self.config = EMConfig(temperature=temperature,
                               learn_sigma=validate.flag("learn_sigma", learn_sigma),
                               sigma_min=sigma_min)
        super().__init__(mu0, sigma0, _samples(samples, "none", minimum=2), seed)
        self.temperature = validate.finite("temperature", temperature)
        self.learn_sigma = self.config.learn_sigma
        self.sigma_min = validate.finite("sigma_min", sigma_min)

    def weights(self, returns: np.ndarray) -> np.ndarray:
        """Normalised exponential weights of the returns (sum 1)."""
        r = validate.array("returns", returns, min_size=1, finite=False)
        ok = np.isfinite(r)
        if not ok.any():
            return np.full(r.shape, 1.0 / r.size)
        hi, lo = r[ok].max(), r[ok].min()
        span = hi - lo
        z = (r - hi) / span if span > 0 else np.zeros_like(r)
        w = np.where(ok, np.exp(self.temperature * np.where(ok, z, 0.0)), 0.0)
        return w / w.sum()

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        w = self.weights(returns)
        mu = w @ thetas
        if self.learn_sigma:
            var = w @ (thetas - mu) ** 2
            self.dist.sigma = np.maximum(np.sqrt(var), self.sigma_min)
        self.dist.mu = mu

    def describe(self) -> dict[str, Any]:
        return super().describe() | {
            "temperature": self.temperature,
            "learn_sigma": self.learn_sigma,
            "sigma_min": self.sigma_min,
        }


class _GeneratorRandn:
    """``randn(*shape)`` for cma, drawn from a numpy Generator (picklable)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


class CMAES(SearchMethod):
    """CMA-ES (``cma.CMAEvolutionStrategy``) with population N, *maximising* the return.

    Samples come from this object's generator (cma's ``randn`` option), so the global
    numpy RNG is never used and a replayed checkpoint resumes exactly. The interface
    follows pycma's ``OOOptimizer``: :meth:`ask`, :meth:`tell`, :meth:`stop` (pycma's
    own termination criteria, which the runner does not consult: it runs a fixed number
    of iterations), :attr:`result` and :meth:`optimize`. The only sign flip is here:
    pycma minimises ``-return``.

    ``sigma0`` may be a vector: its largest entry is pycma's step size and the ratios
    its ``CMA_stds``. :attr:`sigma` is pycma's true per-coordinate sampling spread
    ``es.stds`` (step size x ``sigma_vec`` x sqrt(diag C)). ``sigma_min`` is pycma's
    ``minstd`` floor on that spread; 0 (the default) disables it, so CMA-ES converges
    as finely as pycma's own ``cma.fmin``.
    """

    name = "cma"

    def __init__(
        self,
        mu0,
        sigma0,
        samples: int = 25,
        *,
        sigma_min: float = _CMA.sigma_min,
        seed: int | np.random.Generator = 0,
    ) -> None:
        import cma

        self.config = CMAConfig(sigma_min=sigma_min)
        super().__init__(mu0, sigma0, _samples(samples, "none", minimum=2), seed)
        self.sigma_min = validate.finite("sigma_min", sigma_min)
        s0 = self.dist.sigma
        opts = {
            "popsize": self.samples,
            "randn": _GeneratorRandn(self.dist.rng),
            "seed": float("nan"),
            "verbose": -9,
            "CMA_stds": (s0 / s0.max()).tolist(),
        }
        if self.sigma_min > 0:
            opts["minstd"] = self.sigma_min
        self.es = cma.CMAEvolutionStrategy(self.dist.mu.tolist(), float(s0.max()), opts)
        self._asked: list[np.ndarray] | None = None

    @property
    def mean(self) -> np.ndarray:
        return np.asarray(self.es.mean, float).copy()

    @property
    def sigma(self) -> np.ndarray:
        """Per-coordinate sampling spread, pycma's ``es.stds`` (shape (D,))."""
        return np.asarray(self.es.stds, float).copy()

    def ask(self) -> np.ndarray:
        self._asked = self.es.ask()
        return np.array(self._asked, dtype=float)

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        # cma minimises; non-finite returns become a cost worse than every finite one.
        cost = -returns
        bad = ~np.isfinite(cost)
        if bad.all():
            return
        if bad.any():
            worst = np.max(np.abs(cost[~bad]))
            cost = np.where(bad, 10.0 * worst + 1.0, cost)
        asked = self._asked
        if asked is None or len(asked) != len(thetas) or not np.array_equal(
            np.asarray(asked), thetas
        ):
            asked = [row.copy() for row in thetas]
        self.es.tell(asked, cost.tolist())
        self._asked = None

    def stop(self) -> dict[str, Any]:
        """pycma's termination criteria that hold now (empty: keep going)."""
        return dict(self.es.stop())

    @property
    def result(self) -> dict[str, Any]:
        """Best parameters found and their return (maximised), evaluations, iterations."""
        r = self.es.result
        return {"xbest": None if r.xbest is None else np.asarray(r.xbest, float),
                "fbest": -float(r.fbest) if r.fbest is not None else math.nan,
                "evaluations": int(r.evaluations), "iterations": int(r.iterations),
                "mean": self.mean, "stds": self.sigma, "stop": self.stop()}

    def optimize(self, objective, iterations: int | None = None) -> CMAES:
        """Ask/tell on ``objective(thetas) -> returns`` until :meth:`stop` (or ``iterations``)."""
        validate.instance("objective", objective, Callable, "callable")
        if iterations is not None:
            validate.integer("iterations", iterations, minimum=0)
        n = 0
        while not self.stop() and (iterations is None or n < iterations):
            th = self.ask()
            self.tell(th, np.asarray(objective(th), float))
            n += 1
        return self

    def describe(self) -> dict[str, Any]:
        return super().describe() | {"sigma_min": self.sigma_min}


_CLASSES: dict[str, type[SearchMethod]] = {
    "pg": PolicyGradient, "natural": NaturalGradient, "em": RewardWeightedML, "cma": CMAES,
}
assert tuple(_CLASSES) == METHODS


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
    if not isinstance(method, str) or method not in METHODS:
        raise ParameterError("method", f"unknown method {method!r}; choose one of {METHODS}")
    from dataclasses import fields

    known = {f.name for f in fields(METHOD_CONFIGS[method])}
    kw = {k: v for k, v in hyper.items() if k in known and v is not None}
    dim = validate.positive_int("dim", dim)
    validate.check_memory("dim", 8.0 * dim * (validate.positive_int("samples", samples) + 8),
                          f"a search distribution of {dim} dimensions")
    mu0 = validate.array("mu0", mu0, finite=False)
    if mu0.size not in (1, dim) or (mu0.size > 1 and mu0.ndim > 1):
        raise ParameterError("mu0", f"needs one value or {dim}, got shape {mu0.shape}")
    mu0 = np.broadcast_to(mu0.reshape(-1), (dim,)).copy()
    return _CLASSES[method](mu0, sigma0, samples, seed=seed, **kw)
