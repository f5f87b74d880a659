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

The methods are plain picklable objects: the experiment runner checkpoints a run
by pickling them, generator state included.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from robolearn.errors import ParameterError
from robolearn.policy_search import distribution as dist
from robolearn.policy_search.estimators import BASELINES, likelihood_ratio_gradient

METHODS: tuple[str, ...] = ("pg", "natural", "em", "cma")


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise ParameterError(name, f"must be a finite number > 0, got {value}")
    return value


def _non_negative(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value < 0:
        raise ParameterError(name, f"must be a finite number >= 0, got {value}")
    return value


def _samples(n: int, baseline: str = "none", minimum: int = 1) -> int:
    if int(n) != n or int(n) < minimum:
        raise ParameterError("samples", f"must be an integer >= {minimum}, got {n}")
    if baseline != "none" and int(n) < 2:
        raise ParameterError("samples", f"a {baseline} baseline needs at least 2 episodes, got {n}")
    return int(n)


class SearchMethod:
    """Common part: a diagonal Gaussian N(mu, diag sigma^2), N samples per iteration."""

    name = "base"

    def __init__(self, mu0, sigma0, samples: int, seed: int | np.random.Generator) -> None:
        self.dist = dist.DiagonalGaussian(mu0, sigma0, seed)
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
        thetas = np.asarray(thetas, float)
        returns = np.asarray(returns, float).reshape(-1)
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
        alpha: float = 0.1,
        baseline: str = "mean",
        learn_sigma: bool = False,
        sigma_min: float = 0.1,
        alpha_sigma: float = 0.1,
        leave_one_out: bool = False,
        seed: int | np.random.Generator = 0,
    ) -> None:
        if baseline not in BASELINES:
            raise ParameterError("baseline", f"unknown baseline {baseline!r}; choose {BASELINES}")
        super().__init__(mu0, sigma0, _samples(samples, baseline), seed)
        self.alpha = _positive("alpha", alpha)
        self.baseline = baseline
        self.learn_sigma = bool(learn_sigma)
        self.sigma_min = _non_negative("sigma_min", sigma_min)
        self.alpha_sigma = _positive("alpha_sigma", alpha_sigma)
        self.leave_one_out = bool(leave_one_out)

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
        epsilon: float = 0.2,
        baseline: str = "optimal",
        learn_sigma: bool = True,
        sigma_min: float = 0.1,
        seed: int | np.random.Generator = 0,
    ) -> None:
        if baseline not in BASELINES:
            raise ParameterError("baseline", f"unknown baseline {baseline!r}; choose {BASELINES}")
        super().__init__(mu0, sigma0, _samples(samples, baseline), seed)
        self.epsilon = _positive("epsilon", epsilon)
        self.baseline = baseline
        self.learn_sigma = bool(learn_sigma)
        self.sigma_min = _non_negative("sigma_min", sigma_min)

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
        temperature: float = 7.0,
        learn_sigma: bool = False,
        sigma_min: float = 0.1,
        seed: int | np.random.Generator = 0,
    ) -> None:
        super().__init__(mu0, sigma0, _samples(samples, "none", minimum=2), seed)
        self.temperature = _positive("temperature", temperature)
        self.learn_sigma = bool(learn_sigma)
        self.sigma_min = _non_negative("sigma_min", sigma_min)

    def weights(self, returns: np.ndarray) -> np.ndarray:
        """Normalised exponential weights of the returns (sum 1)."""
        r = np.asarray(returns, float)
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
    """CMA-ES (``cma.CMAEvolutionStrategy``) with population N, maximising the return.

    Samples come from this object's generator (cma's ``randn`` option), so the global
    numpy RNG is never used and a pickled checkpoint resumes exactly. cma's own stopping
    criteria are ignored: the runner decides the number of iterations. ``sigma`` reports
    the per-dimension standard deviation sigma * sqrt(diag C).
    """

    name = "cma"

    def __init__(
        self,
        mu0,
        sigma0,
        samples: int = 25,
        *,
        sigma_min: float = 0.0,
        seed: int | np.random.Generator = 0,
    ) -> None:
        import cma

        super().__init__(mu0, sigma0, _samples(samples, "none", minimum=2), seed)
        self.sigma_min = _non_negative("sigma_min", sigma_min)
        s0 = self.dist.sigma
        opts = {
            "popsize": self.samples,
            "randn": _GeneratorRandn(self.dist.rng),
            "seed": float("nan"),
            "verbose": -9,
            "CMA_stds": (s0 / s0.max()).tolist(),
            "minstd": self.sigma_min,
            "tolfun": 0,
            "tolfunhist": 0,
            "tolx": 0,
            "tolstagnation": 10**9,
            "tolflatfitness": 10**9,
        }
        self.es = cma.CMAEvolutionStrategy(self.dist.mu.tolist(), float(s0.max()), opts)
        self._asked: list[np.ndarray] | None = None

    @property
    def mean(self) -> np.ndarray:
        return np.asarray(self.es.mean, float).copy()

    @property
    def sigma(self) -> np.ndarray:
        return float(self.es.sigma) * np.sqrt(np.asarray(self.es.sm.variances, float))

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

    def describe(self) -> dict[str, Any]:
        return super().describe() | {"sigma_min": self.sigma_min}


def make_method(
    method: str,
    *,
    dim: int,
    samples: int,
    mu0: float | np.ndarray = 0.0,
    sigma0: float | np.ndarray = 10.0,
    alpha: float = 0.1,
    baseline: str = "mean",
    learn_sigma: bool = False,
    sigma_min: float = 0.1,
    alpha_sigma: float = 0.1,
    epsilon: float = 0.2,
    temperature: float = 7.0,
    leave_one_out: bool = False,
    seed: int | np.random.Generator = 0,
) -> SearchMethod:
    """Build a search method by name from the runner's flat hyper-parameters.

    Hyper-parameters a method does not use are ignored (but still validated by the
    runner's configuration).
    """
    if method not in METHODS:
        raise ParameterError("method", f"unknown method {method!r}; choose one of {METHODS}")
    mu0 = np.broadcast_to(np.asarray(mu0, float), (int(dim),)).copy()
    if method == "pg":
        return PolicyGradient(
            mu0, sigma0, samples, alpha=alpha, baseline=baseline, learn_sigma=learn_sigma,
            sigma_min=sigma_min, alpha_sigma=alpha_sigma, leave_one_out=leave_one_out, seed=seed,
        )
    if method == "natural":
        return NaturalGradient(
            mu0, sigma0, samples, epsilon=epsilon,
            baseline=baseline, learn_sigma=learn_sigma, sigma_min=sigma_min, seed=seed,
        )
    if method == "em":
        return RewardWeightedML(
            mu0, sigma0, samples, temperature=temperature, learn_sigma=learn_sigma,
            sigma_min=sigma_min, seed=seed,
        )
    return CMAES(mu0, sigma0, samples, sigma_min=sigma_min, seed=seed)
