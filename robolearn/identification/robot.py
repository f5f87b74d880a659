"""The rigid-body model identification works on: a MuJoCo chain as a Pinocchio model.

The Pinocchio model is built from the *compiled* :class:`mujoco.MjModel`
(body poses, joint anchors and axes, inertial frames, masses), not by a second
parser reading the XML. That keeps both libraries on exactly the same
kinematics and inertias for anything MuJoCo compiles (shipped names, paths,
:class:`mujoco.MjSpec`, :class:`mujoco.MjModel`), including bodies with
several joints, joint anchors away from the body origin, non-zero joint
``ref`` values and welded (joint-less) bodies, whose inertia is merged into
their moving parent. Bodies carrying a free joint (a thrown ball) are removed
first with :func:`robolearn.mjcf.strip_free_bodies`; any other joint type
than hinge or slide is a :class:`~robolearn.errors.ModelError`.

Pinocchio numbers one inertial parameter set per *joint*; a MuJoCo body with
``k`` joints becomes ``k`` Pinocchio joints of which the first ``k - 1``
carry no inertia. Parameter names use the MuJoCo body name (and the joint
name for such intermediate joints), e.g. ``m_arm``, ``mx_arm``, ``Izz_arm``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from robolearn import validate
from robolearn.errors import ArgumentTypeError, ModelError, ParameterError
from robolearn.mjcf import compile_spec, load_spec, spec_notes, strip_free_bodies

__all__ = ["INERTIAL_PARAMETERS", "RigidBodyModel", "load_robot"]

#: Pinocchio's order of the 10 inertial parameters of one body (``Inertia.toDynamicParameters``);
#: first moments and rotational inertia are about the joint frame's origin.
INERTIAL_PARAMETERS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)


@dataclass(frozen=True, eq=False)
class RigidBodyModel:
    """A MuJoCo hinge/slide chain and its Pinocchio twin.

    Attributes
    ----------
    name : str
        Model name (MJCF ``model`` attribute).
    mj_model : mujoco.MjModel
        The compiled chain (free bodies removed).
    pin_model : pinocchio.Model
        The same chain for Pinocchio; joint ``k + 1`` is MuJoCo joint ``k``.
    joint_names : tuple of str
        MuJoCo joint names in model order (the data columns).
    link_names : tuple of str
        One label per Pinocchio joint: the body it moves (``body/joint`` for
        the inertia-free intermediate joints of a multi-joint body).
    joint_types : tuple of str
        ``"hinge"`` or ``"slide"`` per joint.
    q_offset : ndarray, shape (n,)
        MuJoCo's ``qpos0`` per joint; Pinocchio's ``q`` is ``q_mujoco - q_offset``.
    removed_bodies : tuple of str
        Free bodies removed before building the chain.
    notes : tuple of str
        What loading changed in the file (:func:`robolearn.mjcf.spec_notes`, e.g. the
        geoms of missing mesh files ignored).
    """

    name: str
    mj_model: mujoco.MjModel
    pin_model: pin.Model
    joint_names: tuple[str, ...]
    link_names: tuple[str, ...]
    joint_types: tuple[str, ...]
    q_offset: np.ndarray
    removed_bodies: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def gravity(self) -> np.ndarray:
        """Gravity vector (m/s^2) in the world frame."""
        return np.array(self.mj_model.opt.gravity, dtype=float)

    def inertial_parameter_names(self) -> list[str]:
        """``10 * n_joints`` names in Pinocchio's order, e.g. ``m_arm``, ``mx_arm``, ..."""
        return [f"{p}_{link}" for link in self.link_names for p in INERTIAL_PARAMETERS]

    def inertial_parameters(self) -> np.ndarray:
        """The model's own inertial parameters (the ground truth for simulated data)."""
        return np.concatenate(
            [self.pin_model.inertias[j].toDynamicParameters() for j in range(1, self.n_joints + 1)]
        )

    def joint_limits(self, unlimited: float = np.pi) -> np.ndarray:
        """Array (n, 2) of joint ranges; ``[-unlimited, unlimited]`` where MuJoCo has none."""
        unlimited = validate.positive("unlimited", unlimited)
        lim = np.tile([-unlimited, unlimited], (self.n_joints, 1))
        m = self.mj_model
        for j in range(self.n_joints):
            if m.jnt_limited[j]:
                lim[j] = m.jnt_range[j]
        return lim

    def mj_inverse(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """MuJoCo's inverse dynamics ``qfrc_inverse`` for each sample, shape (N, n)."""
        n = self.n_joints
        q, dq, ddq = (np.atleast_2d(validate.array(label, a, ndim=(1, 2)))
                      for label, a in (("q", q), ("dq", dq), ("ddq", ddq)))
        for label, a in (("q", q), ("dq", dq), ("ddq", ddq)):
            if a.shape != (q.shape[0], n):
                raise ParameterError(label, f"must have shape ({q.shape[0]}, {n}) like q, "
                                     f"got {a.shape}")
        data = mujoco.MjData(self.mj_model)
        out = np.empty_like(q)
        for i in range(q.shape[0]):
            data.qpos[:] = q[i]
            data.qvel[:] = dq[i]
            data.qacc[:] = ddq[i]
            mujoco.mj_inverse(self.mj_model, data)
            out[i] = data.qfrc_inverse
        return out


def _se3(quat: np.ndarray, pos: np.ndarray) -> pin.SE3:
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, np.asarray(quat, dtype=float))
    return pin.SE3(rot.reshape(3, 3), np.asarray(pos, dtype=float))


