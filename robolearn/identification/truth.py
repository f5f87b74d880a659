"""Identification studies against the model's own parameters, and the data checks they need.

- :func:`check_dataset` - a data set's joint count, names and units against the model
  (a :class:`~robolearn.errors.ModelError` naming the mismatch);
- :func:`range_warnings` - positions outside the joint ranges the MJCF declares;
- :func:`fit_warnings` - joints whose nMSE is far above the noise level;
- :func:`exact_dataset` - noise-free, constraint-free data from MuJoCo's inverse dynamics
  at random in-range states (the reference data of the identification tests);
- :func:`compare_to_truth` - relative base-parameter error and per-joint held-out nMSE of a
  fitted estimator against ``base_.project(true_parameters())``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robolearn import validate
from robolearn.dataset import TorqueDataset
from robolearn.errors import ArgumentTypeError, ModelError, ParameterError
from robolearn.identification.metrics import nmse, relative_error
from robolearn.identification.regressor import TorqueRegressor
from robolearn.identification.robot import RigidBodyModel, load_robot

__all__ = [
    "NMSE_WARN", "check_dataset", "compare_to_truth", "exact_dataset", "fit_warnings",
    "force_units", "joint_units", "range_warnings",
]

#: nMSE above which a joint's fit is reported: the rigid-body model explains at most
#: ``1 - NMSE_WARN`` of that joint's torque variance (noise-free data reach ~1e-20; the
#: course's real recording reaches ~1e-2).
NMSE_WARN = 0.05

_DEFAULT_NAME = "q{}"


def joint_units(robot: RigidBodyModel) -> tuple[str, ...]:
    """Position unit per joint: ``"m"`` for slides, ``"rad"`` for hinges."""
    return tuple("m" if t == "slide" else "rad" for t in robot.joint_types)


def force_units(robot: RigidBodyModel) -> tuple[str, ...]:
    """Generalised-force unit per joint: ``"N"`` for slides, ``"N m"`` for hinges."""
    return tuple("N" if t == "slide" else "N m" for t in robot.joint_types)


def check_dataset(robot: RigidBodyModel, ds: TorqueDataset, *, source: str = "<dataset>",
                  model: str = "the model") -> None:
    """Refuse a data set that does not belong to ``robot``.

    Compares the joint count, the joint names (unless the file carries only the generic
    ``q1 .. qn``) and the position units (unless the file has none) with the model.

    Raises
    ------
    ModelError
        Naming the data set, the model and the first mismatch.
    """
    if ds.n_joints != robot.n_joints:
        raise ModelError(
            f"{source}: {ds.n_joints} joints in the data but {model} has {robot.n_joints} "
            f"({', '.join(robot.joint_names)})"
        )
    generic = tuple(_DEFAULT_NAME.format(i + 1) for i in range(ds.n_joints))
    if tuple(ds.joint_names) != generic and tuple(ds.joint_names) != robot.joint_names:
        pairs = [f"{a!r} vs {b!r}" for a, b in zip(ds.joint_names, robot.joint_names, strict=True)
                 if a != b]
        raise ModelError(
            f"{source}: joint names differ from {model} (data vs model: {', '.join(pairs)})"
        )
    units = joint_units(robot)
    for j, (have, want) in enumerate(zip(ds.units, units, strict=True)):
        if have and have != want:
            raise ModelError(
                f"{source}: joint {robot.joint_names[j]} is a {robot.joint_types[j]} of {model} "
                f"(unit {want}) but the data give unit {have!r}"
            )


def range_warnings(robot: RigidBodyModel, q: np.ndarray, *, tolerance: float = 1e-6) -> list[str]:
    """One message per limited joint whose positions leave the MJCF range."""
    m = robot.mj_model
    q = np.asarray(q, dtype=float)
    out = []
    for j, name in enumerate(robot.joint_names):
        if not m.jnt_limited[j]:
            continue
        lo, hi = m.jnt_range[j]
        outside = (q[:, j] < lo - tolerance) | (q[:, j] > hi + tolerance)
        if outside.any():
            out.append(
                f"joint {name}: {int(outside.sum())} of {q.shape[0]} samples outside its range "
                f"[{lo:.4g}, {hi:.4g}] (min {q[:, j].min():.4g}, max {q[:, j].max():.4g}); "
                "a simulation there meets the joint limit, whose force is not in the model"
            )
    return out


def fit_warnings(joint_names, values: np.ndarray, *, what: str = "nMSE",
                 threshold: float = NMSE_WARN, noise_nmse: np.ndarray | None = None) -> list[str]:
    """Joints whose ``values`` (nMSE) are far above the noise level.

    ``noise_nmse`` (per joint, e.g. noise variance over torque variance when the noise is
    known) raises each joint's threshold to ``max(threshold, 10 * noise_nmse)``.
    """
    values = np.asarray(values, dtype=float)
    limit = np.full(values.shape, threshold)
    if noise_nmse is not None:
        limit = np.maximum(limit, 10 * np.asarray(noise_nmse, dtype=float))
    bad = [(j, v) for (j, v), lim in zip(zip(joint_names, values, strict=True), limit, strict=True)
           if not v <= lim]
    if not bad:
        return []
    listed = ", ".join(f"{j} ({v:.3g})" for j, v in bad)
    return [f"{what} far above the noise level on joints {listed}: the rigid-body model does not "
            "explain these torques (contacts, joint limits or constraints in the data, a wrong "
            "model, or missing friction/armature columns?)"]


def exact_dataset(
    model,
    n_samples: int,
    seed: int | np.random.Generator = 0,
    *,
    margin: float = 0.05,
    velocity: float = 2.0,
    acceleration: float = 5.0,
) -> TorqueDataset:
    """Noise-free identification data: ``mj_inverse`` at random in-range states.

    Positions are uniform inside each joint's range shrunk by ``margin`` of its width
    (``[-pi, pi]`` for unlimited joints), velocities and accelerations uniform in
    ``[-velocity, velocity]`` and ``[-acceleration, acceleration]``. MuJoCo's constraint
    solver is disabled for the inverse dynamics (``mjDSBL_CONSTRAINT``): no contact,
    joint-limit, equality (e.g. the Panda's finger coupling) or friction-loss constraint
    force enters ``u``, so ``u`` is exactly the rigid-body model plus armature and
    damping - every sample is explained by the regressor, none is dropped.
    """
    robot = load_robot(model)
    n_samples = validate.integer("n_samples", n_samples, minimum=2)
    if not 0 <= margin < 0.5:
        raise ParameterError("margin", f"must be in [0, 0.5), got {margin}")
    rng = np.random.default_rng(seed)
    lim = np.clip(robot.joint_limits(np.pi), -np.pi, np.pi)
    width = lim[:, 1] - lim[:, 0]
    lo, hi = lim[:, 0] + margin * width, lim[:, 1] - margin * width
    n = robot.n_joints
    q = lo + (hi - lo) * rng.random((n_samples, n))
    dq = rng.uniform(-velocity, velocity, (n_samples, n))
    ddq = rng.uniform(-acceleration, acceleration, (n_samples, n))
    m = robot.mj_model
    saved = int(m.opt.disableflags)
    m.opt.disableflags = saved | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    try:
        u = robot.mj_inverse(q, dq, ddq)
    finally:
        m.opt.disableflags = saved
    return TorqueDataset(q, dq, ddq, u, rate=None, joint_names=robot.joint_names,
                         units=joint_units(robot))


def compare_to_truth(est, X_test=None, U_test=None, *, true_parameters=None) -> dict:
    """A fitted rigid-body estimator against the model's own parameters.

    Returns ``relative_base_error`` (``|theta - K pi_true| / |K pi_true|``), the
    per-parameter ``truth`` and ``estimate`` and, with held-out data, ``heldout_nmse`` per
    joint and ``heldout_relative_error`` (``|U_hat - U| / |U|``). ``true_parameters``
    (standard, in the regressor's order) replaces ``regressor_.true_parameters()``, e.g.
    when the simulation added friction to the file's.
    """
    from robolearn.identification.base import EstimatorBase

    rbd = getattr(est, "rbd_", est)
    if isinstance(est, EstimatorBase):
        est.check_fitted()
    if not isinstance(getattr(rbd, "regressor_", None), TorqueRegressor):
        raise ArgumentTypeError("est", "must be a fitted rigid-body estimator (OLS, WLS, PhysicalLS, "
                                f"HybridGP), got {type(est).__name__}")
    reg: TorqueRegressor = rbd.regressor_
    if rbd.fixed_index_.size:
        raise ParameterError("est", "a fit with fixed parameters has no ground truth to compare")
    pi = (reg.true_parameters() if true_parameters is None
          else validate.array("true_parameters", true_parameters))
    if pi.shape != (reg.n_parameters,):
        raise ParameterError("true_parameters", f"expected {reg.n_parameters} values, got {pi.shape}")
    truth = rbd.base_.project(pi)
    theta = np.asarray(rbd.base_parameters_, dtype=float)
    out = {
        "relative_base_error": relative_error(theta, truth),
        "truth": dict(zip(rbd.base_.names, truth.tolist(), strict=True)),
        "estimate": dict(zip(rbd.base_.names, theta.tolist(), strict=True)),
    }
    if X_test is not None:
        if U_test is None:
            raise ParameterError("U_test", "needed with X_test")
        U_test = validate.array("U_test", U_test)
        U_hat = est.predict(X_test)
        out["heldout_nmse"] = dict(zip(reg.robot.joint_names, nmse(U_test, U_hat).tolist(), strict=True))
        out["heldout_relative_error"] = relative_error(U_hat, U_test)
    return out
