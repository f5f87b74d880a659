"""What a search method declares: its frozen configuration and its ask/tell object.

A search method is one file in :mod:`robolearn.policy_search.methods` that defines a
configuration (a frozen :class:`MethodConfig` whose fields carry each default with its
help text, once) and a :class:`SearchMethod` subclass registered with
:func:`robolearn.policy_search.registry.register`. Everything else derives from that
declaration: the run configuration's hyper-parameters, the CLI flags and their help,
the keyword signature of the class, legend labels and the minimum batch size.

One iteration of every method is::

    thetas = method.ask()            # (N, D) parameter vectors to try
    method.tell(thetas, returns)     # returns: (N,), higher is better

A method's state follows from its seed and the returns it was told: the experiment
runner resumes a run by replaying the logged iterations
(:mod:`~robolearn.policy_search.rundir`), never by unpickling it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.policy_search import distribution as dist

__all__ = ["MAX_EPISODES", "MethodConfig", "SearchMethod", "check_fields", "param"]

#: Most episodes (trials x iterations x samples) one run may ask for: about a day of the
#: throwing task on one machine; the course figure set runs 1.5e5.
MAX_EPISODES = 10**8


def param(default: Any, help: str, **meta: Any) -> Any:
    """A configuration field: its default, its help text and its check (``check=...``).

    ``needs="flag"`` marks a hyper-parameter that only acts while the boolean field
    ``flag`` is on (the CLI refuses it otherwise); ``choices`` go with ``check="choice"``.
    """
    return field(default=default, metadata={"help": help, **meta})


def check_fields(obj: Any) -> None:
    """Validate every field of a config dataclass from its metadata ``check``.

    ``check`` is one of ``bool``, ``choice`` (with ``choices``), ``positive``,
    ``non_negative``, ``finite``, ``count`` (integer >= 1), ``seed`` (integer >= 0),
    ``unit`` (a number in [0, 1]); a failure raises :class:`ParameterError` naming the
    field. A numpy bool becomes a Python bool.
    """
    for f in fields(obj):
        kind = f.metadata.get("check")
        value = getattr(obj, f.name)
        if kind is None or (value is None and f.default is None):  # None: the default
            continue
        if kind == "bool":
            object.__setattr__(obj, f.name, validate.flag(f.name, value))
        elif kind == "choice":
            choices = f.metadata["choices"]
            if not isinstance(value, str) or value not in choices:
                raise ParameterError(f.name, f"unknown {f.name} {value!r}; choose one of "
                                     f"{', '.join(choices)}")
        elif kind in ("positive", "non_negative", "finite", "unit"):
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(f.name, f"must be a number, got {value!r}")
            if kind == "unit":
                validate.finite(f.name, value)
                if not 0.0 <= value <= 1.0:
                    raise ParameterError(f.name, f"must lie in [0, 1], got {value!r}")
            else:
                getattr(validate, kind)(f.name, value)
        elif kind == "seed":  # strict: 2.0 in a config file is a typo, not a seed or a count
            validate.seed(f.name, value, strict=True)
        elif kind == "count":
            validate.integer(f.name, value, minimum=1, maximum=MAX_EPISODES, strict=True)


@dataclass(frozen=True)
class MethodConfig:
    """Base of the per-method hyper-parameter sets (frozen; construction validates)."""

    method: ClassVar[str] = "base"

    def __post_init__(self) -> None:
        check_fields(self)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def min_samples(self) -> tuple[int, str]:
        """Fewest episodes per iteration this configuration works with, and who needs them."""
        return 1, f"method {self.method}"

    def label(self) -> str:
        """Short legend label (plots, report)."""
        values = ", ".join(f"{f.name}={_short(getattr(self, f.name))}" for f in fields(self))
        return f"{self.method} ({values})" if values else self.method


def _short(value: Any) -> str:
    if isinstance(value, bool):
        return "on" if value else "off"
    return f"{value:g}" if isinstance(value, float) else str(value)


class SearchMethod:
    """Common part: a search distribution (diagonal Gaussian here), N samples per iteration.

    Subclasses set :attr:`Config` (their :class:`MethodConfig`) and implement
    :meth:`_update`; the keyword arguments of the constructor are the fields of
    ``Config`` (its defaults; :func:`~robolearn.policy_search.registry.register`
    writes them into the class's signature). The hyper-parameters are read from
    :attr:`config` (``method.alpha`` is ``method.config.alpha``).
    """

    name: ClassVar[str] = "base"
    Config: ClassVar[type[MethodConfig]] = MethodConfig
    #: Position in the method lists (CLI choices, docs tables); lower first.
    rank: ClassVar[int] = 100

    def __init__(self, mu0, sigma0, samples: int = 25,
                 seed: int | np.random.Generator = 0, **hyper: Any) -> None:
        try:
            self.config = self.Config(**hyper)
        except TypeError as exc:  # an unknown keyword
            raise ParameterError("hyper", f"{type(self).__name__}: {exc}") from None
        need, who = self.config.min_samples()
        n = validate.integer("samples", samples, minimum=1)
        if n < need:
            raise ParameterError("samples", f"{who} needs at least {need} episodes, got {n}")
        try:
            self.dist = self._distribution(mu0, sigma0, seed)
        except ParameterError as exc:  # named as this class's arguments
            raise type(exc)({"mu": "mu0", "sigma": "sigma0"}.get(exc.name, exc.name),
                            exc.message) from None
        self.samples = int(n)
        self.iteration = 0
        self._setup()

    def _distribution(self, mu0, sigma0, seed) -> Any:
        return dist.DiagonalGaussian(mu0, sigma0, seed)

    def _setup(self) -> None:
        """Hook after the distribution exists (e.g. CMA-ES builds its strategy)."""

    def __getattr__(self, name: str) -> Any:
        # the hyper-parameters, read from the configuration (one definition)
        cfg = self.__dict__.get("config")
        if cfg is not None and name in {f.name for f in fields(cfg)}:
            return getattr(cfg, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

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
        return {"method": self.name, "samples": self.samples} | self.config.to_dict()
