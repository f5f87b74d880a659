"""The stacked joint-torque regressor ``u = Y(q, dq, ddq) pi`` of a MuJoCo chain.

The inertial part is :func:`pinocchio.computeJointTorqueRegressor` (10
parameters per body in Pinocchio's order ``[m, mx, my, mz, Ixx, Ixy, Iyy, Ixz,
Iyz, Izz]``, first and second moments about the joint frame). Per-joint
columns add what MuJoCo's inverse dynamics contains and Pinocchio's regressor
lacks:

- armature ``Ia``: rotor inertia on the diagonal of the mass matrix, column ``ddq_j``;
- viscous damping ``Fv`` (MuJoCo ``damping``), column ``dq_j``;
- Coulomb friction ``Fc`` (MuJoCo ``frictionloss``), column ``sign(dq_j)``;
- a joint-torque offset ``u0`` (optional, off by default), column ``1``: a constant bias of
  the torque sensor or the motor-current reading, which no MuJoCo parameter has (its truth
  is 0 for a model file, or what a simulation added).

The Coulomb column is exact for MuJoCo's inverse dynamics whenever the joint
moves (the soft friction constraint is saturated); near zero velocity MuJoCo's
friction is a smooth stiction model that no column reproduces.

Batching
--------
Pinocchio's Python API evaluates one sample per call. Measured on the
Spinbot, a bare :func:`pinocchio.rnea` call costs about 0.7 us and a
:func:`pinocchio.computeJointTorqueRegressor` call plus storing its 3 x 30
result about 1.4 us: the per-sample loop is bound by call overhead, and no
batched regressor exists in Pinocchio's Python API (a model holding ``K``
copies of the chain gives a block-diagonal ``K n x 10 K n`` regressor whose
size grows as ``K^2`` and gains nothing). Two backends therefore exist:

``"numpy"`` (default)
    The same recursive algorithm as Pinocchio's (forward pass of spatial
    velocities and accelerations in joint frames, body regressors
    ``I a + v x* I v`` linear in the 10 parameters, backward projection onto
    the ancestors' motion subspaces), vectorised over samples in chunks, on
    the kinematic tree read from the Pinocchio model (parents, joint
    placements) with the MuJoCo joint axes. Rotations about coordinate axes and
    identity placements (the common MJCF case) take short paths that touch
    only the components that change. It agrees with Pinocchio to ~1e-13 (tested).
    100k samples: 0.88x (Spinbot) and 0.64x (pend2d) the time of a bare
    per-sample :func:`pinocchio.rnea` loop on the shared 2-core machine (before
    the short paths: 1.7-2.2x).
``"pinocchio"``
    One :func:`pinocchio.computeJointTorqueRegressor` call per sample: the
    reference.

``benchmarks/bench_identification.py`` times both against bare per-sample
:func:`pinocchio.rnea` calls on 100k samples.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.identification.robot import RigidBodyModel, load_robot

__all__ = [
    "BACKENDS", "TorqueRegressor", "body_regressor", "check_states", "declared", "random_states",
]

BACKENDS = ("numpy", "pinocchio")
_CHUNK = 4096  # samples per vectorised chunk: keeps the (chunk, 6, 10) blocks in cache


def _skew(w: np.ndarray) -> np.ndarray:
    """Batched cross-product matrices, shape (..., 3, 3)."""
    out = np.zeros((*w.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def _inertia_map(w: np.ndarray) -> np.ndarray:
    """``L(w)`` with ``I w = L(w) [Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``, shape (..., 3, 6)."""
    out = np.zeros((*w.shape[:-1], 3, 6))
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    out[..., 0, 0], out[..., 0, 1], out[..., 0, 3] = x, y, z
    out[..., 1, 1], out[..., 1, 2], out[..., 1, 4] = x, y, z
    out[..., 2, 3], out[..., 2, 4], out[..., 2, 5] = x, y, z
    return out


def body_regressor(v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Batched :func:`pinocchio.bodyRegressor`: ``I a + v x* I v = Y pi``, shape (..., 6, 10).

    ``v`` and ``a`` are spatial motions ``[linear, angular]`` of shape (..., 6).
    """
    vl, w, al, aw = v[..., :3], v[..., 3:], a[..., :3], a[..., 3:]
    Sw = _skew(w)
    out = np.zeros((*v.shape[:-1], 6, 10))
    lin = al + np.cross(w, vl)
    out[..., :3, 0] = lin
    out[..., :3, 1:4] = _skew(aw) + Sw @ Sw
    out[..., 3:, 1:4] = -_skew(lin)
    out[..., 3:, 4:] = _inertia_map(aw) + Sw @ _inertia_map(w)
    return out


def check_states(n: int, q, dq, ddq, *, what: str = "samples") -> tuple[np.ndarray, ...]:
    """Validate and return (q, dq, ddq) as float arrays of shape (N, n)."""
    out = []
    for label, arr in (("q", q), ("dq", dq), ("ddq", ddq)):
        a = validate.array(label, arr, finite=False)
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or a.shape[1] != n:
            raise ParameterError(label, f"{what}: expected shape (N, {n}), got {np.shape(arr)}")
        if not np.all(np.isfinite(a)):
            raise ParameterError(label, f"{what}: contains non-finite values")
        out.append(np.ascontiguousarray(a))
    if not out[0].shape == out[1].shape == out[2].shape:
        raise ParameterError("q", f"q, dq and ddq differ in length: {[a.shape for a in out]}")
    return tuple(out)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product along the first axis (structure-of-arrays layout)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    np.multiply(a[1], b[2], out=out[0])
    out[0] -= a[2] * b[1]
    np.multiply(a[2], b[0], out=out[1])
    out[1] -= a[0] * b[2]
    np.multiply(a[0], b[1], out=out[2])
    out[2] -= a[1] * b[0]
    return out


_PLANE = {0: (1, 2), 1: (2, 0), 2: (0, 1)}


def _rotate_coordinate(k: int, sin: np.ndarray, cos: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Rotate x (3, ..., N) about the coordinate axis e_k by the angle with these sin/cos
    (two components change: 4 multiplications instead of Rodrigues' general form)."""
    i, j = _PLANE[k]
    out = np.empty_like(x)
    out[k] = x[k]
    np.multiply(x[i], cos, out=out[i])
    out[i] -= x[j] * sin
    np.multiply(x[i], sin, out=out[j])
    out[j] += x[j] * cos
    return out


def _rodrigues(axis: np.ndarray, sin: np.ndarray, sign: float, cos: np.ndarray, x: np.ndarray):
    """Rotate x (3, ..., N) about ``axis`` by the angle whose sine is ``sign * sin``."""
    k = axis.reshape((3,) + (1,) * (x.ndim - 1))
    dot = np.tensordot(axis, x, axes=(0, 0))
    return x * cos + _cross(k, x) * (sign * sin) + k * (dot * (1.0 - cos))


def _body_regressor_soa(vl, w, al, aw) -> tuple[np.ndarray, np.ndarray]:
    """:func:`body_regressor` in SoA layout: force rows (3, 4, N) (the other six columns
    are zero) and torque rows (3, 10, N)."""
    N = vl.shape[-1]
    f = np.zeros((3, 4, N))
    tau = np.zeros((3, 10, N))
    lin = al + _cross(w, vl)
    f[:, 0] = lin
    # S(aw) + S(w)^2 = S(aw) + w w^T - |w|^2 I
    f[:, 1:4] = w[:, None] * w[None, :]
    ww = (w * w).sum(axis=0)
    for i in range(3):
        f[i, 1 + i] -= ww
    f[0, 2] -= aw[2]
    f[0, 3] += aw[1]
    f[1, 1] += aw[2]
    f[1, 3] -= aw[0]
    f[2, 1] -= aw[1]
    f[2, 2] += aw[0]
    # -S(lin)
    tau[0, 2], tau[0, 3] = lin[2], -lin[1]
    tau[1, 1], tau[1, 3] = -lin[2], lin[0]
    tau[2, 1], tau[2, 2] = lin[1], -lin[0]
    # L(aw) + S(w) L(w), with I x = L(x) [Ixx, Ixy, Iyy, Ixz, Iyz, Izz]
    L = np.zeros((3, 6, N))
    L[0, 0], L[0, 1], L[0, 3] = w
    L[1, 1], L[1, 2], L[1, 4] = w
    L[2, 3], L[2, 4], L[2, 5] = w
    tau[:, 4:] = _cross(w[:, None, :], L)
    tau[0, 4] += aw[0]
    tau[0, 5] += aw[1]
    tau[0, 7] += aw[2]
    tau[1, 5] += aw[0]
    tau[1, 6] += aw[1]
    tau[1, 8] += aw[2]
    tau[2, 7] += aw[0]
    tau[2, 8] += aw[1]
    tau[2, 9] += aw[2]
    return f, tau


def declared(flag: bool | None, values: np.ndarray, name: str) -> bool:
    """``flag`` if given, else whether the model declares a non-zero value for some joint."""
    if flag is None:
        return bool(np.any(np.asarray(values, dtype=float) != 0.0))
    if not isinstance(flag, bool | np.bool_):
        raise ParameterError(name, f"must be True, False or None (from the model), got {flag!r}")
    return bool(flag)


class TorqueRegressor:
    """``Y(q, dq, ddq)`` for a chain, with optional armature / viscous / Coulomb columns.

    Parameters
    ----------
    model
        Anything :func:`robolearn.identification.robot.load_robot` accepts.
    armature, viscous, coulomb
        One column per joint for rotor inertia (MuJoCo ``armature``), viscous damping
        (``damping``) and Coulomb friction (``frictionloss``). ``None`` (default): read from
        the model - a column set is included exactly when the MJCF declares a non-zero value
        for some joint, so that :meth:`true_parameters` is the simulated model's complete
        parameter vector. ``True`` / ``False`` force the columns on or off.
    offsets
        One constant column per joint for a torque offset ``u0_<joint>`` (default False: MuJoCo
        models have none).
    backend
        ``"numpy"`` (vectorised, default) or ``"pinocchio"`` (one call per sample);
        see the module docstring.

    Attributes
    ----------
    robot : RigidBodyModel
    names : list of str
        Parameter names, ``10 * n`` inertial ones then ``Ia_<joint>``, ``Fv_<joint>``,
        ``Fc_<joint>``, ``u0_<joint>`` as enabled.
    """

    def __init__(
        self,
        model,
        *,
        armature: bool | None = None,
        viscous: bool | None = None,
        coulomb: bool | None = None,
        offsets: bool = False,
        backend: str = "numpy",
    ) -> None:
        self.robot: RigidBodyModel = load_robot(model)
        m = self.robot.mj_model
        self.armature = declared(armature, m.dof_armature, "armature")
        self.viscous = declared(viscous, m.dof_damping, "viscous")
        self.coulomb = declared(coulomb, m.dof_frictionloss, "coulomb")
        if not isinstance(offsets, bool | np.bool_):
            raise ParameterError("offsets", f"must be True or False, got {offsets!r}")
        self.offsets = bool(offsets)
        if backend not in BACKENDS:
            raise ParameterError("backend", f"unknown {backend!r} (choose from {BACKENDS})")
        self.backend = backend
        self._pin = self.robot.pin_model
        self._pin_data = self._pin.createData()
        m = self.robot.mj_model
        self._parents = [int(self._pin.parents[j]) - 1 for j in range(1, self._pin.njoints)]
        self._placements = [
            (self._pin.jointPlacements[j].rotation.copy(), self._pin.jointPlacements[j].translation.copy())
            for j in range(1, self._pin.njoints)
        ]
        self._axes = [np.array(m.jnt_axis[j], dtype=float) for j in range(m.njnt)]
        # fast paths: identity placement rotations and axes along +-e_k (most MJCF chains)
        self._identity = [np.allclose(R, np.eye(3), rtol=0, atol=1e-15) for R, _ in self._placements]
        self._coordinate = []
        for s in self._axes:
            k = int(np.argmax(np.abs(s)))
            along = np.abs(s[k]) == 1.0 and np.count_nonzero(s) == 1
            self._coordinate.append((k, float(np.sign(s[k]))) if along else None)
        self._hinge = [t == "hinge" for t in self.robot.joint_types]
        names = self.robot.inertial_parameter_names()
        for flag, prefix in ((self.armature, "Ia"), (self.viscous, "Fv"), (self.coulomb, "Fc"),
                             (self.offsets, "u0")):
            if flag:
                names += [f"{prefix}_{j}" for j in self.robot.joint_names]
        self.names: list[str] = names

    @property
    def n_joints(self) -> int:
        return self.robot.n_joints

    @property
    def n_inertial(self) -> int:
        return 10 * self.robot.n_joints

    @property
    def n_parameters(self) -> int:
        return len(self.names)

    @property
    def n_offsets(self) -> int:
        """Number of torque-offset columns (the last ones): ``n_joints`` or 0. Unlike friction
        and armature, an offset may have either sign."""
        return self.n_joints if self.offsets else 0

    def true_parameters(self) -> np.ndarray:
        """The MuJoCo model's own parameter vector in :attr:`names` order.

        With the default (model-declared) columns, ``self(q, dq, ddq) @ true_parameters()``
        is MuJoCo's ``mj_inverse`` of the unconstrained model (tested), and
        ``base_parameters(self).project(true_parameters())`` is the ground truth that an
        identification from noise-free simulated data must recover.
        """
        m = self.robot.mj_model
        parts = [self.robot.inertial_parameters()]
        if self.armature:
            parts.append(np.asarray(m.dof_armature, float))
        if self.viscous:
            parts.append(np.asarray(m.dof_damping, float))
        if self.coulomb:
            parts.append(np.asarray(m.dof_frictionloss, float))
        if self.offsets:
            parts.append(np.zeros(self.n_joints))  # a model file has no torque offset
        return np.concatenate(parts)

    def inertial(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """The inertial regressor (Pinocchio's) for each sample, shape (N, n, 10 n).

        ``q`` is in MuJoCo's convention (the ``qpos0`` offset is removed here).
        """
        n, p = self.n_joints, self.n_inertial
        q, dq, ddq = check_states(n, q, dq, ddq)
        q = q - self.robot.q_offset
        out = np.empty((q.shape[0], n, p))
        if self.backend == "pinocchio":
            f, model, data = pin.computeJointTorqueRegressor, self._pin, self._pin_data
            for i, (qi, vi, ai) in enumerate(zip(q, dq, ddq, strict=True)):
                out[i] = f(model, data, qi, vi, ai)
            return out
        for start in range(0, q.shape[0], _CHUNK):
            sl = slice(start, start + _CHUNK)
            out[sl] = self._inertial_numpy(q[sl], dq[sl], ddq[sl])
        return out

    def _inertial_numpy(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        # Structure-of-arrays layout: samples on the last axis, so that every
        # small 3-vector/3x3 operation is a handful of long contiguous vector ops.
        # The pose of joint frame i in its parent is (Rp A(q), pp + Rp t(q)) with a
        # constant placement (Rp, pp) and a joint motion that is a Rodrigues
        # rotation A about the axis s (hinge) or a translation t = s q (slide).
        N, n = q.shape
        qT, vT, aT = q.T, dq.T, ddq.T
        YT = np.zeros((n, 10 * n, N))
        g = -self.robot.gravity  # the base accelerates upwards instead of gravity acting
        trig: list[Any] = []
        pos: list[Any] = []
        vel: list[Any] = []
        acc: list[Any] = []
        for i in range(n):
            Rp, pp = self._placements[i]
            s = self._axes[i]
            if self._hinge[i]:
                sc = (np.sin(qT[i]), np.cos(qT[i]))
                p = pp[:, None]
            else:
                sc = None
                p = pp[:, None] + (Rp @ s)[:, None] * qT[i]
            parent = self._parents[i]
            if parent < 0:
                vl, w = np.zeros((3, N)), np.zeros((3, N))
                al = self._to_child(i, sc, np.broadcast_to(g[:, None], (3, N)))
                aw = np.zeros((3, N))
            else:
                (vl, w), (al, aw) = vel[parent], acc[parent]
                # motion from the parent frame into this joint's frame: R^T (v + w x p), R^T w
                vl, w = self._to_child(i, sc, vl + _cross(w, p)), self._to_child(i, sc, w)
                al, aw = self._to_child(i, sc, al + _cross(aw, p)), self._to_child(i, sc, aw)
            sv = s[:, None] * vT[i]
            sa = s[:, None] * aT[i]
            if self._hinge[i]:  # S = [0, s]; a += v x (S dq) + S ddq
                w = w + sv
                al = al + _cross(vl, sv)
                aw = aw + _cross(w, sv) + sa
            else:  # S = [s, 0]
                vl = vl + sv
                al = al + _cross(w, sv) + sa
            trig.append(sc)
            pos.append(p)
            vel.append((vl, w))
            acc.append((al, aw))
        for k in range(n):
            # force rows f (3, 4, N): only m and the first moments produce a force;
            # torque rows tau (3, 10, N); both in frame k, then moved up the tree
            f, tau = _body_regressor_soa(*vel[k], *acc[k])
            j = k
            while True:
                s = self._axes[j]
                if self._hinge[j]:
                    YT[j, 10 * k : 10 * k + 10] = np.tensordot(s, tau, axes=(0, 0))
                else:
                    YT[j, 10 * k : 10 * k + 4] = np.tensordot(s, f, axes=(0, 0))
                parent = self._parents[j]
                if parent < 0:
                    break
                # force from frame j into its parent: f' = R f, n' = R n + p x f'
                f = self._to_parent(j, trig[j], f)
                tau = self._to_parent(j, trig[j], tau)
                tau[:, :4] += _cross(pos[j][:, None, :], f)
                j = parent
        return YT.transpose(2, 0, 1)

    def _to_child(self, i: int, sc, x: np.ndarray) -> np.ndarray:
        """``R_i^T x`` for x of shape (3, N): constant placement, then the joint rotation."""
        y = x if self._identity[i] else np.tensordot(self._placements[i][0].T, x, axes=(1, 0))
        return y if sc is None else self._rotate(i, sc, -1.0, y)

    def _to_parent(self, i: int, sc, x: np.ndarray) -> np.ndarray:
        """``R_i x`` for x of shape (3, ..., N)."""
        if sc is not None:
            x = self._rotate(i, sc, 1.0, x)
        return x if self._identity[i] else np.tensordot(self._placements[i][0], x, axes=(1, 0))

    def _rotate(self, i: int, sc, sign: float, x: np.ndarray) -> np.ndarray:
        """Joint rotation of hinge ``i`` (``sign=-1``: its transpose) applied to x (3, ..., N)."""
        coord = self._coordinate[i]
        if coord is None:
            return _rodrigues(self._axes[i], sc[0], sign, sc[1], x)
        return _rotate_coordinate(coord[0], (sign * coord[1]) * sc[0], sc[1], x)

    def __call__(self, q, dq, ddq) -> np.ndarray:
        """The full regressor, shape (N, n, n_parameters); joint ``j`` of sample ``i`` is
        ``Y[i, j] @ pi``."""
        Y = self.inertial(q, dq, ddq)
        extra = []
        dq = np.atleast_2d(np.asarray(dq, float))
        eye = np.eye(self.n_joints)
        if self.armature:
            extra.append(np.atleast_2d(np.asarray(ddq, float))[:, :, None] * eye)
        if self.viscous:
            extra.append(dq[:, :, None] * eye)
        if self.coulomb:
            extra.append(np.sign(dq)[:, :, None] * eye)
        if self.offsets:
            extra.append(np.broadcast_to(eye, (dq.shape[0], *eye.shape)))
        if extra:
            Y = np.concatenate([Y, *extra], axis=2)
        return Y

    def stacked(self, q, dq, ddq) -> np.ndarray:
        """The regressor stacked sample by sample, shape (N * n, n_parameters)."""
        Y = self(q, dq, ddq)
        return Y.reshape(-1, Y.shape[2])


def random_states(
    robot: RigidBodyModel,
    n_samples: int,
    seed: int | np.random.Generator = 0,
    *,
    velocity: float = 2.0,
    acceleration: float = 5.0,
    unlimited: float = np.pi,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Uniform in-range positions, uniform velocities and accelerations.

    Positions are drawn inside each joint's range (``[-unlimited, unlimited]``
    for unlimited joints and capped there), velocities in ``[-velocity, velocity]``
    and accelerations in ``[-acceleration, acceleration]``.
    """
    validate.instance("robot", robot, RigidBodyModel)
    n_samples = validate.integer("n_samples", n_samples, minimum=0)
    seed = seed if isinstance(seed, np.random.Generator) else validate.seed("seed", seed)
    velocity = validate.non_negative("velocity", velocity)
    acceleration = validate.non_negative("acceleration", acceleration)
    unlimited = validate.positive("unlimited", unlimited)
    rng = np.random.default_rng(seed)
    lim = np.clip(robot.joint_limits(unlimited), -unlimited, unlimited)
    n = robot.n_joints
    q = lim[:, 0] + (lim[:, 1] - lim[:, 0]) * rng.random((n_samples, n))
    dq = rng.uniform(-velocity, velocity, (n_samples, n))
    ddq = rng.uniform(-acceleration, acceleration, (n_samples, n))
    return q, dq, ddq
