"""Friction a simulation applies as a passive joint force: :class:`PassiveFriction`.

The same :class:`~robolearn.columns.term.Term` that is a regressor column acts in the physics
as ``-values * feature(dq)`` (for instance ``-Fc tanh(dq / v)``), so that a simulated data set
is explained exactly by the regressor with that column. :func:`robolearn.simulate.simulate`
records it in the data's metadata (``passive_friction``), and
:func:`robolearn.identification.identify` reads it back (:func:`passive_friction`): the
columns join the fit and the coefficients its truth.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from robolearn.columns.term import Term, parse_term
from robolearn.errors import ParameterError

__all__ = ["METADATA_KEY", "PassiveFriction", "passive_friction"]

#: Metadata key of the passive friction a simulation applied.
METADATA_KEY = "passive_friction"


@dataclass(frozen=True)
class PassiveFriction:
    """Velocity-dependent column terms with their coefficients, as a passive force.

    Parameters
    ----------
    terms
        Mapping of a term (or its spec, ``"tanh(0.05)"``) to its coefficient: one number for
        every joint, or one per joint. Each term must depend on the velocity alone
        (``Term.passive``: viscous, a smooth Coulomb form, smoothed Stribeck) and be
        non-negative (a passive force only dissipates).
    """

    terms: Mapping | tuple = ()

    def __post_init__(self) -> None:
        items = self.terms.items() if isinstance(self.terms, Mapping) else tuple(self.terms)
        out = []
        for key, value in items:
            term = parse_term(key) if isinstance(key, str) else key
            if not isinstance(term, Term):
                raise ParameterError("passive", f"not a column term: {key!r}")
            if not term.passive:
                raise ParameterError("passive", f"{term.spec()} is not a smooth function of the "
                                                "velocity alone, so it cannot act as a passive force")
            try:
                v = np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                raise ParameterError("passive", f"{term.spec()}: coefficients must be numbers, "
                                                f"got {value!r}") from None
            if v.ndim > 1 or not np.all(np.isfinite(v)) or np.any(v < 0):
                raise ParameterError("passive", f"{term.spec()}: coefficients must be finite and "
                                                f">= 0 (one, or one per joint), got {value!r}")
            out.append((term, tuple(np.atleast_1d(v).tolist()) if v.ndim else float(v)))
        slots = [t.slot for t, _ in out]
        if len(set(slots)) != len(slots):
            raise ParameterError("passive", "two terms of one kind (e.g. two Coulomb forms)")
        object.__setattr__(self, "terms", tuple(out))

    def __bool__(self) -> bool:
        return bool(self.terms)

    def coefficients(self, n: int) -> list[tuple[Term, np.ndarray]]:
        """Each term with its coefficient per joint (a scalar broadcast to ``n``)."""
        out = []
        for term, value in self.terms:
            v = np.asarray(value, dtype=float)
            if v.ndim and v.size != n:
                raise ParameterError("passive", f"{term.spec()}: {v.size} coefficients for {n} joints")
            out.append((term, np.broadcast_to(v, (n,)).astype(float)))
        return out

    def force(self, dq: np.ndarray, n: int | None = None) -> np.ndarray:
        """The friction force (the regressor's sign: opposing the motion is ``-force``)."""
        dq = np.asarray(dq, dtype=float)
        zero = np.zeros_like(dq)
        out = zero
        for term, v in self.coefficients(dq.shape[-1] if n is None else n):
            out = out + v * term.feature(dq, zero)
        return out

    def to_metadata(self, n: int) -> list[dict]:
        return [{"term": t.spec(), "values": v.tolist()} for t, v in self.coefficients(n)]


def passive_friction(metadata: Mapping | None, n: int) -> dict[Term, np.ndarray]:
    """The passive friction a data set's metadata records: term -> coefficients (n,)."""
    entries = (metadata or {}).get(METADATA_KEY) or []
    out = {}
    for entry in entries:
        try:
            term = parse_term(entry["term"])
            values = np.asarray(entry["values"], dtype=float).reshape(n)
        except (KeyError, TypeError, ValueError, ParameterError):
            raise ParameterError("metadata", f"{METADATA_KEY}: unreadable entry {entry!r}") from None
        out[term] = values
    return out
