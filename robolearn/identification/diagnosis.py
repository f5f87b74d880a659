"""Why a fit leaves torque unexplained: the noise floor, and the cause when it is above it.

A joint's (held-out) nMSE is compared with its *noise floor*, the nMSE that the
measurement noise alone leaves:

- from the data set's metadata, when the simulator recorded its noise levels
  (``metadata["noise"]``): the torque noise ``sigma_u^2 / var(u_j)`` plus the noise of
  ``q, dq, ddq`` propagated through the fitted model (:func:`metadata_noise_floor`; when
  the derivatives were estimated from noisy positions, the same Savitzky-Golay filter
  is applied to the position noise first);
- from a robot log's metadata (:func:`robolearn.logs.load_log` records
  ``metadata["log"]["torque_noise"]``, the noise of the *unfiltered* torque): its
  ``sigma_u^2 / var(u_j)`` (:func:`log_noise_floor`). The residuals of the filtered torques
  would put the floor 100-1000x below the sensor's noise and blame the model for it;
- else, for time series, from the residuals: white noise changes from one sample to the
  next, a model error does not, so ``mean(diff(r)^2) / 2`` estimates the noise variance
  (:func:`residual_noise_floor`).

A joint at most :data:`FLOOR_FACTOR` times its floor (plus :data:`EXACT` for noise-free
data) needs no warning. Above it, :func:`diagnose` names the first cause that the
evidence supports, in this order:

1. ``constraints`` - the metadata says constrained samples were kept without their
   constraint-force channel;
2. ``friction`` - the metadata says samples with non-saturated dry friction were kept
   without a friction channel, or the residual is concentrated at low speed
   (:data:`LOW_SPEED` of the joint's speed range; :data:`FRICTION_RATIO` times the
   residual power of the other samples);
3. ``excitation`` - the base regressor is ill-conditioned (:data:`COND_WARN`) and base
   parameters are poorly determined (relative standard error above :data:`REL_STD_WARN`),
   named;
4. ``model`` - none of these: the rigid-body model (with its friction and armature
   columns) does not explain these torques.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

__all__ = [
    "CAUSES",
    "COND_WARN",
    "EXACT",
    "FLOOR_FACTOR",
    "FRICTION_RATIO",
    "LOW_SPEED",
    "NMSE_WARN",
    "REL_STD_WARN",
    "Finding",
    "diagnose",
    "metadata_noise",
    "metadata_noise_floor",
    "residual_noise_floor",
    "warnings_from",
]

#: A joint whose nMSE is at most this many times its noise floor is explained.
FLOOR_FACTOR = 2.0
#: nMSE that counts as exact whatever the floor (solver precision of noise-free data).
EXACT = 1e-8
#: Condition number of the base regressor above which excitation is suspected.
COND_WARN = 1e3
#: Relative standard error above which a base parameter counts as poorly determined.
REL_STD_WARN = 0.1
#: Share of a joint's largest speed below which a sample counts as slow (friction regime).
LOW_SPEED = 0.05
#: Residual power of slow samples over that of the others that points at friction.
FRICTION_RATIO = 10.0
#: Without any floor (no metadata, no time series), the former fixed threshold.
NMSE_WARN = 0.05

CAUSES = ("noise_floor", "constraints", "friction", "excitation", "model")


@dataclass(frozen=True)
class Finding:
    """One joint's verdict: ``cause`` (one of :data:`CAUSES`), its nMSE, floor and reason."""

    joint: str
    cause: str
    nmse: float
    floor: float | None
    floor_source: str
    reason: str

    def to_dict(self) -> dict:
        return {"joint": self.joint, "cause": self.cause, "nmse": self.nmse, "floor": self.floor,
                "floor_source": self.floor_source, "reason": self.reason}


def metadata_noise(metadata: Mapping | None) -> dict[str, float] | None:
    """The recorded noise levels ``{"q", "dq", "ddq", "u"}`` of a simulated data set, if any."""
    noise = dict(metadata or {}).get("noise")
    if not isinstance(noise, Mapping):
        return None
    try:
        out = {k: float(noise.get(k, 0.0)) for k in ("q", "dq", "ddq", "u")}
    except (TypeError, ValueError):
        return None
    return out if all(np.isfinite(v) and v >= 0 for v in out.values()) else None


