"""The regressor columns of a real log, chosen by validation: :func:`choose_columns`.

A model file's friction and armature (what the default columns follow) describe its
simulation, not the robot the log comes from: a real arm has torque offsets and smooth dry
friction the file may not declare, and a link-side torque sensor sees no rotor inertia. For
real data (:func:`robolearn.identification.identify` with a robot log, or metadata whose
source is not a simulation) the columns are therefore chosen from {offsets, viscous,
smooth Coulomb ``tanh(dq / v)`` with ``v`` from :data:`VELOCITIES`, armature (motor-side
torque only)} by forward selection on a contiguous validation split of the training samples:
a term joins when it lowers the mean validation nMSE by at least :data:`MIN_GAIN`
(relative). Each step is recorded, so that the result says what was chosen and why.

The inertial regressor is built once; each candidate costs one column-scaled least squares.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn.columns import Armature, ColumnSet, Offsets, TanhCoulomb, Term, Viscous
from robolearn.errors import ParameterError
from robolearn.estimation.metrics import nmse
from robolearn.identification.regressor import TorqueRegressor

__all__ = ["MIN_GAIN", "TORQUE_SIDES", "VALIDATION", "VELOCITIES", "ColumnChoice", "check_torque_side",
           "choose_columns"]

#: Velocity scales (joint velocity units) tried for the smooth Coulomb term.
VELOCITIES = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2)
#: Relative decrease of the mean validation nMSE a term must bring to join.
MIN_GAIN = 0.02
#: Share of the training samples (the last ones) that validates the choice.
VALIDATION = 0.3
#: What a torque sensor measures: at the motor (it sees rotor inertia) or at the link.
TORQUE_SIDES = ("motor", "link")


@dataclass(frozen=True)
class ColumnChoice:
    """The chosen column set, each forward step and the reason in words."""

    columns: ColumnSet
    baseline: float
    steps: tuple[dict, ...]
    torque_side: str

    @property
    def reason(self) -> str:
        """One sentence: the chosen terms with their validation gains, or why none joined."""
        tail = ("armature not tried (link-side torque)" if self.torque_side == "link" else "")
        if not self.steps:
            head = (f"columns chosen by validation: none beyond the inertial ones (no term lowers the "
                    f"validation nMSE {self.baseline:.3g} by {MIN_GAIN:.0%})")
        else:
            gains = ", ".join(f"{s['term']} ({s['before']:.3g} -> {s['after']:.3g})" for s in self.steps)
            head = (f"columns chosen by validation on the last {VALIDATION:.0%} of the training "
                    f"samples: {self.columns.spec()}; mean validation nMSE per added term: {gains}")
        return head + (f"; {tail}" if tail else "")

    def to_dict(self) -> dict:
        return {"columns": self.columns.spec(), "baseline_nmse": self.baseline, "steps": list(self.steps),
                "torque_side": self.torque_side, "min_gain": MIN_GAIN, "validation": VALIDATION,
                "reason": self.reason}


def check_torque_side(torque_side: str | None) -> str | None:
    if torque_side is not None and torque_side not in TORQUE_SIDES:
        raise ParameterError("torque_side", f"must be one of {', '.join(TORQUE_SIDES)}, got "
                                            f"{torque_side!r}")
    return torque_side


def _candidates(torque_side: str) -> list[list[Term]]:
    groups: list[list[Term]] = [[Offsets()], [Viscous()], [TanhCoulomb(v) for v in VELOCITIES]]
    if torque_side == "motor":
        groups.append([Armature()])
    return groups


def choose_columns(robot, X: np.ndarray, U: np.ndarray, *, torque_side: str = "motor") -> ColumnChoice:
    """Forward selection of the per-joint columns on ``X = [q, dq, ddq]``, ``U`` (see the
    module docstring). ``torque_side="link"`` never tries armature."""
    check_torque_side(torque_side)
    reg = TorqueRegressor(robot, columns=ColumnSet())
    n = reg.n_joints
    X, U = np.asarray(X, dtype=float), np.asarray(U, dtype=float)
    split = round(X.shape[0] * (1 - VALIDATION))
    if split < 2 or X.shape[0] - split < 2:
        raise ParameterError("data", f"{X.shape[0]} samples are too few to choose columns by validation")
    parts = []
    for rows in (slice(0, split), slice(split, None)):
        q, dq, ddq = X[rows, :n], X[rows, n:2 * n], X[rows, 2 * n:]
        parts.append((reg.inertial(q, dq, ddq), dq, ddq, U[rows]))

    def score(cs: ColumnSet) -> float:
        (Yt, dqt, ddqt, Ut), (Yv, dqv, ddqv, Uv) = parts
        At = np.concatenate([Yt, *cs.blocks(dqt, ddqt)], axis=2).reshape(-1, Yt.shape[2] + n * len(cs.terms))
        Av = np.concatenate([Yv, *cs.blocks(dqv, ddqv)], axis=2).reshape(-1, At.shape[1])
        scale = np.linalg.norm(At, axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        theta = np.linalg.lstsq(At / scale, Ut.ravel(), rcond=1e-10)[0] / scale
        with np.errstate(all="ignore"):
            return float(np.mean(nmse(Uv, (Av @ theta).reshape(Uv.shape))))

    current, best = ColumnSet(), score(ColumnSet())
    baseline, steps = best, []
    groups = _candidates(torque_side)
    while groups:
        trials = [(score(current.with_term(t)), k, t) for k, g in enumerate(groups) for t in g]
        value, k, term = min(trials, key=lambda x: (x[0], x[1]))
        if not value <= (1.0 - MIN_GAIN) * best:
            break
        steps.append({"term": term.spec(), "before": best, "after": value})
        current, best = current.with_term(term), value
        groups.pop(k)
    coulomb = current.term("coulomb")
    if coulomb is not None:  # its velocity scale again, now that the other terms are in
        value, term = min(((score(current.with_term(TanhCoulomb(v))), TanhCoulomb(v)) for v in VELOCITIES),
                          key=lambda x: x[0])
        if value < best:
            steps.append({"term": term.spec(), "before": best, "after": value,
                          "note": f"velocity scale re-chosen (was {coulomb.spec()})"})
            current, best = current.with_term(term), value
    return ColumnChoice(current, baseline, tuple(steps), torque_side)
