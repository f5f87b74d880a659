"""Physical plausibility of identified parameters, with the reasons when it fails.

A standard parameter vector is *physically consistent* when, for every body,
the mass is non-negative, the rotational inertia about the centre of mass is
positive definite and its principal moments satisfy the triangle inequalities
(equivalently, the 4 x 4 pseudo-inertia is positive definite; Wensing, Kim &
Slotine 2017), the centre of mass lies within a bound of its joint frame, and
armature and friction coefficients are non-negative. :func:`violations` names
every failed condition per body or joint.

Base parameters (OLS, WLS) are plausible when some consistent standard vector
projects onto them; :func:`base_violations` decides that with a small
semidefinite program and reports the base parameters that no consistent vector
reaches. A verdict needs identified, finite numbers: non-finite or unidentified
estimates are violations in themselves, and a solver failure is reported as
"undecided", never as plausible.
"""

from __future__ import annotations

import numpy as np

from robolearn import validate
from robolearn.columns import TERMS

__all__ = ["COM_BOUND", "base_violations", "listed", "physically_consistent", "violations"]

#: Default bound (m) on the distance of a body's centre of mass from its joint frame.
COM_BOUND = 2.0


def listed(names, limit: int = 6) -> str:
    """``a, b, c and 4 more``: a readable prefix of a long list of parameter names."""
    names = list(names)
    head = ", ".join(names[:limit])
    return head if len(names) <= limit else f"{head} and {len(names) - limit} more"


def _rel_tol(x: float) -> float:
    return 1e-9 * max(1.0, abs(x))


