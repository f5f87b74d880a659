"""Objectives the runner can optimise, described by JSON-able specs.

A spec is a small dict, so a run directory's ``config.json`` says exactly what was
optimised and a worker process (local pool or Dask) can rebuild the objective:

- ``{"kind": "throw", "profile": "course" | "physical"}`` - the ball-throwing task
  (:class:`robolearn.throw.ThrowEnv`), 10 DMP weights;
- ``{"kind": "quadratic", ...}`` - :class:`Quadratic`, a test problem with a known
  gradient.

Every objective follows the :class:`Objective` protocol: ``dim``, ``spec()`` and
``evaluate(thetas) -> (rewards, diverged)``, the rewards of a ``(B, D)`` batch and a
per-episode divergence flag (never raising on overflow). The reward of a row must
depend only on that row, never on the batch it came in: the runner batches the
episodes of many trials (and configurations) into one call and promises the numbers of
evaluating each trial on its own.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.throw.profiles import PROFILES

__all__ = ["CallableObjective", "Objective", "Quadratic", "ThrowObjective",
           "as_objective", "from_spec"]


@runtime_checkable
class Objective(Protocol):
    """What the runner optimises (maximises)."""

    dim: int

    def spec(self) -> dict[str, Any]:
        """A JSON-able description (``{"kind": ...}``) from which :func:`from_spec` rebuilds it."""
        ...

    def evaluate(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rewards (B,) and divergence flags (B,) of a batch of parameter vectors (B, D)."""
        ...


