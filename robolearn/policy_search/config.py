"""Configurations of policy search: the run's, built on the methods' own declarations.

Every default of policy search has exactly one definition. A method's hyper-parameters
are the fields of its frozen configuration, declared in the method's own file
(:mod:`robolearn.policy_search.methods`, collected by
:mod:`~robolearn.policy_search.registry`); :data:`METHOD_CONFIGS` maps the method names
to them. :class:`RunConfig` takes a method's hyper-parameters as flat keyword
arguments and resolves the ones left unset from the method's configuration, and
``robolearn search run`` generates its flags and help text from the field metadata
(``help``) of both.

Method configurations
---------------------
:class:`PGConfig`, :class:`NaturalConfig`, :class:`EMConfig`, :class:`CMAConfig`, and
one per further method. Constructing one validates it and raises
:class:`~robolearn.errors.ParameterError` naming the field.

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
from dataclasses import MISSING, dataclass, field, fields
from typing import Any

from robolearn.errors import ParameterError
from robolearn.policy_search.method import MAX_EPISODES, MethodConfig, check_fields
from robolearn.policy_search.method import param as _f
from robolearn.policy_search.methods.cma import CMAConfig as CMAConfig
from robolearn.policy_search.methods.em import EMConfig as EMConfig
from robolearn.policy_search.methods.natural import NaturalConfig as NaturalConfig
from robolearn.policy_search.methods.pg import PGConfig as PGConfig
from robolearn.policy_search.registry import configs
from robolearn.throw.profiles import PROFILES

# PGConfig, NaturalConfig, EMConfig and CMAConfig stay importable from here; their home
# (and API page) is their method's module.
__all__ = ["MAX_EPISODES", "METHODS", "METHOD_CONFIGS", "MethodConfig", "RunConfig",
           "check_fields", "field_default", "hyper_names", "method_config", "method_fields",
           "run_fields"]


#: Method name -> its configuration class, from the registry (in rank order).
METHOD_CONFIGS: dict[str, type[MethodConfig]] = configs()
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


@dataclass(frozen=True, init=False)
class RunConfig:
    """One experiment: a method, its hyper-parameters, the budget and the objective.

    ``RunConfig(method="reps", epsilon=1.0, trials=3)``: the method's hyper-parameters
    are flat keyword arguments; those left unset (or ``None``) take the method's
    default (from its configuration, see :data:`METHOD_CONFIGS`), and :attr:`hyper`
    holds the resolved configuration. Reading a hyper-parameter by name
    (``config.alpha``) gives its value, or ``None`` where the method does not take it.
    Setting one the method does not take raises
    :class:`~robolearn.errors.ParameterError`, as does any invalid value
    (construction validates; :meth:`validate` is kept for symmetry).
    Course defaults: pg, mean baseline, alpha 0.1, 10 trials x 100 iterations x 25
    episodes, mu_0 = 0, sigma_0 = 10.
    """

    method: str = _f("pg", "search method", check="choice", choices=METHODS)
    hyper: MethodConfig = field(default=None, metadata={  # type: ignore[assignment]
        "help": "the method's hyper-parameters (resolved)"})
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

    def __init__(self, **kwargs: Any) -> None:
        given = dict(kwargs)
        for f in fields(self):
            object.__setattr__(self, f.name, given.pop(f.name, field_default(f)))
        names = set(hyper_names())
        unknown = sorted(set(given) - names)
        if unknown:
            raise TypeError(f"RunConfig got an unexpected keyword argument {unknown[0]!r}")
        check_fields(self)
        if self.episodes > MAX_EPISODES:
            raise ParameterError(
                "trials", f"{self.trials} trials x {self.iterations} iterations x {self.samples} "
                f"episodes = {self.episodes:.3g} episodes, more than the budget of "
                f"{MAX_EPISODES:.0e} (the course set runs 1.5e5)")
        hyper = self.hyper
        if isinstance(hyper, MethodConfig) and type(hyper) is METHOD_CONFIGS[self.method]:
            cfg = hyper if not given else method_config(self.method, **(hyper.to_dict() | given))
        elif hyper is None:
            cfg = method_config(self.method, **given)
        else:
            raise ParameterError("hyper", f"must be a {METHOD_CONFIGS[self.method].__name__}, "
                                 f"got {hyper!r}")
        object.__setattr__(self, "hyper", cfg)
        need, who = cfg.min_samples()
        if self.samples < need:
            raise ParameterError("samples", f"{who} needs at least {need} episodes, got {self.samples}")
        if self.objective is not None:
            if not isinstance(self.objective, dict) or "kind" not in self.objective:
                raise ParameterError("objective", f"must be a spec dict with a 'kind', got "
                                     f"{self.objective!r}")
            # a private copy: the caller's dict must not change the frozen config
            object.__setattr__(self, "objective", json.loads(json.dumps(self.objective)))

    def __getattr__(self, name: str) -> Any:
        # a hyper-parameter by name: the method's value, None where it does not take it
        if name in _hyper_set():
            return getattr(self.__dict__.get("hyper"), name, None)
        raise AttributeError(f"'RunConfig' object has no attribute {name!r}")

    def validate(self) -> RunConfig:
        """Return self (construction already validated every field)."""
        return self

    def to_dict(self) -> dict[str, Any]:
        """Flat: the method, its hyper-parameters, the run's fields and the objective."""
        out: dict[str, Any] = {"method": self.method, **self.hyper.to_dict()}
        for f in fields(self):
            if f.name not in ("method", "hyper"):
                value = getattr(self, f.name)
                out[f.name] = json.loads(json.dumps(value)) if f.name == "objective" else value
        return out

    @classmethod
    def from_dict(cls, config: dict[str, Any]) -> RunConfig:
        """Rebuild from :meth:`to_dict` output; unknown keys are an error.

        A hyper-parameter stored as ``null`` (files of earlier versions list every
        method's) is left to the method.
        """
        data = config
        if not isinstance(data, dict):
            raise ParameterError("config", f"must be a JSON object, got {type(data).__name__}")
        known = ({f.name for f in fields(cls)} - {"hyper"}) | set(hyper_names())
        unknown = sorted(set(data) - known - {"robolearn_version"})
        if unknown:
            raise ParameterError("config", f"unknown keys {', '.join(unknown)}")
        try:
            return cls(**{k: v for k, v in data.items()
                          if k in known and not (v is None and k in _hyper_set())})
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
    """Every method's hyper-parameter names (the flat keyword set of :class:`RunConfig`)."""
    return list(method_fields())


def _hyper_set() -> frozenset[str]:
    return _HYPER


_HYPER = frozenset(hyper_names())


def run_fields() -> list[Any]:
    """The run-level fields of :class:`RunConfig` that the command line exposes."""
    return [f for f in fields(RunConfig) if f.metadata.get("cli")]


def field_default(f: Any) -> Any:
    return f.default if f.default is not MISSING else f.default_factory()
