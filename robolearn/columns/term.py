"""One group of per-joint regressor columns (:class:`Term`) and the registry of their kinds.

Every term adds one column per joint to the regressor, ``feature_j(dq_j, ddq_j)`` on joint
``j``'s row and zero elsewhere, with one parameter per joint named ``<prefix>_<joint>``. A
friction model, the armature or a torque offset is one subclass of :class:`Term` in one
file of this package, registered with :func:`register`; the regressor, the estimators,
plausibility, the excitation design and :func:`robolearn.simulate.simulate` read everything
they need from it (its features and their derivatives, its sign rule, its value in a model
file, whether it can act as a passive force).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from robolearn.errors import ParameterError

__all__ = ["TERMS", "Term", "parse_term", "positive_scale", "register"]

#: Term class of each spec name (``"viscous"``, ``"tanh"``, ...), filled by :func:`register`.
TERMS: dict[str, type[Term]] = {}


def register(cls: type[Term]) -> type[Term]:
    """Class decorator: make ``cls`` known by its :attr:`Term.key` to :func:`parse_term`."""
    if cls.key in TERMS and TERMS[cls.key] is not cls:
        raise ValueError(f"two column terms named {cls.key!r}")  # a programming error
    TERMS[cls.key] = cls
    return cls


@dataclass(frozen=True)
class Term:
    """One per-joint column of the regressor (see the module docstring).

    Attributes
    ----------
    key
        Spec name (``robolearn identify --columns``) and registry key.
    prefix
        Parameter-name prefix (``Fv`` gives ``Fv_<joint>``).
    slot
        Terms sharing a slot exclude each other (every Coulomb form fills ``"coulomb"``).
    order
        Column position after the inertial columns (ascending); free-sign terms come last.
    what
        Words for messages (``"viscous friction"``).
    non_negative
        Its coefficients are physically non-negative (friction, rotor inertia).
    model_field
        The MuJoCo ``dof_*`` field holding its value in a model file, or None (value 0); a
        field's term is a default column exactly when the file declares a non-zero value.
    passive
        It depends on the velocity alone and may act as a passive force in a simulation.
    """

    key: ClassVar[str] = ""
    prefix: ClassVar[str] = ""
    slot: ClassVar[str] = ""
    order: ClassVar[int] = 0
    what: ClassVar[str] = ""
    non_negative: ClassVar[bool] = True
    model_field: ClassVar[str | None] = None
    passive: ClassVar[bool] = False

    def feature(self, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """The column of each joint per sample, shape of ``dq`` (N, n)."""
        raise NotImplementedError

    def d_dq(self, dq: np.ndarray) -> np.ndarray:
        """Derivative of :meth:`feature` with respect to ``dq`` (same shape)."""
        return np.zeros_like(dq)

    def d_ddq(self, dq: np.ndarray) -> np.ndarray:
        """Derivative of :meth:`feature` with respect to ``ddq`` (same shape)."""
        return np.zeros_like(dq)

    def truth(self, mj_model) -> np.ndarray:
        """The term's coefficient per joint in a model file (``model_field``, else zeros)."""
        n = mj_model.njnt
        if self.model_field is None:
            return np.zeros(n)
        return np.asarray(getattr(mj_model, self.model_field)[:n], dtype=float)

    def torque(self, values: np.ndarray, dq: np.ndarray, ddq: np.ndarray | None = None) -> np.ndarray:
        """The joint force ``values * feature`` this term adds for coefficients ``values``."""
        ddq = np.zeros_like(dq) if ddq is None else ddq
        return values * self.feature(dq, ddq)

    def arguments(self) -> tuple[float, ...]:
        """The term's own numbers (a velocity scale), in spec order."""
        return ()

    def spec(self) -> str:
        """The spec string :func:`parse_term` reads back: ``key`` or ``key(a, b)``."""
        args = self.arguments()
        return self.key if not args else f"{self.key}({', '.join(repr(float(a)) for a in args)})"

    def names(self, joints) -> list[str]:
        return [f"{self.prefix}_{j}" for j in joints]


def positive_scale(name: str, value) -> float:
    """A velocity scale: a finite number > 0, else a ParameterError naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, f"must be a positive velocity scale, got {value!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise ParameterError(name, f"must be a positive velocity scale, got {value!r}")
    return v


_SPEC = re.compile(r"^\s*([a-z_]+)\s*(?:\(([^()]*)\))?\s*$")


def parse_term(text: str) -> Term:
    """A term from its spec (``"viscous"``, ``"tanh(0.05)"``); an unknown name or bad
    arguments are a :class:`~robolearn.errors.ParameterError` naming ``columns``."""
    m = _SPEC.match(str(text))
    if not m or m.group(1) not in TERMS:
        raise ParameterError("columns", f"unknown column term {text!r} (known: {', '.join(sorted(TERMS))}; "
                                        "arguments in parentheses, e.g. tanh(0.05))")
    cls = TERMS[m.group(1)]
    raw = [a for a in (m.group(2) or "").split(",") if a.strip()]
    try:
        args = [float(a) for a in raw]
    except ValueError:
        raise ParameterError("columns", f"{text!r}: arguments must be numbers") from None
    try:
        return cls(*args)
    except TypeError:
        raise ParameterError("columns", f"{text!r}: wrong number of arguments for {cls.key}") from None
    except ParameterError as exc:  # a bad velocity scale: name the spec it came from
        raise ParameterError("columns", f"{text!r}: {exc.name} {exc.message}") from None