def metadata_noise_floor(predict: Callable[[np.ndarray], np.ndarray], q: np.ndarray, dq: np.ndarray,
                         ddq: np.ndarray, u: np.ndarray, metadata: Mapping, *,
                         seed: int | np.random.Generator = 0) -> np.ndarray | None:
    """Per-joint nMSE the recorded noise leaves, or ``None`` without noise metadata.

    ``predict(X)`` is the fitted model (``X = [q, dq, ddq]``). The state noise is drawn
    (seeded) and propagated through it: ``E[(predict(x + e) - predict(x))^2]`` plus
    ``sigma_u^2``, over ``var(u_j)``. With ``metadata["derivatives"]`` giving a
    Savitzky-Golay ``window`` / ``order`` and the data's ``rate``, ``dq`` and ``ddq``
    noise is the filtered position noise, as the simulator produced it.
    """
    noise = metadata_noise(metadata)
    if noise is None:
        return None
    q, dq, ddq, u = (np.asarray(a, dtype=float) for a in (q, dq, ddq, u))
    rng = np.random.default_rng(seed)
    eq = noise["q"] * rng.standard_normal(q.shape)
    deriv = dict(metadata).get("derivatives")
    if isinstance(deriv, Mapping) and deriv.get("estimated") and deriv.get("rate"):
        window, order, dt = int(deriv["window"]), int(deriv["order"]), 1.0 / float(deriv["rate"])
        if window <= q.shape[0]:
            edq = savgol_filter(eq, window, order, deriv=1, delta=dt, axis=0)
            eddq = savgol_filter(eq, window, order, deriv=2, delta=dt, axis=0)
        else:
            return None
    else:
        edq = noise["dq"] * rng.standard_normal(q.shape)
        eddq = noise["ddq"] * rng.standard_normal(q.shape)
    base = predict(np.hstack([q, dq, ddq]))
    moved = predict(np.hstack([q + eq, dq + edq, ddq + eddq]))
    power = np.mean((moved - base) ** 2, axis=0) + noise["u"] ** 2
    var = np.var(u, axis=0)
    return np.where(var > 0, power / np.where(var > 0, var, 1.0), np.inf)


def log_noise_floor(metadata: Mapping | None, u: np.ndarray) -> np.ndarray | None:
    """Per-joint nMSE of a robot log's torque noise, measured on its unfiltered torque.

    ``metadata["log"]["torque_noise"]["sigma"]`` (one value per joint) over ``var(u_j)``;
    ``None`` when the metadata has none. The filtered torques a fit sees hold less noise
    than that, so a joint at this floor is never blamed on the model for noise alone.
    """
    log = dict(metadata or {}).get("log")
    noise = log.get("torque_noise") if isinstance(log, Mapping) else None
    sigma = noise.get("sigma") if isinstance(noise, Mapping) else None
    u = np.asarray(u, dtype=float)
    try:
        sigma = np.asarray(sigma, dtype=float)
    except (TypeError, ValueError):
        return None
    if sigma.ndim != 1 or u.ndim != 2 or sigma.shape[0] != u.shape[1] or not np.all(np.isfinite(sigma)):
        return None
    var = np.var(u, axis=0)
    return np.where(var > 0, sigma ** 2 / np.where(var > 0, var, 1.0), np.inf)


