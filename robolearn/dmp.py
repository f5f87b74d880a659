"""Discrete dynamic movement primitives (DMPs), vectorised over parameter batches.

A DMP drives each joint ``j`` with a critically damped spring towards its goal
``g_j`` plus a learnable forcing term that fades with a phase variable ``x``:

.. math::

    \\ddot q = \\tau^2\\,(\\alpha(\\beta(g - q) - \\dot q/\\tau) + f(x)),\\qquad
    f(x) = \\frac{\\sum_k w_k \\psi_k(x)}{\\sum_k \\psi_k(x)}\\, x,\\qquad
    \\psi_k(x) = e^{-h_k (x - c_k)^2}

integrated on a grid of ``n_steps`` points with step ``dt`` exactly as the
course did (semi-implicit Euler for the joint, explicit Euler for the phase)::

    qdd[i]   = (alpha (beta (g - q[i]) - qd[i] / tau) + f[i]) tau^2
    qd[i+1]  = qd[i] + qdd[i] dt
    q[i+1]   = q[i] + qd[i+1] dt
    x[i+1]   = x[i] - alpha_z x[i] tau dt,        x[0] = 1

The centres are spaced evenly in continuous phase time,
``c_k = exp(-alpha_z * duration * k / (n_basis - 1))``, and the widths follow
from the gaps, ``h_k = 0.5 / (overlap * (c_{k+1} - c_k)^2)`` (the last one
repeats its neighbour). :data:`COURSE_DMP` is the course's instance: 5 basis
functions, 100 steps of 0.01 s, ``alpha = 25``, ``beta = alpha / 4``,
``alpha_z = 8/3``, ``tau = 1``, ``overlap = 0.65``, goal = start = ``(-pi, 0)``.

The recursion is linear in ``(q0, qd0, g, w)`` because the phase does not
depend on them, so :func:`response` integrates it once per parameter set for
unit inputs (cached), and :func:`trajectories` evaluates any batch of weight
vectors as one matrix product. :func:`integrate` runs the recursion literally
(a loop over the steps, vectorised over the batch) and is the reference the
tests compare against.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError

__all__ = [
    "COURSE_DMP",
    "DMPParams",
    "DMPTrajectories",
    "basis",
    "integrate",
    "phase",
    "response",
    "trajectories",
]


@dataclass(frozen=True)
class DMPParams:
    """Parameters of a discrete DMP shared by every joint.

    Parameters
    ----------
    start : tuple of float
        Initial joint positions ``q[0]`` (rad); its length is the number of joints.
    goal : tuple of float or None
        Attractor ``g`` (rad); ``None`` means ``goal = start``.
    n_basis : int
        Number of radial basis functions per joint.
    n_steps : int
        Number of grid points of the trajectory (including the start).
    dt : float
        Step of the grid (s).
    alpha, beta : float
        Spring gains; ``beta = alpha / 4`` gives critical damping. ``beta=None``
        means ``alpha / 4``.
    alpha_z : float
        Phase decay rate (1/s).
    tau : float
        Temporal scaling (1 = nominal speed).
    duration : float
        Time span (s) over which the basis centres are spread in phase.
    overlap : float
        Width factor: ``h_k = 0.5 / (overlap * (c_{k+1} - c_k)^2)``.
    start_velocity : tuple of float or None
        Initial joint velocities (rad/s); ``None`` means zero.
    """

    start: tuple[float, ...] = (-np.pi, 0.0)
    goal: tuple[float, ...] | None = None
    n_basis: int = 5
    n_steps: int = 100
    dt: float = 0.01
    alpha: float = 25.0
    beta: float | None = None
    alpha_z: float = 8.0 / 3.0
    tau: float = 1.0
    duration: float = 1.0
    overlap: float = 0.65
    start_velocity: tuple[float, ...] | None = field(default=None)

    def __post_init__(self) -> None:
        start = tuple(float(v) for v in np.atleast_1d(np.asarray(self.start, dtype=float)))
        object.__setattr__(self, "start", start)
        if self.goal is not None:
            goal = tuple(float(v) for v in np.atleast_1d(np.asarray(self.goal, dtype=float)))
            if len(goal) != len(start):
                raise ParameterError("goal", f"has {len(goal)} entries, start has {len(start)}")
            object.__setattr__(self, "goal", goal)
        if self.start_velocity is not None:
            sv = tuple(float(v) for v in np.atleast_1d(np.asarray(self.start_velocity, float)))
            if len(sv) != len(start):
                raise ParameterError(
                    "start_velocity", f"has {len(sv)} entries, start has {len(start)}"
                )
            object.__setattr__(self, "start_velocity", sv)
        if self.beta is None:
            object.__setattr__(self, "beta", self.alpha / 4.0)
        for name in ("start", "goal", "start_velocity"):
            val = getattr(self, name)
            if val is not None and not np.all(np.isfinite(val)):
                raise ParameterError(name, "must be finite")
        validate.integer("n_basis", self.n_basis, minimum=2, strict=True)
        validate.integer("n_steps", self.n_steps, minimum=2, strict=True)
        for name in ("dt", "alpha", "alpha_z", "tau", "duration", "overlap", "beta"):
            validate.positive(name, getattr(self, name))

    @property
    def n_joints(self) -> int:
        """Number of joints (length of ``start``)."""
        return len(self.start)

    @property
    def n_weights(self) -> int:
        """Length of a parameter vector: ``n_joints * n_basis``."""
        return self.n_joints * self.n_basis

    @property
    def goal_array(self) -> np.ndarray:
        """The goal as an array (the start when ``goal`` is None)."""
        return np.array(self.start if self.goal is None else self.goal)

    @property
    def time(self) -> np.ndarray:
        """Time of every grid point, ``i * dt`` (s)."""
        return np.arange(self.n_steps) * self.dt


#: The course's DMP: 2 joints, 5 basis functions each, 100 steps of 0.01 s.
COURSE_DMP = DMPParams()


def phase(params: DMPParams) -> np.ndarray:
    """Phase ``x[i]`` on the grid, ``x[0] = 1``, ``x[i+1] = x[i] (1 - alpha_z tau dt)``."""
    x = np.empty(params.n_steps)
    x[0] = 1.0
    for i in range(params.n_steps - 1):
        x[i + 1] = x[i] - params.alpha_z * x[i] * params.tau * params.dt
    return x


def basis(params: DMPParams) -> tuple[np.ndarray, np.ndarray]:
    """Centres ``c`` and widths ``h`` of the radial basis functions, each ``(n_basis,)``."""
    k = np.arange(params.n_basis)
    c = np.exp(-params.alpha_z * params.duration * k / (params.n_basis - 1))
    h = np.empty(params.n_basis)
    h[:-1] = 0.5 / (params.overlap * (c[1:] - c[:-1]) ** 2)
    h[-1] = h[-2]
    return c, h


def _features(params: DMPParams) -> np.ndarray:
    """Forcing-term features ``Phi[i, k] = psi_k(x_i) x_i / sum_k psi_k(x_i)``, ``(n_steps, K)``."""
    x = phase(params)
    c, h = basis(params)
    psi = np.exp(-h * (x[:, None] - c) ** 2)
    return psi * x[:, None] / psi.sum(axis=1, keepdims=True)


class DMPTrajectories(NamedTuple):
    """Desired joint trajectories, each ``(B, n_steps, n_joints)``."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