class Quadratic:
    """R(theta) = offset - sum_k scale_k (theta_k - center_k)^2, batched.

    The expected return under N(mu, diag sigma^2) is
    ``offset - sum scale (mu - center)^2 - sum scale sigma^2``, so the true gradient
    of J with respect to mu is ``-2 scale (mu - center)`` and with respect to sigma
    ``-2 scale sigma`` (see :meth:`expected_return`, :meth:`true_gradient`).

    ``diverge_radius`` (optional) makes episodes with ``max |theta| > radius`` report
    divergence with a NaN return, to test the runner's handling of a diverging simulator.
    """

    def __init__(self, center, scale=1.0, offset: float = 0.0, diverge_radius: float | None = None):
        self.center = validate.array("center", center, min_size=1).reshape(-1)
        scale = validate.array("scale", scale)
        if scale.size not in (1, self.center.size) or (scale.size > 1 and scale.ndim > 1):
            raise ParameterError("scale", f"needs one value or {self.center.size}, got shape {scale.shape}")
        self.scale = np.broadcast_to(scale.reshape(-1), self.center.shape).copy()
        self.offset = validate.finite("offset", offset)
        self.diverge_radius = (None if diverge_radius is None
                               else validate.positive("diverge_radius", diverge_radius))

    @property
    def dim(self) -> int:
        return self.center.size

    def spec(self) -> dict[str, Any]:
        return {
            "kind": "quadratic",
            "center": self.center.tolist(),
            "scale": self.scale.tolist(),
            "offset": self.offset,
            "diverge_radius": self.diverge_radius,
        }

    def _check(self, name: str, value, *, finite: bool = True) -> np.ndarray:
        """``value`` as an array of shape ``(D,)`` (``(N, D)`` too for ``thetas``)."""
        arr = validate.array(name, value, ndim=(1, 2) if name == "thetas" else 1, finite=finite)
        if arr.shape[-1] != self.dim:
            raise ParameterError(name, f"must have {self.dim} columns, got shape {arr.shape}")
        return arr

    def evaluate(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        thetas = np.atleast_2d(self._check("thetas", thetas, finite=False))
        with np.errstate(over="ignore", invalid="ignore"):
            r = self.offset - np.sum(self.scale * (thetas - self.center) ** 2, axis=1)
        bad = ~np.isfinite(r)
        if self.diverge_radius is not None:
            bad |= np.max(np.abs(thetas), axis=1) > self.diverge_radius
        return np.where(bad, np.nan, r), bad

    def __call__(self, thetas: np.ndarray) -> np.ndarray:
        return self.evaluate(thetas)[0]

    def _sigma(self, sigma) -> np.ndarray:
        """A spread: one number or one per dimension."""
        arr = validate.array("sigma", sigma)
        if arr.size != 1 and arr.shape != (self.dim,):
            raise ParameterError("sigma", f"needs one value or {self.dim}, got shape {arr.shape}")
        return arr

    def expected_return(self, mu: np.ndarray, sigma: np.ndarray) -> float:
        mu, sigma = self._check("mu", mu), self._sigma(sigma)
        return float(
            self.offset - np.sum(self.scale * (mu - self.center) ** 2) - np.sum(self.scale * sigma**2)
        )

    def true_gradient(self, mu: np.ndarray, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(dJ/dmu, dJ/dsigma) in closed form."""
        mu, sigma = self._check("mu", mu), self._sigma(sigma)
        return -2.0 * self.scale * (mu - self.center), -2.0 * self.scale * sigma


class ThrowObjective:
    """Adapter around :class:`robolearn.throw.ThrowEnv` giving (returns, diverged)."""

    def __init__(self, profile: str) -> None:
        if profile not in PROFILES:
            raise ParameterError("profile", f"unknown profile {profile!r}; choose one of "
                                 f"{', '.join(PROFILES)}")
        from robolearn.throw import ThrowEnv

        self.profile = profile
        self.env = ThrowEnv(profile=profile)
        self.dim = 10

    def spec(self) -> dict[str, Any]:
        return {"kind": "throw", "profile": self.profile}

    def evaluate(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        thetas = np.atleast_2d(validate.array("thetas", thetas, ndim=(1, 2), finite=False))
        rewards, diverged = self.env.evaluate(thetas)  # a ThrowBatch unpacks as the pair
        rewards = np.asarray(rewards, float).reshape(-1)
        diverged = np.asarray(diverged, bool).reshape(-1) | ~np.isfinite(rewards)
        return rewards, diverged

    def __call__(self, thetas: np.ndarray) -> np.ndarray:
        return self.evaluate(thetas)[0]


class CallableObjective:
    """Wrap a plain ``f(thetas (B, D)) -> (B,)``; non-finite returns count as diverged."""

    def __init__(self, func: Callable[[np.ndarray], np.ndarray], dim: int) -> None:
        self.func = func
        self.dim = int(dim)

    def spec(self) -> dict[str, Any]:
        name = getattr(self.func, "__qualname__", type(self.func).__name__)
        return {"kind": "callable", "name": str(name), "dim": self.dim}

    def evaluate(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        thetas = validate.array("thetas", thetas, ndim=(1, 2), finite=False)
        if thetas.shape[-1] != self.dim:
            raise ParameterError("thetas", f"must have {self.dim} columns, got shape {thetas.shape}")
        with np.errstate(all="ignore"):
            r = np.asarray(self.func(np.atleast_2d(thetas)), float).reshape(-1)
        return r, ~np.isfinite(r)


_CACHE: dict[str, Any] = {}


def from_spec(spec: dict[str, Any]) -> Any:
    """Build (and cache per process) the objective a spec describes."""
    kind = spec.get("kind")
    if kind == "throw":
        key = f"throw:{spec.get('profile')}"
        if key not in _CACHE:
            _CACHE[key] = ThrowObjective(str(spec.get("profile")))
        return _CACHE[key]
    if kind == "quadratic":
        return Quadratic(
            spec["center"], spec.get("scale", 1.0), spec.get("offset", 0.0),
            spec.get("diverge_radius"),
        )
    raise ParameterError("objective", f"cannot rebuild objective of kind {kind!r} from its spec")


def as_objective(objective: Any, profile: str = "course") -> Any:
    """Normalise ``None`` (the throwing task of ``profile``), a spec, or an object."""
    if objective is None:
        return from_spec({"kind": "throw", "profile": profile})
    if isinstance(objective, dict):
        return from_spec(objective)
    if hasattr(objective, "evaluate") and hasattr(objective, "spec"):
        return objective
    if callable(objective):
        dim = getattr(objective, "dim", None)
        if dim is None:
            raise ParameterError("objective", "a plain callable needs a `dim` attribute")
        return CallableObjective(objective, dim)
    raise ParameterError("objective", f"unsupported objective {objective!r}")