def residual_noise_floor(residual: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Per-joint nMSE of the white part of a time series of residuals (``mean(diff r^2) / 2``)."""
    r = np.asarray(residual, dtype=float)
    white = np.mean(np.diff(r, axis=0) ** 2, axis=0) / 2.0
    var = np.var(np.asarray(u, dtype=float), axis=0)
    return np.where(var > 0, white / np.where(var > 0, var, 1.0), np.inf)


def _friction_evidence(metadata: Mapping, j: int, residual: np.ndarray | None,
                       dq: np.ndarray | None) -> str | None:
    kept = int(dict(metadata).get("friction_samples_kept", 0) or 0)
    if kept and not dict(metadata).get("friction_channel"):
        return (f"{kept} samples with dry friction below its Coulomb level (sticking or reversing) "
                "are in the data without their friction force")
    if residual is None or dq is None or len(dq) < 20:
        return None
    speed = np.abs(dq[:, j])
    slow = speed < LOW_SPEED * speed.max()
    if slow.sum() < 5 or (~slow).sum() < 5:
        return None
    power_slow, power_fast = np.mean(residual[slow, j] ** 2), np.mean(residual[~slow, j] ** 2)
    if power_slow > FRICTION_RATIO * max(power_fast, 1e-300):
        return (f"the residual of its {int(slow.sum())} slow samples (|dq| < {LOW_SPEED:.0%} of its "
                f"largest) is {power_slow / max(power_fast, 1e-300):.3g}x that of the others: "
                "friction near zero velocity is not Coulomb's")
    return None


def diagnose(
    joint_names: Sequence[str],
    nmse: np.ndarray,
    *,
    floor: np.ndarray | None = None,
    floor_source: str = "",
    metadata: Mapping | None = None,
    residual: np.ndarray | None = None,
    dq: np.ndarray | None = None,
    condition_number: float | None = None,
    relative_std_errors: Mapping[str, float] | None = None,
) -> list[Finding]:
    """One :class:`Finding` per joint (see the module for the rules).

    Parameters
    ----------
    joint_names, nmse
        Joints and their (held-out or training) nMSE.
    floor, floor_source
        Per-joint noise floor and where it came from (``"metadata"``, ``"residuals"``);
        ``None``: the fixed :data:`NMSE_WARN` threshold decides.
    metadata
        The data set's metadata (kept constrained or sticking samples).
    residual, dq
        The residuals and velocities of the same samples (friction at low speed).
    condition_number, relative_std_errors
        Of the fit: excitation.
    """
    meta = dict(metadata or {})
    nmse = np.asarray(nmse, dtype=float)
    weak = sorted(((name, float(v)) for name, v in (relative_std_errors or {}).items()
                   if not v <= REL_STD_WARN), key=lambda kv: -kv[1] if np.isfinite(kv[1]) else -np.inf)
    out = []
    for j, name in enumerate(joint_names):
        f = None if floor is None else float(np.asarray(floor, dtype=float)[j])
        limit = NMSE_WARN if f is None else FLOOR_FACTOR * f + EXACT
        value = float(nmse[j])
        if value <= limit:
            out.append(Finding(name, "noise_floor", value, f, floor_source, "at the noise floor"))
            continue
        kept = int(meta.get("constraint_samples", 0) or 0) if meta.get("constraint_contaminated") else 0
        friction = _friction_evidence(meta, j, residual, dq)
        if kept and not meta.get("constraint_channel", False):
            cause, reason = "constraints", (f"{kept} samples in which a joint limit, equality or contact "
                                            "acts are in the data without their constraint force")
        elif friction:
            cause, reason = "friction", friction
        elif condition_number is not None and condition_number > COND_WARN and weak:
            listed = ", ".join(f"{p} ({v:.2g})" for p, v in weak[:3])
            more = f" and {len(weak) - 3} more" if len(weak) > 3 else ""
            cause, reason = "excitation", (
                f"the base regressor's condition number is {condition_number:.3g} and "
                f"{len(weak)} base parameters are poorly determined (relative std error): "
                f"{listed}{more}; use richer motion (optimize_excitation) or more samples")
        else:
            cause, reason = "model", ("the rigid-body model does not explain these torques (a wrong "
                                      "model, or missing friction/armature columns?)")
        out.append(Finding(name, cause, value, f, floor_source, reason))
    return out


def warnings_from(findings: Sequence[Finding], what: str = "held-out nMSE") -> list[str]:
    """One line per cause found (joints grouped), nothing for joints at the noise floor."""
    lines = []
    for cause in CAUSES[1:]:
        hits = [f for f in findings if f.cause == cause]
        for reason in dict.fromkeys(f.reason for f in hits):
            group = [f for f in hits if f.reason == reason]
            joints = ", ".join(
                f"{f.joint} ({f.nmse:.3g}" + (f", floor {f.floor:.3g})" if f.floor is not None else ")")
                for f in group)
            source = f" (noise floor from the {group[0].floor_source})" if group[0].floor_source else ""
            lines.append(f"{what} above the noise floor{source} on joints {joints}: {reason}")
    return lines