def _weights(weights: np.ndarray, params: DMPParams, name: str = "weights") -> np.ndarray:
    """Validate and reshape ``(B, n_weights)`` (or ``(n_weights,)``) to ``(B, J, K)``."""
    w = np.asarray(weights, dtype=float)
    if w.ndim == 1:
        w = w[None]
    if w.ndim != 2 or w.shape[1] != params.n_weights:
        raise ParameterError(
            name, f"expected shape (B, {params.n_weights}) or ({params.n_weights},), got {w.shape}"
        )
    if not np.all(np.isfinite(w)):
        raise ParameterError(name, "contains NaN or inf")
    return w.reshape(w.shape[0], params.n_joints, params.n_basis)


def integrate(weights: np.ndarray, params: DMPParams = COURSE_DMP) -> DMPTrajectories:
    """Integrate the DMP literally, step by step (vectorised over the batch).

    Parameters
    ----------
    weights : ndarray, shape (B, n_joints * n_basis) or (n_joints * n_basis,)
        Basis weights, joint-major: ``weights[:, j * n_basis + k]`` is joint ``j``'s ``w_k``.
    params : DMPParams
        The DMP.

    Returns
    -------
    DMPTrajectories
        Positions, velocities and accelerations, each ``(B, n_steps, n_joints)``;
        ``qdd[:, i]`` is the acceleration applied between points ``i`` and ``i+1``
        (and, for the last point, the same law evaluated there).
    """
    w = _weights(weights, params)
    phi = _features(params)
    g = params.goal_array
    a, b, tau, dt = params.alpha, params.beta, params.tau, params.dt
    n, nb = params.n_steps, w.shape[0]
    q = np.empty((nb, n, params.n_joints))
    qd = np.empty_like(q)
    qdd = np.empty_like(q)
    q[:, 0] = params.start
    qd[:, 0] = 0.0 if params.start_velocity is None else params.start_velocity
    forcing = np.einsum("ik,bjk->bij", phi, w)
    for i in range(n):
        qdd[:, i] = (a * (b * (g - q[:, i]) - qd[:, i] / tau) + forcing[:, i]) * tau**2
        if i + 1 < n:
            qd[:, i + 1] = qd[:, i] + qdd[:, i] * dt
            q[:, i + 1] = q[:, i] + qd[:, i + 1] * dt
    return DMPTrajectories(q, qd, qdd)


