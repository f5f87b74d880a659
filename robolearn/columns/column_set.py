"""Which regressor columns a fit has: :class:`ColumnSet`.

The inertial columns (10 per body) always come first; then one column per joint for each
:class:`~robolearn.columns.term.Term` of the set, in the terms' ``order``
(armature, viscous, Coulomb or a smooth form, Stribeck, ..., torque offsets last). The
regressor, the estimators, the excitation design, plausibility, diagnosis, ``robolearn
identify --columns`` and :func:`robolearn.simulate.simulate` (passive friction) all take one.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from robolearn.columns.term import TERMS, Term, parse_term
from robolearn.errors import ParameterError

__all__ = ["FLAG_TERMS", "ColumnSet", "as_column_set", "declared"]

#: The terms a boolean flag of the regressor switches on (the model-declared defaults).
FLAG_TERMS = ("armature", "viscous", "coulomb", "offsets")


def declared(flag: bool | None, values: np.ndarray, name: str) -> bool:
    """``flag`` if given, else whether the model declares a non-zero value for some joint."""
    if flag is None:
        return bool(np.any(np.asarray(values, dtype=float) != 0.0))
    if not isinstance(flag, bool | np.bool_):
        raise ParameterError(name, f"must be True, False or None (from the model), got {flag!r}")
    return bool(flag)


@dataclass(frozen=True)
class ColumnSet:
    """The per-joint terms of a regressor, beyond the always-present inertial columns.

    Parameters
    ----------
    terms
        :class:`~robolearn.columns.term.Term` instances (or their spec
        strings); stored sorted by their ``order``. Two terms of one slot (two Coulomb
        forms) are a :class:`~robolearn.errors.ParameterError`.
    """

    terms: tuple[Term, ...] = ()

    def __post_init__(self) -> None:
        if isinstance(self.terms, str | Term):
            raise ParameterError("columns", "terms must be a sequence of terms (use ColumnSet.parse "
                                            "for a spec string)")
        terms = tuple(parse_term(t) if isinstance(t, str) else t for t in self.terms)
        for t in terms:
            if not isinstance(t, Term):
                raise ParameterError("columns", f"not a column term: {t!r}")
        slots = [t.slot for t in terms]
        twice = sorted({s for s in slots if slots.count(s) > 1})
        if twice:
            raise ParameterError("columns", f"two terms fill the {', '.join(twice)} slot: "
                                            f"{', '.join(t.spec() for t in terms if t.slot in twice)}")
        terms = tuple(sorted(terms, key=lambda t: t.order))
        free = [t.non_negative for t in terms]
        if free != sorted(free, reverse=True):  # consistency.py puts the free-sign ones last
            raise ParameterError("columns", "free-sign terms must come after the non-negative ones")
        object.__setattr__(self, "terms", terms)

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def parse(cls, spec: str) -> ColumnSet:
        """From a comma-separated spec: ``"armature,viscous,tanh(0.05),offsets"``; ``""`` or
        ``"none"``: inertial columns only. Commas inside parentheses separate arguments."""
        if not isinstance(spec, str):
            raise ParameterError("columns", f"must be a spec string, got {spec!r}")
        parts, depth, cur = [], 0, ""
        for ch in spec:
            depth += (ch == "(") - (ch == ")")
            if ch == "," and depth == 0:
                parts.append(cur)
                cur = ""
            else:
                cur += ch
        parts.append(cur)
        parts = [p.strip() for p in parts if p.strip()]
        if parts == ["none"]:
            parts = []
        return cls(tuple(parse_term(p) for p in parts))

    @classmethod
    def from_flags(cls, mj_model, *, armature: bool | None = None, viscous: bool | None = None,
                   coulomb: bool | None = None, offsets: bool = False) -> ColumnSet:
        """The classic four switches: ``None`` reads the model file (a term is on exactly when
        the file declares a non-zero value for some joint), ``True``/``False`` force it."""
        n = mj_model.njnt
        on = {
            "armature": declared(armature, mj_model.dof_armature[:n], "armature"),
            "viscous": declared(viscous, mj_model.dof_damping[:n], "viscous"),
            "coulomb": declared(coulomb, mj_model.dof_frictionloss[:n], "coulomb"),
        }
        if not isinstance(offsets, bool | np.bool_):
            raise ParameterError("offsets", f"must be True or False, got {offsets!r}")
        on["offsets"] = bool(offsets)
        return cls(tuple(TERMS[k]() for k in FLAG_TERMS if on[k]))

    @classmethod
    def resolve(cls, mj_model, columns=None, *, armature: bool | None = None,
                viscous: bool | None = None, coulomb: bool | None = None,
                offsets: bool = False) -> ColumnSet:
        """``columns`` (a ColumnSet, a spec string or term list) or, when None, the flags."""
        if columns is None:
            return cls.from_flags(mj_model, armature=armature, viscous=viscous, coulomb=coulomb,
                                  offsets=offsets)
        given = [k for k, v in (("armature", armature), ("viscous", viscous), ("coulomb", coulomb))
                 if v is not None] + (["offsets"] if offsets else [])
        if given:
            raise ParameterError(given[0], "give either columns or the armature/viscous/coulomb/"
                                           "offsets switches, not both")
        return as_column_set(columns)

    # -- queries --------------------------------------------------------------------------
    def __contains__(self, slot: str) -> bool:
        return any(t.slot == slot for t in self.terms)

    def term(self, slot: str) -> Term | None:
        """The term filling ``slot`` (``"coulomb"``, ``"viscous"``, ...), or None."""
        return next((t for t in self.terms if t.slot == slot), None)

    @property
    def armature(self) -> bool:
        return "armature" in self

    @property
    def viscous(self) -> bool:
        return "viscous" in self

    @property
    def coulomb(self) -> bool:
        """Some Coulomb form (sign or smooth) is in the set."""
        return "coulomb" in self

    @property
    def offsets(self) -> bool:
        return "offsets" in self

    def flags(self) -> dict[str, bool]:
        """The classic switches (``summary["regressor_columns"]``)."""
        return {k: k in self for k in FLAG_TERMS}

    def spec(self) -> str:
        """The spec :meth:`parse` reads back (``"none"`` for inertial columns only)."""
        return ",".join(t.spec() for t in self.terms) or "none"

    def __str__(self) -> str:
        return self.spec()

    def with_term(self, term: Term) -> ColumnSet:
        """This set with ``term`` in its slot (replacing the slot's term if any)."""
        return ColumnSet((*tuple(t for t in self.terms if t.slot != term.slot), term))

    def without(self, slot: str) -> ColumnSet:
        return ColumnSet(tuple(t for t in self.terms if t.slot != slot))

    def names(self, joints: Iterable[str]) -> list[str]:
        """Parameter names of the per-joint columns, in column order."""
        joints = list(joints)
        return [name for t in self.terms for name in t.names(joints)]

    def n_free_sign(self, n_joints: int) -> int:
        """How many of the last columns may take either sign (torque offsets)."""
        return n_joints * sum(not t.non_negative for t in self.terms)

    def blocks(self, dq: np.ndarray, ddq: np.ndarray) -> list[np.ndarray]:
        """One (N, n, n) diagonal block per term: ``feature_j`` on joint ``j``'s row."""
        eye = np.eye(dq.shape[1])
        return [t.feature(dq, ddq)[:, :, None] * eye for t in self.terms]

    def truth(self, mj_model) -> list[np.ndarray]:
        """Each term's coefficients in the model file."""
        return [t.truth(mj_model) for t in self.terms]

    def torque(self, values: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """The joint forces (N, n) of these terms with stacked coefficients ``values``
        (``n`` per term, in column order)."""
        n = dq.shape[1]
        values = np.asarray(values, dtype=float).reshape(len(self.terms), n)
        out = np.zeros_like(dq)
        for t, v in zip(self.terms, values, strict=True):
            out = out + t.torque(v, dq, ddq)
        return out

    def to_dict(self) -> dict:
        return {"spec": self.spec(), **self.flags()}


def as_column_set(columns) -> ColumnSet:
    """A :class:`ColumnSet` from a ColumnSet, a spec string or a sequence of terms/specs."""
    if isinstance(columns, ColumnSet):
        return columns
    if isinstance(columns, str):
        return ColumnSet.parse(columns)
    if isinstance(columns, Term):
        return ColumnSet((columns,))
    try:
        terms = tuple(columns)
    except TypeError:
        raise ParameterError("columns", f"must be a ColumnSet, a spec string or terms, got {columns!r}") \
            from None
    return ColumnSet(terms)
