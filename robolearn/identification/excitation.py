"""Optimised excitation: finite Fourier-series joint trajectories (Swevers et al. 1997).

Each joint follows a periodic trajectory of ``K`` harmonics of the base
frequency ``omega = 2 pi f``::

    q_j(t)   = q0_j + sum_k  a_jk / (omega k) sin(omega k t) - b_jk / (omega k) cos(omega k t)
    dq_j(t)  =        sum_k  a_jk cos(omega k t) + b_jk sin(omega k t)
    ddq_j(t) =        sum_k -a_jk omega k sin(omega k t) + b_jk omega k cos(omega k t)

Positions, velocities and accelerations are *linear* in the coefficients
``x = [q0, a, b]``, so joint, velocity and acceleration limits on a time grid
are linear inequality constraints with an exact Jacobian. The objective is the
(log) condition number of the base regressor stacked over one period, which
scipy's SLSQP minimises from a few random feasible starts with its *exact* gradient
(:class:`LogCondition`: the singular vectors' derivative through Pinocchio's RNEA
derivatives, a few RNEA-derivative calls per grid point instead of one regressor
evaluation per coefficient); the best local optimum is kept. The default, 10 harmonics of
0.25 Hz (a 4 s period), contains every trajectory of 5 harmonics of 0.5 Hz and reaches
a clearly lower condition number on the 7-DoF arms; a 6- or 7-DoF arm takes well under a
minute of CPU time (``benchmarks/bench_identification.py`` records both).

Limits (:func:`default_limits`): positions in the model's workspace box
(:func:`robolearn.simulate.default_workspace`) clipped to each limited joint's range
shrunk by 5 % of its width, speeds up to ``2 / s`` times the box width and
accelerations up to ``20 / s^2`` times it; and the joint forces the MJCF allows
(:func:`torque_limits`: ``actuatorfrcrange`` of the joint, ``forcerange`` x gear of its
actuators). The optimiser enforces the kinematic limits as linear constraints and
:data:`FORCE_SHARE` of the force limits as nonlinear ones (:class:`JointForces`, the
model's own parameters, exact Jacobian) on its grid; each design is then shrunk until
the kinematic limits hold over the whole period (:func:`extrema`: the exact extremes of
the trigonometric polynomial, not a sample of it) and the force limits on a grid
:data:`FINE` times finer. Where the forces still do not fit,
the velocity and acceleration limits are tightened and the design repeated (up to
four times), else :class:`~robolearn.errors.ParameterError`.
For the shipped models:

- Spinbot: ``q1 in [0, 0.25] m``, ``q2 in [-1, 1] rad``, ``q3 in [0.3, 0.8] m``;
  ``|dq| <= (0.5 m/s, 4 rad/s, 1 m/s)``; ``|ddq| <= (5 m/s^2, 40 rad/s^2, 10 m/s^2)``;
- pend2d: ``q in [-1, 1] rad``; ``|dq| <= 4 rad/s``; ``|ddq| <= 40 rad/s^2``,

the same envelope as the random point-to-point data of
:func:`robolearn.simulate.simulate` (whose 99th percentiles are about 0.7, 4.9, 1.1
and 6, 37, 10 for the Spinbot), so that the comparison of the two is fair.

:func:`track` records a data set by tracking the trajectory in MuJoCo with the
same PD + gravity-compensation rig as :func:`robolearn.simulate.simulate`
(:func:`robolearn.simulate.tracking_spec`, :func:`~robolearn.simulate.set_gains`,
one :func:`mujoco.rollout.rollout`), with the same measurement noise model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize
from threadpoolctl import threadpool_limits

from robolearn import validate
from robolearn.dataset import TorqueDataset
from robolearn.errors import ParameterError
from robolearn.identification.base_params import BaseParameters, base_parameters
from robolearn.identification.regressor import TorqueRegressor
from robolearn.mjcf import compile_spec
from robolearn.simulate import (
    Noise,
    as_dataset,
    default_gains,
    default_workspace,
    record,
    set_gains,
    steps_per_sample,
    tracking_spec,
)

__all__ = [
    "FINE",
    "FORCE_SHARE",
    "RANGE_MARGIN",
    "ExcitationResult",
    "FourierTrajectory",
    "JointForces",
    "Limits",
    "LogCondition",
    "condition_number",
    "default_limits",
    "extrema",
    "optimize_excitation",
    "torque_limits",
    "track",
]


@dataclass(frozen=True)
class Limits:
    """Per-joint limits of an excitation trajectory.

    Attributes
    ----------
    q : ndarray (n, 2)
        Position box ``[low, high]``.
    dq, ddq : ndarray (n,)
        Largest absolute velocity and acceleration.
    """

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray

    def __post_init__(self) -> None:
        q = np.asarray(self.q, dtype=float)
        n = q.shape[0] if q.ndim == 2 else -1
        if q.ndim != 2 or q.shape[1] != 2 or not np.all(np.isfinite(q)) or np.any(q[:, 0] >= q[:, 1]):
            raise ParameterError("limits.q", f"expected finite [low, high] pairs, got {q.tolist()}")
        object.__setattr__(self, "q", q)
        for name in ("dq", "ddq"):
            v = np.broadcast_to(np.asarray(getattr(self, name), dtype=float), (n,)).copy()
            if not np.all(np.isfinite(v)) or np.any(v <= 0):
                raise ParameterError(f"limits.{name}", f"must be finite and > 0, got {v.tolist()}")
            object.__setattr__(self, name, v)

    def to_dict(self) -> dict:
        return {"q": self.q.tolist(), "dq": self.dq.tolist(), "ddq": self.ddq.tolist()}


#: Fraction of a joint's range kept free at each end by an excitation trajectory.
RANGE_MARGIN = 0.05


def default_limits(regressor: TorqueRegressor) -> Limits:
    """Workspace box inside the joint ranges (5 % margin), speed ``2 / s`` x width,
    acceleration ``20 / s^2`` x width (see module)."""
    m = regressor.robot.mj_model
    ws = default_workspace(m)
    for j in range(m.njnt):
        if m.jnt_limited[j]:
            lo, hi = m.jnt_range[j]
            pad = RANGE_MARGIN * (hi - lo)
            ws[j] = [max(ws[j, 0], lo + pad), min(ws[j, 1], hi - pad)]
    width = ws[:, 1] - ws[:, 0]
    return Limits(ws, 2.0 * width, 20.0 * width)


def torque_limits(robot) -> np.ndarray:
    """Largest joint force the MJCF allows per joint (``inf`` where it declares none).

    The smaller of the joint's ``actuatorfrcrange`` and the sum over the actuators that
    drive the joint directly of ``max |forcerange| x |gear|``.
    """
    import mujoco

    m = robot.mj_model
    out = np.full(m.njnt, np.inf)
    for j in range(m.njnt):
        if m.jnt_actfrclimited[j]:
            out[j] = float(np.abs(m.jnt_actfrcrange[j]).max())
    per_joint = np.zeros(m.njnt)
    limited = np.zeros(m.njnt, bool)
    unlimited = np.zeros(m.njnt, bool)
    for a in range(m.nu):
        if int(m.actuator_trntype[a]) != int(mujoco.mjtTrn.mjTRN_JOINT):
            continue
        j = int(m.actuator_trnid[a, 0])
        if m.actuator_forcelimited[a]:
            per_joint[j] += float(np.abs(m.actuator_forcerange[a]).max() * abs(m.actuator_gear[a, 0]))
            limited[j] = True
        else:
            unlimited[j] = True
    ok = limited & ~unlimited
    out[ok] = np.minimum(out[ok], per_joint[ok])
    return out


@dataclass(frozen=True)
class FourierTrajectory:
    """A finite Fourier-series trajectory per joint.

    Attributes
    ----------
    q0 : ndarray (n,)
        Offsets.
    a, b : ndarray (n, K)
        Sine and cosine coefficients of the *velocity* (units of q per second).
    frequency : float
        Base frequency in Hz (the period is ``1 / frequency``).
    """

    q0: np.ndarray
    a: np.ndarray
    b: np.ndarray
    frequency: float

    @property
    def n_joints(self) -> int:
        return self.a.shape[0]

    @property
    def harmonics(self) -> int:
        return self.a.shape[1]

    @property
    def period(self) -> float:
        return 1.0 / self.frequency

    def vector(self) -> np.ndarray:
        return np.concatenate([self.q0, self.a.ravel(), self.b.ravel()])

    @classmethod
    def from_vector(cls, x: np.ndarray, n: int, K: int, frequency: float) -> FourierTrajectory:
        x = np.asarray(x, dtype=float)
        return cls(x[:n].copy(), x[n : n + n * K].reshape(n, K).copy(),
                   x[n + n * K :].reshape(n, K).copy(), float(frequency))

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``q, dq, ddq`` at times ``t`` (s), each of shape (len(t), n)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        Bq, Bv, Ba = _basis(t, self.harmonics, self.frequency)
        c = np.concatenate([self.a, self.b], axis=1)  # (n, 2K)
        return self.q0 + Bq @ c.T, Bv @ c.T, Ba @ c.T

    def sample(self, n_samples: int, rate: float, t0: float = 0.0):
        """``q, dq, ddq`` at ``n_samples`` instants ``t0 + k / rate``."""
        n_samples = validate.positive_int("n_samples", n_samples)
        validate.check_memory("n_samples", 8 * n_samples * 3 * (self.n_joints + 2 * self.harmonics),
                              f"{n_samples} samples (and their basis)")
        rate, t0 = validate.positive("rate", rate), validate.finite("t0", t0)
        return self(t0 + np.arange(n_samples) / float(rate))

    def to_dict(self) -> dict:
        return {"q0": self.q0.tolist(), "a": self.a.tolist(), "b": self.b.tolist(),
                "frequency": self.frequency}


def _basis(t: np.ndarray, K: int, frequency: float):
    """Matrices (len(t), 2K) mapping ``[a, b]`` of one joint to q - q0, dq and ddq."""
    w = 2 * np.pi * frequency * np.arange(1, K + 1)
    s, c = np.sin(np.outer(t, w)), np.cos(np.outer(t, w))
    Bq = np.hstack([s / w, -c / w])
    Bv = np.hstack([c, s])
    Ba = np.hstack([-s * w, c * w])
    return Bq, Bv, Ba


def _linear_maps(n: int, K: int, frequency: float, t: np.ndarray):
    """Maps (len(t) n, n + 2 n K) from ``x`` to stacked q, dq, ddq (row = sample-major)."""
    Bq, Bv, Ba = _basis(t, K, frequency)
    M = t.size
    nx = n + 2 * n * K
    maps = []
    for B, offset in ((Bq, True), (Bv, False), (Ba, False)):
        A = np.zeros((M, n, nx))
        for j in range(n):
            if offset:
                A[:, j, j] = 1.0
            A[:, j, n + j * K : n + (j + 1) * K] = B[:, :K]
            A[:, j, n + n * K + j * K : n + n * K + (j + 1) * K] = B[:, K:]
        maps.append(A.reshape(M * n, nx))
    return maps


def condition_number(regressor: TorqueRegressor, base: BaseParameters, q, dq, ddq) -> float:
    """Condition number of the stacked base regressor at the states (q, dq, ddq)."""
    W = base.columns(regressor(q, dq, ddq)).reshape(-1, base.n_base)
    s = np.linalg.svd(W, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


@dataclass(frozen=True)
class ExcitationResult:
    """Outcome of :func:`optimize_excitation`."""

    trajectory: FourierTrajectory
    condition_number: float
    initial_condition_number: float
    limits: Limits
    n_evaluations: int
    success: bool
    max_force_ratio: float = 0.0  # largest |u_j| / force limit_j on the constraint grid

    def to_dict(self) -> dict:
        return {"trajectory": self.trajectory.to_dict(), "condition_number": self.condition_number,
                "initial_condition_number": self.initial_condition_number,
                "limits": self.limits.to_dict(), "n_evaluations": self.n_evaluations,
                "success": self.success, "max_force_ratio": self.max_force_ratio}


#: The limits of a design are enforced on a grid this many times finer than the optimiser's.
FINE = 20
#: Share of each joint's force limit the optimiser may use on its grid (the rest covers the
#: instants between grid points; the fine-grid check decides).
FORCE_SHARE = 0.95


class JointForces:
    """The joint forces ``u(x)`` of the model's own parameters along a linear trajectory map,
    with their exact Jacobian (Pinocchio's RNEA and RNEA derivatives plus armature, damping
    and the Coulomb term, which is piecewise constant). The last value and Jacobian are
    cached: SLSQP asks for both bounds of the same ``x`` one after the other."""

    def __init__(self, reg: TorqueRegressor, maps, n_grid: int) -> None:
        import pinocchio as pin

        self._pin = pin
        self.reg, self.maps, self.n_grid = reg, maps, int(n_grid)
        self.model = pin.Model(reg.robot.pin_model)
        self.data = self.model.createData()
        m = reg.robot.mj_model
        zero = np.zeros(reg.n_joints)
        self.armature = np.asarray(m.dof_armature, float) if reg.armature else zero
        self.damping = np.asarray(m.dof_damping, float) if reg.viscous else zero
        self.coulomb = np.asarray(m.dof_frictionloss, float) if reg.coulomb else zero
        self._value: tuple[Any, Any] = (None, None)
        self._jacobian: tuple[Any, Any] = (None, None)

    def _states(self, x: np.ndarray):
        n = self.reg.n_joints
        q, dq, ddq = ((A @ x).reshape(self.n_grid, n) for A in self.maps)
        return q - self.reg.robot.q_offset, dq, ddq

    def value(self, x: np.ndarray) -> np.ndarray:
        if self._value[0] is not None and np.array_equal(self._value[0], x):
            return self._value[1]
        n = self.reg.n_joints
        u = self.at(*((A @ x).reshape(self.n_grid, n) for A in self.maps)).ravel()
        self._value = (x.copy(), u)
        return u

    def at(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """The joint forces (N, n) at the states ``q, dq, ddq`` (N, n), MuJoCo convention."""
        qp = q - self.reg.robot.q_offset
        rnea, model, data = self._pin.rnea, self.model, self.data
        tau = np.array([rnea(model, data, qp[t], dq[t], ddq[t]) for t in range(q.shape[0])])
        return tau + self.armature * ddq + self.damping * dq + self.coulomb * np.sign(dq)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        if self._jacobian[0] is not None and np.array_equal(self._jacobian[0], x):
            return self._jacobian[1]
        n, N = self.reg.n_joints, self.n_grid
        qp, dq, ddq = self._states(x)
        Aq, Av, Aa = (A.reshape(N, n, -1) for A in self.maps)
        out = np.empty((N, n, x.size))
        for t in range(N):
            d_q, d_v, M = self._pin.computeRNEADerivatives(self.model, self.data, qp[t], dq[t], ddq[t])
            M = np.triu(M) + np.triu(M, 1).T
            out[t] = (d_q @ Aq[t] + (d_v + np.diag(self.damping)) @ Av[t]
                      + (M + np.diag(self.armature)) @ Aa[t])
        J = out.reshape(N * n, x.size)
        self._jacobian = (x.copy(), J)
        return J


def _scaled(x: np.ndarray, n: int, scale: float) -> np.ndarray:
    """``x`` with the oscillation (all but the offsets) scaled by ``scale``."""
    out = x.copy()
    out[n:] *= scale
    return out


def _derivative(x: np.ndarray, n: int, K: int, frequency: float, order: int, t: np.ndarray):
    """The ``order``-th time derivative of each joint's *velocity* at times ``t``, shape
    (len(t), n); ``order = -1`` is the oscillation ``q - q0``. With ``c = a - i b``,
    ``dq = Re sum_k c_k exp(i w_k t)``."""
    w = 2 * np.pi * frequency * np.arange(1, K + 1)
    c = (x[n:n + n * K] - 1j * x[n + n * K:]).reshape(n, K) * (1j * w) ** order
    return (np.exp(1j * np.outer(t, w)) @ c.T).real


def extrema(x: np.ndarray, n: int, K: int, frequency: float, order: int, n_grid: int):
    """Smallest and largest value over the whole period of each joint's ``order``-th
    derivative of the oscillation (``order = 0``: ``q - q0``, 1: ``dq``, 2: ``ddq``), each
    shape (n,).

    Exact, not sampled: every local extremum of a grid of ``n_grid`` instants (at least
    16 per period of the highest harmonic) is refined by Newton's method on the next
    derivative (the trajectory is a trigonometric polynomial with closed-form
    derivatives), and the extremes of the grid and of the refined points are kept.
    """
    M = max(int(n_grid), 16 * K)
    period = 1.0 / frequency
    h = period / M
    t = np.arange(M) * h
    f = _derivative(x, n, K, frequency, order - 1, t)
    lo, hi = f.min(axis=0), f.max(axis=0)
    prev, nxt = np.roll(f, 1, axis=0), np.roll(f, -1, axis=0)
    for mask in ((f >= prev) & (f >= nxt), (f <= prev) & (f <= nxt)):
        i, j = np.nonzero(mask)
        if i.size == 0:
            continue
        tt = t[i].copy()
        for _ in range(8):
            d1 = _derivative_at(x, n, K, frequency, order, tt, j)
            d2 = _derivative_at(x, n, K, frequency, order + 1, tt, j)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = np.where(d2 != 0, d1 / d2, 0.0)
            tt = np.clip(tt - np.clip(np.nan_to_num(step), -h, h), t[i] - h, t[i] + h)
        v = _derivative_at(x, n, K, frequency, order - 1, tt, j)
        np.maximum.at(hi, j, v)
        np.minimum.at(lo, j, v)
    return lo, hi


def _derivative_at(x, n, K, frequency, order, t, joints):
    """:func:`_derivative` of joint ``joints[m]`` at time ``t[m]``, shape (len(t),)."""
    w = 2 * np.pi * frequency * np.arange(1, K + 1)
    c = (x[n:n + n * K] - 1j * x[n + n * K:]).reshape(n, K) * (1j * w) ** order
    return (np.exp(1j * np.outer(t, w)) * c[joints]).sum(axis=1).real


def _shrink_into(x: np.ndarray, n: int, limits: Limits, K: int, frequency: float,
                 n_grid: int) -> np.ndarray:
    """``x`` with each joint's oscillation scaled towards its offset until the limits hold
    over the whole period (:func:`extrema`; ``x = [q0, a (n, K), b (n, K)]``)."""
    q0 = x[:n]
    (qlo, qhi), (vlo, vhi), (alo, ahi) = (extrema(x, n, K, frequency, order, n_grid)
                                          for order in (0, 1, 2))
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.minimum(np.where(qhi > 0, (limits.q[:, 1] - q0) / qhi, np.inf),
                          np.where(qlo < 0, (limits.q[:, 0] - q0) / qlo, np.inf))
        room = np.minimum(room, limits.dq / np.maximum(-vlo, vhi))
        room = np.minimum(room, limits.ddq / np.maximum(-alo, ahi))
    # joint j's trajectory depends only on its own coefficients: scale each joint alone
    scale = np.clip(np.nan_to_num(room, nan=1.0), 0.0, 1.0)
    out = x.copy()
    out[n:] *= np.tile(np.repeat(scale, K), 2)
    return out


def _random_feasible(rng, n, K, frequency, limits: Limits, maps, grid_n: int) -> np.ndarray:
    """Random coefficients scaled (with the offset at the box centre) to satisfy the limits."""
    Aq, Av, Aa = maps
    x = np.zeros(n + 2 * n * K)
    x[:n] = limits.q.mean(axis=1)
    x[n:] = rng.standard_normal(2 * n * K) / np.tile(np.arange(1, K + 1), 2 * n)
    coef = x.copy()
    coef[:n] = 0.0
    half = 0.5 * (limits.q[:, 1] - limits.q[:, 0])
    ratio = 0.0
    for A, bound in ((Aq, half), (Av, limits.dq), (Aa, limits.ddq)):
        vals = np.abs(A @ coef).reshape(grid_n, n).max(axis=0)
        ratio = max(ratio, float(np.max(vals / bound)))
    x[n:] *= 0.9 / ratio
    return x


def optimize_excitation(
    regressor: TorqueRegressor | object,
    *,
    limits: Limits | None = None,
    harmonics: int = 10,
    frequency: float = 0.25,
    n_grid: int = 100,
    n_constraint_grid: int = 50,
    n_starts: int = 3,
    max_iter: int = 100,
    seed: int | np.random.Generator = 0,
    base: BaseParameters | None = None,
) -> ExcitationResult:
    """Fourier coefficients minimising the base regressor's condition number within limits.

    Parameters
    ----------
    regressor
        A :class:`~robolearn.identification.regressor.TorqueRegressor` (its friction /
        armature columns count) or anything :func:`~robolearn.identification.robot.load_robot`
        accepts.
    limits
        Joint, velocity and acceleration limits; default :func:`default_limits`.
    harmonics, frequency
        Number of harmonics ``K`` and base frequency (Hz); the period is ``1 / frequency``.
    n_grid, n_constraint_grid
        Instants per period at which the condition number and (by the optimiser) the
        limits are evaluated. Each optimised design is then shrunk towards its offsets
        ``q0`` until the kinematic limits hold over the whole period (:func:`extrema`; a
        convex combination of ``q0`` and a feasible trajectory stays feasible), and the
        force limits are checked on a grid :data:`FINE` times finer.
    n_starts, max_iter
        Random feasible starts and SLSQP iterations per start.
    seed
        Seed of the starts.
    base
        Base parameters (default: computed from ``regressor``).

    Returns
    -------
    ExcitationResult
        The best trajectory found, its condition number (on the ``n_grid`` instants) and
        that of the best random start.
    """
    reg = regressor if isinstance(regressor, TorqueRegressor) else TorqueRegressor(regressor)
    harmonics, n_grid, n_constraint_grid, n_starts, max_iter = (
        validate.integer(name, value, minimum=low)
        for name, value, low in (("harmonics", harmonics, 1), ("n_grid", n_grid, 2),
                                 ("n_constraint_grid", n_constraint_grid, 2), ("n_starts", n_starts, 1),
                                 ("max_iter", max_iter, 1))
    )
    if not np.isfinite(frequency) or frequency <= 0:
        raise ParameterError("frequency", f"must be a positive number of Hz, got {frequency}")
    base = base or base_parameters(reg)
    n = reg.n_joints
    limits = limits or default_limits(reg)
    if limits.q.shape[0] != n:
        raise ParameterError("limits", f"{limits.q.shape[0]} joints given, the model has {n}")
    rng = np.random.default_rng(seed)
    force_max = torque_limits(reg.robot)
    forces = JointForces(reg, None, 0)
    t_con = np.arange(FINE * n_constraint_grid) / (frequency * FINE * n_constraint_grid)
    for _attempt in range(5):
        # small dense products: one BLAS thread is several times faster than contended ones
        with threadpool_limits(1, user_api="blas"):
            result = _design(reg, base, limits, int(harmonics), frequency, n_grid, n_constraint_grid,
                             n_starts, max_iter, rng, force_max)
        traj = result.trajectory

        def force_ratio(scale: float, traj=traj) -> float:
            shrunk = FourierTrajectory(traj.q0, traj.a * scale, traj.b * scale, traj.frequency)
            u = forces.at(*shrunk(t_con))
            return float(np.max(np.abs(u).max(axis=0) / force_max))

        ratio = force_ratio(1.0)
        if ratio > 1.0 and force_ratio(0.0) <= 1.0:
            # between the optimiser's grid points: shrink the oscillation until the forces fit
            lo, hi = 0.0, 1.0
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if force_ratio(mid) <= 1.0 else (lo, mid)
            traj = FourierTrajectory(traj.q0, traj.a * lo, traj.b * lo, traj.frequency)
            with threadpool_limits(1, user_api="blas"):
                cond = condition_number(reg, base, *traj(np.arange(n_grid) / (frequency * n_grid)))
            result = ExcitationResult(**{**vars(result), "trajectory": traj, "condition_number": cond})
            ratio = force_ratio(lo)
        result = ExcitationResult(**{**vars(result), "max_force_ratio": ratio})
        if ratio <= 1.0:
            return result
        # forces grow with speed^2 and acceleration: tighten both and design again
        limits = Limits(limits.q, limits.dq * 0.8 / np.sqrt(ratio), limits.ddq * 0.8 / ratio)
    raise ParameterError(
        "limits", f"no excitation within the MJCF's force limits: the best design needs "
        f"{ratio:.3g} x the allowed joint force even at |dq| <= {limits.dq.round(3).tolist()}, "
        f"|ddq| <= {limits.ddq.round(3).tolist()} (gravity alone may exceed them)"
    )


class LogCondition:
    """``log cond`` of the stacked base regressor along a linear trajectory map, with its gradient.

    The states on the grid are ``q = Aq x``, ``dq = Av x``, ``ddq = Aa x`` (sample-major
    rows, see :func:`_linear_maps`). With ``W = U S V^T``, ``d log(s_max / s_min) =
    u_max^T dW v_max / s_max - u_min^T dW v_min / s_min``, and ``W v`` is the inverse
    dynamics of the chain with the parameter vector ``phi`` that holds ``v`` on the base
    columns: the derivative with respect to each sample's state is Pinocchio's
    :func:`pinocchio.computeRNEADerivatives` (plus the armature and viscous columns),
    exact and about 3 RNEA-derivative calls per sample instead of one regressor
    evaluation per coefficient of a finite-difference gradient. Pinocchio needs a
    positive mass per body, so each ``phi`` is shifted by ``alpha`` unit bodies, whose
    derivatives are subtracted again (the inverse dynamics are linear in ``phi``).
    """

    def __init__(self, reg: TorqueRegressor, base: BaseParameters, maps, n_grid: int) -> None:
        import pinocchio as pin

        self._pin = pin
        self.reg, self.base = reg, base
        self.maps = maps
        self.n_grid = int(n_grid)
        self.model = pin.Model(reg.robot.pin_model)
        self.data = self.model.createData()
        self.unit = pin.Model(self.model)
        self.unit_data = self.unit.createData()
        for j in range(1, self.unit.njoints):
            self.unit.inertias[j] = pin.Inertia.FromDynamicParameters(_UNIT_BODY)
        ones = np.ones(self.unit.nv)
        probe = pin.computeRNEADerivatives(self.unit, self.unit_data, 0.3 * ones, ones, ones)[2]
        self._upper_only = not np.allclose(probe, probe.T, rtol=0, atol=1e-12 * np.abs(probe).max())
        self.evaluations = 0

    def states(self, x: np.ndarray):
        n = self.reg.n_joints
        return tuple((A @ x).reshape(self.n_grid, n) for A in self.maps)

    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        self.evaluations += 1
        n, N = self.reg.n_joints, self.n_grid
        q, dq, ddq = self.states(x)
        W = self.base.columns(self.reg(q, dq, ddq)).reshape(N * n, self.base.n_base)
        # the Gram matrix's eigenvalues: a fraction of the SVD's cost on this tall matrix,
        # accurate while cond < ~1e7 (beyond it the SVD decides)
        lam, V = np.linalg.eigh(W.T @ W)
        if not lam[0] > 1e-14 * lam[-1]:
            _, sv, Vt = np.linalg.svd(W, full_matrices=False)
            if not sv[-1] > 0:
                return 1e3, np.zeros_like(x)
            lam, V = sv[::-1] ** 2, Vt[::-1].T
        s_min, s_max = np.sqrt(lam[0]), np.sqrt(lam[-1])
        qp = q - self.reg.robot.q_offset
        unit = [self._derivatives(self.unit, self.unit_data, qp[t], dq[t], ddq[t]) for t in range(N)]
        gq, gv, ga = np.zeros((N, n)), np.zeros((N, n)), np.zeros((N, n))
        for k, sk, sign in ((-1, s_max, 1.0), (0, s_min, -1.0)):
            v = V[:, k]
            u = (W @ v / sk).reshape(N, n)
            phi = np.zeros(self.reg.n_parameters)
            phi[self.base.independent] = v
            dq_t, dv_t, da_t = self._state_gradient(phi, u, qp, dq, ddq, unit)
            gq += sign / sk * dq_t
            gv += sign / sk * dv_t
            ga += sign / sk * da_t
        Aq, Av, Aa = self.maps
        grad = Aq.T @ gq.ravel() + Av.T @ gv.ravel() + Aa.T @ ga.ravel()
        return float(np.log(s_max / s_min)), grad

    def _derivatives(self, model, data, q, v, a):
        dq, dv, M = self._pin.computeRNEADerivatives(model, data, q, v, a)
        if self._upper_only:  # some Pinocchio versions fill only the upper triangle of M
            M = np.triu(M) + np.triu(M, 1).T
        return dq.copy(), dv.copy(), M.copy()  # Pinocchio returns views of its data buffers

    def _state_gradient(self, phi, u, qp, dq, ddq, unit):
        """``d/d(q_t, dq_t, ddq_t)`` of ``u_t . tau(q_t, dq_t, ddq_t; phi)`` for every sample t."""
        pin, reg = self._pin, self.reg
        n, N = reg.n_joints, qp.shape[0]
        body = phi[: 10 * n].reshape(n, 10)
        alpha = 1.0 + float(np.abs(body[:, 0]).max())
        for j in range(n):
            self.model.inertias[j + 1] = pin.Inertia.FromDynamicParameters(body[j] + alpha * _UNIT_BODY)
        extra = phi[10 * n:]
        armature = viscous = np.zeros(n)
        at = 0
        if reg.armature:
            armature, at = extra[at:at + n], at + n
        if reg.viscous:
            viscous = extra[at:at + n]
        gq, gv, ga = np.empty((N, n)), np.empty((N, n)), np.empty((N, n))
        for t in range(N):
            d_q, d_v, M = self._derivatives(self.model, self.data, qp[t], dq[t], ddq[t])
            u_q, u_v, u_m = unit[t]
            gq[t] = u[t] @ (d_q - alpha * u_q)
            gv[t] = u[t] @ (d_v - alpha * u_v) + u[t] * viscous
            ga[t] = u[t] @ (M - alpha * u_m) + u[t] * armature
        return gq, gv, ga


#: Dynamic parameters of a unit body at the joint origin (m = 1, I = identity).
_UNIT_BODY = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0])


def _design(reg, base, limits: Limits, K: int, frequency: float, n_grid: int,
            n_constraint_grid: int, n_starts: int, max_iter: int, rng,
            force_max: np.ndarray | None = None) -> ExcitationResult:
    """One SLSQP design within the kinematic ``limits`` and ``FORCE_SHARE`` of ``force_max``
    (see :func:`optimize_excitation`)."""
    n = reg.n_joints
    period = 1.0 / frequency
    t_obj = np.arange(n_grid) * period / n_grid
    t_con = np.arange(n_constraint_grid) * period / n_constraint_grid
    objective = LogCondition(reg, base, _linear_maps(n, K, frequency, t_obj), n_grid)
    con_maps = _linear_maps(n, K, frequency, t_con)
    n_fine = FINE * n_constraint_grid
    Aq, Av, Aa = con_maps
    lo = np.tile(limits.q[:, 0], n_constraint_grid)
    hi = np.tile(limits.q[:, 1], n_constraint_grid)
    vmax = np.tile(limits.dq, n_constraint_grid)
    amax = np.tile(limits.ddq, n_constraint_grid)
    # g(x) >= 0 for SLSQP; all rows linear in x
    G = np.vstack([Aq, -Aq, -Av, Av, -Aa, Aa])
    h = np.concatenate([-lo, hi, vmax, vmax, amax, amax])

    constraints = [{"type": "ineq", "fun": lambda x: G @ x + h, "jac": lambda x: G}]
    if force_max is not None and np.any(np.isfinite(force_max)):
        forces = JointForces(reg, con_maps, n_constraint_grid)
        bound = np.tile(np.where(np.isfinite(force_max), FORCE_SHARE * force_max, 0.0), n_constraint_grid)
        rows = np.tile(np.isfinite(force_max), n_constraint_grid)

        def fits(x: np.ndarray, slack: float = 1.0) -> bool:
            return bool(np.all(np.abs(forces.value(x))[rows] <= slack * bound[rows]))

        constraints.append({
            "type": "ineq",
            "fun": lambda x: np.concatenate([(bound - forces.value(x))[rows],
                                             (bound + forces.value(x))[rows]]),
            "jac": lambda x: np.vstack([-forces.jacobian(x)[rows], forces.jacobian(x)[rows]]),
        })
    else:
        def fits(x: np.ndarray, slack: float = 1.0) -> bool:
            return True
    best_x, best_f, first_f, success = None, np.inf, np.inf, False
    for _ in range(int(n_starts)):
        x0 = _shrink_into(_random_feasible(rng, n, K, frequency, limits, con_maps, n_constraint_grid),
                          n, limits, K, frequency, n_fine)
        if not fits(x0) and fits(_scaled(x0, n, 0.0)):  # start inside the force limits too
            low, high = 0.0, 1.0
            for _ in range(20):
                mid = 0.5 * (low + high)
                low, high = (mid, high) if fits(_scaled(x0, n, mid)) else (low, mid)
            x0 = _scaled(x0, n, low)
        f0 = objective(x0)[0] if fits(x0) else np.inf
        first_f = min(first_f, f0)
        res = scipy.optimize.minimize(objective, x0, jac=True, method="SLSQP", constraints=constraints,
                                      options={"maxiter": int(max_iter), "ftol": 1e-6})
        x = res.x
        feasible = bool(np.all(G @ x + h >= -1e-6 * np.maximum(1.0, np.abs(h))))
        x = _shrink_into(x, n, limits, K, frequency, n_fine)
        feasible = feasible and fits(x, slack=1.02)  # the final check is on the fine grid
        f = objective(x)[0] if feasible else np.inf
        if f < best_f:
            best_x, best_f, success = x, f, bool(res.success)
        if f0 < best_f:  # a start can beat a failed run
            best_x, best_f, success = x0, f0, False
    if best_x is None:  # no start fits the force limits: the caller tightens or gives up
        best_x = x0
    traj = FourierTrajectory.from_vector(best_x, n, K, frequency)
    return ExcitationResult(traj, float(np.exp(best_f)), float(np.exp(first_f)), limits,
                            objective.evaluations, success)


def track(
    model,
    trajectory: FourierTrajectory,
    n_samples: int,
    *,
    rate: float = 500.0,
    seed: int | np.random.Generator = 0,
    noise: Noise | None = None,
    viscous=0.0,
    coulomb=0.0,
    t0: float = 0.0,
) -> TorqueDataset:
    """Record a data set by PD-tracking ``trajectory`` in MuJoCo (RK4, gravity compensation).

    The rig is :func:`robolearn.simulate.tracking_spec` with
    :func:`~robolearn.simulate.default_gains`; the robot starts on the reference
    (position and velocity at ``t0``). Samples are the pre-step states, the applied
    joint forces and the accelerations they produced (recovered with one batched
    explicit-Euler step per state, as in :func:`robolearn.simulate.simulate`), plus
    ``noise`` on the recorded channels.
    """
    n_samples = validate.integer("n_samples", n_samples, minimum=2)
    noise = noise or Noise()
    rng = np.random.default_rng(seed)
    spec = tracking_spec(model, rate=rate, viscous=viscous, coulomb=coulomb)
    m = compile_spec(spec)
    n = m.njnt
    if trajectory.n_joints != n:
        raise ParameterError("trajectory", f"{trajectory.n_joints} joints, the model has {n}")
    steps = steps_per_sample(m, rate)
    q_ref, dq_ref, _ = trajectory.sample(n_samples * steps, rate * steps, t0)
    kp, kd = default_gains(m, q_ref[0])
    set_gains(m, kp, kd)
    # every sample, constrained ones included
    rec = record(m, q_ref, dq_ref, start_moving=True, rate=rate)
    return as_dataset(m, *noise.apply(rec.q, rec.dq, rec.ddq, rec.u, rng), rate=rate)