@functools.lru_cache(maxsize=32)
def response(params: DMPParams = COURSE_DMP) -> tuple[np.ndarray, np.ndarray]:
    """Linear response of one joint's DMP, cached per parameter set.

    Returns
    -------
    (R, A) : tuple of ndarray
        ``R`` has shape ``(3, n_steps, 3 + n_basis)``: for position, velocity
        and acceleration (first axis) at every grid point, the coefficients of
        ``(q0, qd0, g, w_0, ..., w_{K-1})``; ``A = R`` reshaped as
        ``(3 * n_steps, 3 + K)`` for one matrix product. Arrays are read-only.
    """
    k = params.n_basis
    one = DMPParams(
        start=(0.0,), goal=(0.0,), n_basis=k, n_steps=params.n_steps, dt=params.dt,
        alpha=params.alpha, beta=params.beta, alpha_z=params.alpha_z, tau=params.tau,
        duration=params.duration, overlap=params.overlap,
    )
    phi = _features(one)
    a, b, tau, dt = one.alpha, one.beta, one.tau, one.dt
    # Inputs: unit q0, unit qd0, unit g, unit w_k: integrate all 3 + K cases at once.
    ncase = 3 + k
    q = np.zeros((params.n_steps, ncase))
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    q[0, 0] = 1.0
    qd[0, 1] = 1.0
    g = np.zeros(ncase)
    g[2] = 1.0
    force = np.zeros((params.n_steps, ncase))
    force[:, 3:] = phi
    for i in range(params.n_steps):
        qdd[i] = (a * (b * (g - q[i]) - qd[i] / tau) + force[i]) * tau**2
        if i + 1 < params.n_steps:
            qd[i + 1] = qd[i] + qdd[i] * dt
            q[i + 1] = q[i] + qd[i + 1] * dt
    r = np.stack([q, qd, qdd])
    flat = r.reshape(3 * params.n_steps, ncase)
    r.setflags(write=False)
    flat.setflags(write=False)
    return r, flat


# The product runs in row blocks of one fixed size, zero-padded: every row then goes through
# the same BLAS kernel whatever the batch size or its position in the batch, so a
# trajectory depends on its own weights only (bitwise; a plain GEMM picks kernels and edge
# code by shape, which changes the last bits). Small blocks also keep OpenBLAS on the
# calling thread: its worker threads would spin and steal the cores from mujoco.rollout.
_BLOCK_ROWS = 32


@functools.lru_cache(maxsize=32)
def _response_columns(params: DMPParams) -> np.ndarray:
    """``response(params)[1].T`` as a C-contiguous (3 + K, 3 n) array (read-only).

    A transposed operand sends OpenBLAS down a path whose rounding depends on the row's
    position in the block; the contiguous one does not (tested).
    """
    cols = np.ascontiguousarray(response(params)[1].T)
    cols.setflags(write=False)
    return cols


def _blocked_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` in zero-padded blocks of :data:`_BLOCK_ROWS` rows, ``b`` C-contiguous."""
    n = a.shape[0]
    blocks = -(-n // _BLOCK_ROWS)
    padded = np.zeros((blocks * _BLOCK_ROWS, a.shape[1]))
    padded[:n] = a
    out = np.matmul(padded.reshape(blocks, _BLOCK_ROWS, a.shape[1]), b)
    return out.reshape(blocks * _BLOCK_ROWS, b.shape[1])[:n]


def trajectories(
    weights: np.ndarray, params: DMPParams = COURSE_DMP, *, validate: bool = True
) -> DMPTrajectories:
    """Desired trajectories of a batch of DMPs by one matrix product.

    Same result as :func:`integrate` (to rounding, ~1e-15 relative) at a
    fraction of the cost: the recursion is linear in the weights, start and goal.
    Each row depends on its own weights only, bitwise, whatever the batch around it.

    Parameters
    ----------
    weights : ndarray, shape (B, n_joints * n_basis) or (n_joints * n_basis,)
        Basis weights, joint-major (``weights[:, 0:K]`` drive joint 0).
    params : DMPParams
        The DMP (default: the course's).
    validate : bool
        Check shape and finiteness (raises :class:`~robolearn.errors.ParameterError`).

    Returns
    -------
    DMPTrajectories
        ``q``, ``qd``, ``qdd``, each ``(B, n_steps, n_joints)``.
    """
    if validate:
        w = _weights(weights, params)
    else:
        w = np.asarray(weights, dtype=float).reshape(-1, params.n_joints, params.n_basis)
    cols = _response_columns(params)
    nb, nj, n = w.shape[0], params.n_joints, params.n_steps
    inputs = np.empty((nb, nj, 3 + params.n_basis))
    inputs[:, :, 0] = params.start
    inputs[:, :, 1] = 0.0 if params.start_velocity is None else params.start_velocity
    inputs[:, :, 2] = params.goal_array
    inputs[:, :, 3:] = w
    out = _blocked_product(inputs.reshape(nb * nj, -1), cols)  # (B*J, 3*n)
    out = out.reshape(nb, nj, 3, n).transpose(2, 0, 3, 1)  # (3, B, n, J)
    return DMPTrajectories(out[0], out[1], out[2])