def violations(reg, pi: np.ndarray, *, com_bound: float = COM_BOUND, rtol: float = 1e-7) -> list[str]:
    """Violated consistency conditions of a standard parameter vector, one string each.

    Parameters
    ----------
    reg
        The :class:`~robolearn.identification.regressor.TorqueRegressor` defining the order.
    pi
        Standard parameters (``reg.n_parameters``).
    com_bound
        Largest allowed distance (m) of a centre of mass from its joint frame.
    rtol
        Relative tolerance of the eigenvalue tests (round-off of an SDP solution).
    """
    from robolearn.identification.regressor import TorqueRegressor

    validate.instance("reg", reg, TorqueRegressor)
    pi = validate.array("pi", pi, finite=False)
    com_bound = validate.positive("com_bound", com_bound)
    rtol = validate.non_negative("rtol", rtol)
    out: list[str] = []
    if pi.shape != (reg.n_parameters,):
        return [f"expected {reg.n_parameters} parameters, got shape {pi.shape}"]
    bad = [reg.names[i] for i in np.flatnonzero(~np.isfinite(pi))]
    if bad:
        return [f"non-finite parameters: {listed(bad)}"]
    for k, link in enumerate(reg.robot.link_names):
        m, h = pi[10 * k], pi[10 * k + 1 : 10 * k + 4]
        Ixx, Ixy, Iyy, Ixz, Iyz, Izz = pi[10 * k + 4 : 10 * k + 10]
        I_o = np.array([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
        scale = max(abs(m), np.abs(I_o).max(), np.abs(h).max())
        if scale == 0.0:
            continue  # an inertia-free intermediate joint of a multi-joint body
        if m < -_rel_tol(scale):
            out.append(f"body {link}: negative mass {m:.6g} kg")
            continue
        if m <= _rel_tol(scale):
            if np.abs(h).max() > _rel_tol(scale) or np.abs(I_o).max() > _rel_tol(scale):
                out.append(f"body {link}: zero mass with non-zero first or second moments")
            continue
        c = h / m
        dist = float(np.linalg.norm(c))
        if dist > com_bound:
            out.append(f"body {link}: centre of mass {dist:.4g} m from its joint frame "
                       f"(outside the bound {com_bound:g} m)")
        I_c = I_o - m * (dist**2 * np.eye(3) - np.outer(c, c))
        ev = np.linalg.eigvalsh(I_c)
        tol = rtol * max(float(np.abs(ev).max()), 1e-12)
        if ev[0] <= -tol:
            out.append(f"body {link}: inertia about the centre of mass is not positive semidefinite "
                       f"(principal moments {', '.join(f'{e:.4g}' for e in ev)} kg m^2)")
        elif ev[0] + ev[1] < ev[2] - tol:
            out.append(f"body {link}: principal moments {', '.join(f'{e:.4g}' for e in ev)} kg m^2 "
                       "violate the triangle inequality")
    for term, sl in reg.term_slices():  # friction and armature: non-negative
        if not term.non_negative:
            continue
        for joint, v in zip(reg.robot.joint_names, pi[sl], strict=True):
            if v < -_rel_tol(v):
                out.append(f"joint {joint}: negative {term.what} {v:.6g}")
    return out


def base_violations(
    reg,
    base,
    theta: np.ndarray,
    *,
    identified: np.ndarray | None = None,
    fixed: dict[int, float] | None = None,
    solver: str = "CLARABEL",
    rtol: float = 1e-6,
) -> list[str]:
    """Why no physically consistent standard vector has the base parameters ``theta``.

    Returns an empty list when one exists. Unidentified or non-finite base parameters
    are reasons in themselves (a verdict needs identified numbers), and a solver that
    cannot decide is reported as such.
    """
    theta = np.asarray(theta, dtype=float)
    if identified is not None and not np.all(identified):
        names = [base.names[i] for i in np.flatnonzero(~np.asarray(identified))]
        return [f"not identifiable from these data: {len(names)} base parameters are not "
                f"determined ({listed(names)})"]
    if not np.all(np.isfinite(theta)):
        names = [base.names[i] for i in np.flatnonzero(~np.isfinite(theta))]
        return [f"non-finite base parameters: {listed(names)}"]
    import cvxpy as cp

    from robolearn.identification.consistency import linear_consistent_variables

    pi, _ = linear_consistent_variables(reg)  # one sparse map: a fast compile
    fixed = fixed or {}
    free = np.setdiff1d(np.arange(reg.n_parameters), np.array(sorted(fixed), dtype=int))
    scale = max(1.0, float(np.abs(theta).max()))
    t = cp.Variable()
    gap = base.projection @ pi[free] - theta
    constraints = [cp.abs(gap) <= t] + [pi[i] == v for i, v in fixed.items()]
    problem = cp.Problem(cp.Minimize(t), constraints)
    try:
        problem.solve(solver=solver)
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as exc:  # any solver failure (even a pyo3 panic): undecided, never plausible
        return [f"plausibility undecided: solver {solver} failed ({type(exc).__name__})"]
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or pi.value is None:
        return [f"plausibility undecided: solver {solver} returned status {problem.status}"]
    if problem.value <= rtol * scale:
        return []
    out = _sign_violations(base, theta, scale)
    dist = np.abs(base.projection @ np.asarray(pi.value)[free] - theta)
    worst = np.argsort(dist)[::-1][: min(3, dist.size)]
    named = "; ".join(f"{base.names[i]} (off by {dist[i]:.3g})" for i in worst if dist[i] > rtol * scale)
    return [*out, f"no physically consistent parameters reproduce these base parameters; "
                  f"closest consistent set misses {named}"]


#: Parameter prefixes whose values are non-negative, with their words: masses and every
#: non-negative column term (armature, viscous/Coulomb/Stribeck friction, ...).
_NON_NEGATIVE = {"m": "mass", **{t.prefix: t.what for t in TERMS.values() if t.non_negative}}


def _sign_violations(base, theta: np.ndarray, scale: float) -> list[str]:
    """Base parameters that are sums of masses (or of one joint's armature/friction) with
    positive weights, yet negative: named per body or joint."""
    out = []
    for k, row in enumerate(base.projection):
        nz = np.flatnonzero(row)
        kinds = {base.standard_names[i].split("_", 1)[0] for i in nz}
        if len(kinds) != 1 or np.any(row[nz] <= 0) or theta[k] >= -1e-9 * scale:
            continue
        kind = kinds.pop()
        if kind not in _NON_NEGATIVE:
            continue
        owners = [base.standard_names[i].split("_", 1)[1] for i in nz]
        one, many = ("body", "bodies") if kind == "m" else ("joint", "joints")
        who = f"{one} {owners[0]}" if len(owners) == 1 else f"{many} {', '.join(owners)}"
        unit = " kg" if kind == "m" else ""
        total = "" if len(owners) == 1 else "total "
        out.append(f"{who}: negative {total}{_NON_NEGATIVE[kind]} {theta[k]:.4g}{unit} (base "
                   f"parameter {base.names[k]})")
    return out


def physically_consistent(
    reg,
    base,
    theta: np.ndarray,
    *,
    rtol: float = 1e-6,
    solver: str = "CLARABEL",
    fixed: dict[int, float] | None = None,
) -> bool:
    """Whether some physically consistent standard vector projects onto ``theta``.

    Solves ``min |K pi - theta|`` over consistent ``pi`` and compares the distance with
    ``rtol * max(1, |theta|)``; non-finite ``theta`` or a solver failure give False
    (:func:`base_violations` says why).
    ``fixed`` maps standard-parameter indices to held values; ``base`` then
    describes the remaining (free) parameters in index order.
    """
    return not base_violations(reg, base, theta, fixed=fixed, solver=solver, rtol=rtol)

