"""Configurations of policy search: one frozen dataclass per method, and the run's.

Every default of policy search has exactly one definition, here. The method classes
(:mod:`~robolearn.policy_search.optimizers`) take their keyword defaults from these
dataclasses, :class:`RunConfig` leaves a method's hyper-parameters unset (``None``)
until it resolves them from the method's dataclass, and ``robolearn search run``
generates its flags and help text from the field metadata (``help``) of both.

Method configurations
---------------------
:class:`PGConfig`, :class:`NaturalConfig`, :class:`EMConfig`, :class:`CMAConfig`
(:data:`METHOD_CONFIGS` maps the method names to them). Constructing one validates
it and raises :class:`~robolearn.errors.ParameterError` naming the field.

The sigma floor ``sigma_min`` means two things: for the Gaussian methods (pg,
natural, em) it bounds a *learned* sigma from below and is unused with
``learn_sigma=False``; for CMA-ES it is pycma's ``minstd``, a floor on every
coordinate's sampling spread, which stops CMA-ES converging finer than it. CMA-ES is
a generic optimiser, so its floor is off (0) by default; on the course task it never
binds (the spread stays above 9 over the course's 100 iterations).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import MISSING, asdict, dataclass, field, fields
from typing import Any

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.policy_search.gradients import BASELINES
from robolearn.throw.profiles import PROFILES

__all__ = [
    "MAX_EPISODES",
    "METHODS",
    "METHOD_CONFIGS",
    "CMAConfig",
    "EMConfig",
    "MethodConfig",
    "NaturalConfig",
    "PGConfig",
    "RunConfig",
    "check_fields",
    "field_default",
    "hyper_names",
    "method_config",
    "method_fields",
    "run_fields",
]

#: Most episodes (trials x iterations x samples) one run may ask for: about a day of the
#: throwing task on one machine; the course figure set runs 1.5e5.
MAX_EPISODES = 10**8


def _f(default: Any, help: str, **meta: Any) -> Any:
    return field(default=default, metadata={"help": help, **meta})


def check_fields(obj: Any) -> None:
    """Validate every field of a config dataclass from its metadata ``check``.

    ``check`` is one of ``bool``, ``choice`` (with ``choices``), ``positive``,
    ``non_negative``, ``finite``, ``count`` (integer >= 1), ``seed`` (integer >= 0);
    a failure raises :class:`ParameterError` naming the field.
    """
    for f in fields(obj):
        kind = f.metadata.get("check")
        value = getattr(obj, f.name)
        if kind is None or (value is None and f.default is None):  # None: the default
            continue
        if kind == "bool":
            if not isinstance(value, bool):
                raise ParameterError(f.name, f"must be true or false, got {value!r}")
        elif kind == "choice":
            choices = f.metadata["choices"]
            if not isinstance(value, str) or value not in choices:
                raise ParameterError(f.name, f"unknown {f.name} {value!r}; choose one of "
                                     f"{', '.join(choices)}")
        elif kind in ("positive", "non_negative", "finite"):
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(f.name, f"must be a number, got {value!r}")
            getattr(validate, kind)(f.name, value)
        elif kind == "seed":  # strict: 2.0 in a config file is a typo, not a seed or a count
            validate.seed(f.name, value, strict=True)
        elif kind == "count":
            validate.integer(f.name, value, minimum=1, maximum=MAX_EPISODES, strict=True)


@dataclass(frozen=True)
class MethodConfig:
    """Base of the per-method hyper-parameter sets."""

    method = "base"

    def __post_init__(self) -> None:
        check_fields(self)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class PGConfig(MethodConfig):
    """Likelihood-ratio policy gradient (the course's exercise)."""

    method = "pg"
    alpha: float = _f(0.1, "learning rate of the mean: mu <- mu + alpha grad / N", check="positive")
    baseline: str = _f("mean", "baseline subtracted from the returns", check="choice",
                       choices=BASELINES)
    learn_sigma: bool = _f(False, "also learn sigma (in log sigma, on standardised returns)",
                           check="bool")
    sigma_min: float = _f(0.1, "lower bound on a learned sigma", check="non_negative")
    alpha_sigma: float = _f(0.1, "step size on log sigma (standardised returns)",
                            check="positive")
    leave_one_out: bool = _f(False, "leave-one-out baselines (exactly unbiased estimates)",
                             check="bool")


@dataclass(frozen=True)
class NaturalConfig(MethodConfig):
    """Natural gradient with a KL trust region.

    The defaults are the ones that work on the throwing task: the optimum lies ~100
    sigma from mu_0, so the trust region must be wide (KL 2) and only the mean moves
    (learning sigma as well shrinks sigma and stalls at -1.1e5).
    """

    method = "natural"
    epsilon: float = _f(2.0, "KL bound per iteration of the natural-gradient step",
                        check="positive")
    baseline: str = _f("optimal", "baseline subtracted from the returns", check="choice",
                       choices=BASELINES)
    learn_sigma: bool = _f(False, "also learn sigma (in log sigma)", check="bool")
    sigma_min: float = _f(0.1, "lower bound on a learned sigma", check="non_negative")


@dataclass(frozen=True)
class EMConfig(MethodConfig):
    """Reward-weighted maximum likelihood (EM) with the exponential transformation."""

    method = "em"
    temperature: float = _f(7.0, "lambda of the exponential reward transformation",
                            check="positive")
    learn_sigma: bool = _f(False, "also re-estimate sigma (collapses it on the throw task)",
                           check="bool")
    sigma_min: float = _f(0.1, "lower bound on a learned sigma", check="non_negative")


@dataclass(frozen=True)
class CMAConfig(MethodConfig):
    """CMA-ES (pycma) with population ``samples``."""

    method = "cma"
    sigma_min: float = _f(0.0, "floor on every coordinate's spread (pycma minstd; 0: none)",
                          check="non_negative")


METHOD_CONFIGS: dict[str, type[MethodConfig]] = {
    "pg": PGConfig, "natural": NaturalConfig, "em": EMConfig, "cma": CMAConfig,
}
METHODS: tuple[str, ...] = tuple(METHOD_CONFIGS)


def method_fields() -> dict[str, list[str]]:
    """Hyper-parameter name -> the methods that take it (in :data:`METHODS` order)."""
    out: dict[str, list[str]] = {}
    for name, cls in METHOD_CONFIGS.items():
        for f in fields(cls):
            out.setdefault(f.name, []).append(name)
    return out


def method_config(method: str, **hyper: Any) -> MethodConfig:
    """The validated configuration of ``method``; a hyper-parameter it does not take is an error."""
    if method not in METHOD_CONFIGS:
        raise ParameterError("method", f"unknown method {method!r}; choose one of "
                             f"{', '.join(METHODS)}")
    cls = METHOD_CONFIGS[method]
    known = {f.name for f in fields(cls)}
    for name, value in hyper.items():
        if value is not None and name not in known:
            users = method_fields().get(name, [])
            raise ParameterError(name, f"does not apply to method {method}"
                                 + (f" (only to {', '.join(users)})" if users else ""))
    return cls(**{k: v for k, v in hyper.items() if k in known and v is not None})


def _m(help: str) -> Any:
    return field(default=None, metadata={"help": help, "hyper": True})


@dataclass(frozen=True)
class RunConfig:
    """One experiment: a method, its hyper-parameters, the budget and the objective.

    Hyper-parameters left ``None`` take the method's default (from its dataclass,
    see :data:`METHOD_CONFIGS`); after construction every hyper-parameter the method
    takes holds a value and every other one is ``None``. Setting one the method does
    not take raises :class:`~robolearn.errors.ParameterError`, as does any invalid
    value (construction validates; :meth:`validate` is kept for symmetry).
    Course defaults: pg, mean baseline, alpha 0.1, 10 trials x 100 iterations x 25
    episodes, mu_0 = 0, sigma_0 = 10.
    """

    method: str = _f("pg", "search method", check="choice", choices=METHODS)
    alpha: float | None = _m("see PGConfig")
    baseline: str | None = _m("see PGConfig / NaturalConfig")
    learn_sigma: bool | None = _m("see the method configs")
    sigma_min: float | None = _m("see the method configs")
    alpha_sigma: float | None = _m("see PGConfig")
    epsilon: float | None = _m("see NaturalConfig")
    temperature: float | None = _m("see EMConfig")
    leave_one_out: bool | None = _m("see PGConfig")
    trials: int = _f(10, "independent trials", check="count", cli=True)
    iterations: int = _f(100, "iterations per trial", check="count", cli=True)
    samples: int = _f(25, "episodes per iteration and trial", check="count", cli=True)
    mu0: float = _f(0.0, "initial mean of the search distribution, every dimension",
                    check="finite", cli=True)
    sigma0: float = _f(10.0, "initial sigma of the search distribution", check="positive",
                       cli=True)
    profile: str = _f("course", "throw profile", check="choice", choices=tuple(PROFILES), cli=True)
    seed: int = _f(0, "run seed (trial i uses SeedSequence(seed).spawn(trials)[i])",
                   check="seed", cli=True)
    divergence_factor: float = _f(
        1e3, "a trial diverges when its mean return falls below R_0 - factor max(|R_0|, 1)",
        check="positive", cli=True)
    objective: dict[str, Any] | None = field(default=None, metadata={"help": "objective spec"})

    def __post_init__(self) -> None:
        check_fields(self)
        if self.episodes > MAX_EPISODES:
            raise ParameterError(
                "trials", f"{self.trials} trials x {self.iterations} iterations x {self.samples} "
                f"episodes = {self.episodes:.3g} episodes, more than the budget of "
                f"{MAX_EPISODES:.0e} (the course set runs 1.5e5)")
        hyper = {n: getattr(self, n) for n in hyper_names()}
        cfg = method_config(self.method, **hyper)
        for name in hyper:
            object.__setattr__(self, name, getattr(cfg, name, None))
        needs_two = (getattr(cfg, "baseline", "none") != "none") or self.method in ("em", "cma")
        if needs_two and self.samples < 2:
            what = (f"a {getattr(cfg, 'baseline', 'none')} baseline" if self.method in ("pg", "natural")
                    else f"method {self.method}")
            raise ParameterError("samples", f"{what} needs at least 2 episodes, got {self.samples}")
        if self.objective is not None:
            if not isinstance(self.objective, dict) or "kind" not in self.objective:
                raise ParameterError("objective", f"must be a spec dict with a 'kind', got "
                                     f"{self.objective!r}")
            # a private copy: the caller's dict must not change the frozen config
            object.__setattr__(self, "objective", json.loads(json.dumps(self.objective)))

    @property
    def hyper(self) -> MethodConfig:
        """The method's configuration (every hyper-parameter resolved)."""
        return method_config(self.method, **{n: getattr(self, n) for n in hyper_names()})

    def validate(self) -> RunConfig:
        """Return self (construction already validated every field)."""
        return self

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, config: dict[str, Any]) -> RunConfig:
        """Rebuild from :meth:`to_dict` output; unknown keys are an error."""
        data = config
        if not isinstance(data, dict):
            raise ParameterError("config", f"must be a JSON object, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known - {"robolearn_version"})
        if unknown:
            raise ParameterError("config", f"unknown keys {', '.join(unknown)}")
        try:
            return cls(**{k: v for k, v in data.items() if k in known})
        except TypeError as exc:
            raise ParameterError("config", str(exc)) from None

    def digest(self) -> str:
        """SHA-256 of the canonical JSON of :meth:`to_dict` (stored in checkpoints)."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    @property
    def episodes(self) -> int:
        return self.trials * self.iterations * self.samples


def hyper_names() -> list[str]:
    """The hyper-parameter fields of :class:`RunConfig` (those of the method configs)."""
    return [f.name for f in fields(RunConfig) if f.metadata.get("hyper")]


def run_fields() -> list[Any]:
    """The run-level fields of :class:`RunConfig` that the command line exposes."""
    return [f for f in fields(RunConfig) if f.metadata.get("cli")]


def field_default(f: Any) -> Any:
    return f.default if f.default is not MISSING else f.default_factory()
