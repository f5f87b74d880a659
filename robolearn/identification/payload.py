"""Payload identification: the 10 inertial parameters of an unknown load on a named body.

With the arm's own dynamics known - from its file (the model's parameters) or from a fit
(an estimator identified on data without the payload) - the joint torques measured with the
payload differ from the arm's by the payload's contribution alone,

    u - u_arm(q, dq, ddq) = Y_B(q, dq, ddq) phi,

where ``phi`` holds the payload's parameters in the frame of the body ``B`` it is fixed to
(Pinocchio's order ``m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz``: first moments and
rotational inertia about ``B``'s origin, in ``B``'s axes; :data:`PAYLOAD_PARAMETERS`) and
``Y_B`` is the regressor of that body alone: the 10 columns of the Pinocchio joint that
moves ``B``, mapped from ``B``'s frame to the joint frame by the (linear) rigid-body
transformation of inertial parameters (:func:`frame_map`).

Two estimates are offered: least squares (``method="ols"``) and a physically consistent one
(``method="physical"``), a semidefinite program over the payload's 4 x 4 pseudo-inertia
matrix (positive semidefinite: ``m >= 0``, inertia PSD, the triangle inequalities;
Wensing, Kim & Slotine 2017), solved with cvxpy. Parameters the data do not excite are
reported (their least-squares estimates are ``nan``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
import pinocchio as pin

from robolearn.errors import ModelError, ParameterError
from robolearn.identification.base import check_U, split_X
from robolearn.identification.consistency import SOLVERS, pseudo_inertia_parameters
from robolearn.identification.least_squares import data_identifiability
from robolearn.identification.metrics import nmse
from robolearn.identification.regressor import TorqueRegressor
from robolearn.identification.robot import INERTIAL_PARAMETERS, RigidBodyModel, load_robot

__all__ = [
    "METHODS", "PAYLOAD_PARAMETERS", "PayloadFit", "body_placement", "consistent", "frame_map",
    "identify_payload", "payload_parameters", "payload_regressor", "pseudo_inertia",
]

#: The payload's parameters, in Pinocchio's order (``Inertia.toDynamicParameters``).
PAYLOAD_PARAMETERS = INERTIAL_PARAMETERS
METHODS = ("ols", "physical")


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _sym(phi: np.ndarray) -> np.ndarray:
    ixx, ixy, iyy, ixz, iyz, izz = phi[4:]
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def frame_map(placement: pin.SE3) -> np.ndarray:
    """The 10 x 10 matrix taking inertial parameters in a frame ``B`` to a frame ``A``, where
    ``placement`` is ``B``'s pose in ``A`` (``r_A = R r_B + p``).

    ``m' = m``, ``h' = R h + m p`` and, about ``A``'s origin,
    ``I' = R I R^T - [p]x [R h]x - [R h]x [p]x - m [p]x^2``: linear in the parameters, so the
    matrix is built column by column from unit vectors (which need not be physical).
    """
    R, p = np.asarray(placement.rotation), np.asarray(placement.translation)
    P = _skew(p)
    out = np.empty((10, 10))
    for k in range(10):
        e = np.zeros(10)
        e[k] = 1.0
        m, h = e[0], R @ e[1:4]
        H = _skew(h)
        inertia = R @ _sym(e) @ R.T - P @ H - H @ P - m * P @ P
        out[:, k] = [m, *(h + m * p), inertia[0, 0], inertia[0, 1], inertia[1, 1], inertia[0, 2],
                     inertia[1, 2], inertia[2, 2]]
    return out


def body_placement(robot: RigidBodyModel, body: str) -> tuple[int, pin.SE3]:
    """The Pinocchio joint that moves ``body`` and the body frame's pose in that joint's frame.

    Raises
    ------
    ModelError
        When the model has no such body, or the body is welded to the world (no joint moves
        it: a payload there exerts no joint torque).
    """
    m = robot.mj_model
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
    if b < 0:
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(1, m.nbody)]
        raise ModelError(f"{robot.name}: no body {body!r} (bodies: {', '.join(map(str, names))})")
    a = b
    while a > 0 and m.body_jntnum[a] == 0:  # welded bodies move with their parent's joint
        a = int(m.body_parentid[a])
    if a == 0:
        raise ModelError(f"{robot.name}: body {body!r} is fixed to the world; a payload on it exerts "
                         "no joint torque")
    joint = int(m.body_jntadr[a] + m.body_jntnum[a] - 1) + 1  # Pinocchio joint k + 1 = MuJoCo joint k
    data = mujoco.MjData(m)
    data.qpos[:] = m.qpos0  # Pinocchio's q = 0
    mujoco.mj_kinematics(m, data)
    pd = robot.pin_model.createData()
    pin.forwardKinematics(robot.pin_model, pd, np.zeros(robot.pin_model.nq))
    world_body = pin.SE3(data.xmat[b].reshape(3, 3).copy(), data.xpos[b].copy())
    return joint, pd.oMi[joint].inverse() * world_body


def payload_regressor(robot, body: str, q, dq, ddq) -> np.ndarray:
    """``Y_B``, shape (N, n, 10): the joint torques of unit payload parameters on ``body``."""
    robot = load_robot(robot)
    joint, placement = body_placement(robot, body)
    reg = TorqueRegressor(robot, armature=False, viscous=False, coulomb=False)
    Y = reg.inertial(q, dq, ddq)[:, :, 10 * (joint - 1):10 * joint]
    return Y @ frame_map(placement)


def payload_parameters(mass: float, com, inertia) -> np.ndarray:
    """Parameters (Pinocchio's order, about the frame's origin) of a body of ``mass`` with its
    centre of mass at ``com`` and rotational ``inertia`` (3 x 3) about the centre of mass."""
    return pin.Inertia(float(mass), np.asarray(com, float), np.asarray(inertia, float)).toDynamicParameters()


@dataclass(frozen=True)
class PayloadFit:
    """An identified payload.

    Attributes
    ----------
    body : str
        The body the payload is fixed to; the parameters are in its frame.
    method : str
        ``"ols"`` or ``"physical"``.
    parameters : ndarray (10,)
        :data:`PAYLOAD_PARAMETERS` about the body frame's origin (``nan`` where unidentified).
    std_errors : ndarray (10,)
        Least-squares standard errors (``inf`` where unidentified).
    identified : ndarray of bool (10,)
        Which parameters the data determine.
    nmse : ndarray (n,)
        Per-joint nMSE of the payload torques ``u - u_arm`` against ``Y_B phi``.
    arm : str
        ``"model"`` (the arm's file) or the fitted estimator's class name.
    """

    body: str
    method: str
    parameters: np.ndarray
    std_errors: np.ndarray
    identified: np.ndarray
    nmse: np.ndarray
    arm: str
    joint_names: tuple[str, ...] = field(default=())

    @property
    def mass(self) -> float:
        return float(self.parameters[0])

    @property
    def com(self) -> np.ndarray:
        """Centre of mass in the body frame (m)."""
        return self.parameters[1:4] / self.parameters[0]

    @property
    def inertia(self) -> np.ndarray:
        """Rotational inertia about the centre of mass, body axes (kg m^2)."""
        c = self.com
        return _sym(self.parameters) - self.mass * (_skew(c).T @ _skew(c))

    def to_dict(self) -> dict:
        names = list(PAYLOAD_PARAMETERS)
        return {"body": self.body, "method": self.method, "arm": self.arm,
                "parameters": dict(zip(names, self.parameters.tolist(), strict=True)),
                "std_errors": dict(zip(names, self.std_errors.tolist(), strict=True)),
                "unidentified": [k for k, ok in zip(names, self.identified, strict=True) if not ok],
                "mass": self.mass, "com": self.com.tolist(), "inertia_about_com": self.inertia.tolist(),
                "nmse": dict(zip(self.joint_names, self.nmse.tolist(), strict=True))}


def _arm_torques(arm, robot: RigidBodyModel, X: np.ndarray) -> tuple[np.ndarray, str]:
    n = robot.n_joints
    if hasattr(arm, "predict"):
        if arm.n_features_in_ != 3 * n:
            raise ParameterError("arm", f"the estimator was fitted on {arm.n_features_in_ // 3} joints, the "
                                 f"model has {n}")
        return np.asarray(arm.predict(X), float), type(arm).__name__
    q, dq, ddq = split_X(X, n)
    reg = TorqueRegressor(robot)
    return reg(q, dq, ddq) @ reg.true_parameters(), "model"


def pseudo_inertia(phi: np.ndarray) -> np.ndarray:
    """The 4 x 4 pseudo-inertia ``[[S, h], [h^T, m]]`` with ``S = tr(I) / 2 * 1 - I`` of a parameter
    vector (about the frame origin); positive semidefinite exactly when physically consistent."""
    phi = np.asarray(phi, dtype=float)
    inertia = _sym(phi)
    out = np.empty((4, 4))
    out[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    out[:3, 3] = out[3, :3] = phi[1:4]
    out[3, 3] = phi[0]
    return out


def consistent(phi: np.ndarray, tol: float = 0.0) -> bool:
    """Whether ``phi`` is physically consistent: its pseudo-inertia's eigenvalues ``>= -tol``."""
    return bool(np.all(np.isfinite(phi)) and np.linalg.eigvalsh(pseudo_inertia(phi)).min() >= -tol)


def _physical(A: np.ndarray, b: np.ndarray, solver: str) -> np.ndarray:
    import cvxpy as cp

    J = cp.Variable((4, 4), PSD=True, name="J")
    phi = cp.hstack(pseudo_inertia_parameters(J))
    scale = max(float(np.linalg.norm(b)), 1e-12)
    objective = cp.sum_squares(A @ phi - b) / scale**2 + 1e-12 * cp.sum_squares(phi)
    problem = cp.Problem(cp.Minimize(objective))
    try:
        problem.solve(solver=solver)
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as exc:  # solver panics surface as BaseException subclasses
        raise ParameterError("solver", f"{solver} failed on the payload problem "
                             f"({type(exc).__name__})") from None
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise ParameterError("solver", f"{solver}: payload problem status {problem.status}")
    return np.asarray(phi.value, dtype=float)


def identify_payload(arm, body: str, X, U, *, model=None, method: str = "ols",
                     solver: str = "CLARABEL") -> PayloadFit:
    """Estimate the payload on ``body`` from data ``X = [q, dq, ddq]``, ``U`` taken with it.

    Parameters
    ----------
    arm
        The arm without the payload: anything :func:`load_robot` accepts (its parameters are
        the file's), or a fitted estimator of the arm (``predict`` gives its torques; its
        ``regressor_.robot`` is the model unless ``model`` is given).
    body
        Name of the body the payload is fixed to.
    X, U
        Data with the payload: (N, 3n) and (N, n).
    model
        The arm's model when ``arm`` is an estimator without one.
    method
        ``"ols"`` (least squares) or ``"physical"`` (physically consistent SDP).
    solver
        cvxpy solver of ``method="physical"``.
    """
    if method not in METHODS:
        raise ParameterError("method", f"unknown {method!r} (choose from {', '.join(METHODS)})")
    if solver not in SOLVERS:
        raise ParameterError("solver", f"unknown {solver!r} (choose from {', '.join(SOLVERS)})")
    if hasattr(arm, "predict"):
        if not hasattr(arm, "n_features_in_"):
            raise ParameterError("arm", f"the {type(arm).__name__} estimator is not fitted")
        source = model if model is not None else getattr(getattr(arm, "regressor_", None), "robot", None)
        if source is None:
            source = getattr(getattr(getattr(arm, "rbd_", None), "regressor_", None), "robot", None)
        if source is None:
            raise ParameterError("model", "needed: the estimator carries no model")
        robot = load_robot(source)
    else:
        robot = load_robot(arm if model is None else model)
    n = robot.n_joints
    q, dq, ddq = split_X(X, n)
    U = check_U(U, q.shape[0], n)
    u_arm, label = _arm_torques(arm, robot, np.hstack([q, dq, ddq]))
    residual = U - u_arm
    Y = payload_regressor(robot, body, q, dq, ddq)
    A, b = Y.reshape(-1, 10), residual.ravel()
    identified, scale, _null = data_identifiability(A, PAYLOAD_PARAMETERS)
    sol, *_ = np.linalg.lstsq(A[:, identified] / scale[identified], b, rcond=None)
    phi = np.full(10, np.nan)
    phi[identified] = sol / scale[identified]
    dof = max(A.shape[0] - int(identified.sum()), 1)
    sigma2 = float(np.sum((A[:, identified] @ phi[identified] - b) ** 2)) / dof
    std = np.full(10, np.inf)
    cov = np.linalg.pinv(A[:, identified].T @ A[:, identified]) * sigma2
    std[identified] = np.sqrt(np.maximum(np.diag(cov), 0.0))
    if method == "physical" and not (identified.all() and consistent(phi)):
        phi = _physical(A, b, solver)  # else least squares is feasible, hence the constrained optimum
    predicted = (Y @ np.where(np.isfinite(phi), phi, 0.0))
    return PayloadFit(body=body, method=method, parameters=phi, std_errors=std, identified=identified,
                      nmse=nmse(residual, predicted), arm=label, joint_names=robot.joint_names)