def _compile(model) -> tuple[mujoco.MjModel, tuple[str, ...], tuple[str, ...]]:
    if isinstance(model, mujoco.MjModel):
        free = [
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.jnt_bodyid[j]))
            for j in range(model.njnt)
            if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE)
        ]
        if free:
            raise ModelError(
                f"the MjModel has free bodies ({', '.join(map(str, free))}); pass the MJCF path "
                "or an MjSpec so that they can be removed"
            )
        return model, (), ()
    if not isinstance(model, str | Path | mujoco.MjSpec):
        raise ArgumentTypeError(
            "model", f"expected a shipped name, an MJCF path, an MjSpec or an MjModel, "
            f"got {type(model).__name__}"
        )
    spec = load_spec(model)
    removed = tuple(strip_free_bodies(spec))
    what = "spec" if isinstance(model, mujoco.MjSpec) else str(model)
    return compile_spec(spec, what=what), removed, spec_notes(spec)


def load_robot(model) -> RigidBodyModel:
    """Build the :class:`RigidBodyModel` of a shipped name, MJCF path, spec or compiled model.

    Parameters
    ----------
    model
        ``"spinbot"``, ``"pend2d"``, a path to an MJCF file, a :class:`mujoco.MjSpec`,
        a :class:`mujoco.MjModel`, or an existing :class:`RigidBodyModel` (returned as is).

    Raises
    ------
    ModelError
        If the model cannot be loaded or has joints other than hinges and slides.
    """
    if isinstance(model, RigidBodyModel):
        return model
    m, removed, notes = _compile(model)
    if m.njnt == 0:
        raise ModelError(f"{model}: the model has no joints")
    bad = [
        mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"#{j}"
        for j in range(m.njnt)
        if int(m.jnt_type[j]) not in (_HINGE, _SLIDE)
    ]
    if bad:
        raise ModelError(f"only hinge and slide joints can be identified; found {', '.join(bad)}")

    pm = pin.Model()
    pm.gravity = pin.Motion(np.concatenate([m.opt.gravity, np.zeros(3)]))
    # frame[b] = (pinocchio joint id, pose of body b's frame in that joint's frame)
    frame: dict[int, tuple[int, pin.SE3]] = {0: (0, pin.SE3.Identity())}
    joint_names, links, types = [], [], []
    for b in range(1, m.nbody):
        parent_joint, parent_pose = frame[int(m.body_parentid[b])]
        body_name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
        cur_joint, cur_pose = parent_joint, parent_pose * _se3(m.body_quat[b], m.body_pos[b])
        first, count = int(m.body_jntadr[b]), int(m.body_jntnum[b])
        for j in range(first, first + count):
            anchor = np.array(m.jnt_pos[j], dtype=float)
            axis = np.array(m.jnt_axis[j], dtype=float)
            jname = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
            if int(m.jnt_type[j]) == _HINGE:
                jm, kind = pin.JointModelRevoluteUnaligned(axis), "hinge"
            else:
                jm, kind = pin.JointModelPrismaticUnaligned(axis), "slide"
            placement = cur_pose * pin.SE3(np.eye(3), anchor)
            cur_joint = pm.addJoint(cur_joint, jm, placement, jname)
            cur_pose = pin.SE3(np.eye(3), -anchor)  # body frame seen from the new joint frame
            joint_names.append(jname)
            types.append(kind)
            links.append(body_name if j == first + count - 1 else f"{body_name}/{jname}")
        if cur_joint != 0:  # bodies welded to the world do not move: no dynamics
            inertia = pin.Inertia(
                float(m.body_mass[b]), np.zeros(3), np.diag(np.asarray(m.body_inertia[b], float))
            )
            pm.appendBodyToJoint(cur_joint, inertia, cur_pose * _se3(m.body_iquat[b], m.body_ipos[b]))
        frame[b] = (cur_joint, cur_pose)
    q_offset = np.array([m.qpos0[m.jnt_qposadr[j]] for j in range(m.njnt)], dtype=float)
    model_name = Path(model).stem if isinstance(model, str | Path) else "model"
    pm.name = model_name
    return RigidBodyModel(
        name=model_name,
        mj_model=m,
        pin_model=pm,
        joint_names=tuple(joint_names),
        link_names=tuple(links),
        joint_types=tuple(types),
        q_offset=q_offset,
        removed_bodies=removed,
        notes=notes,
    )
