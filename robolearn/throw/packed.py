"""K throws in one MuJoCo model: the course profile's batch engine.

A course-profile throw is a 4-DoF system (two arm joints, the ball's x and z) whose
MuJoCo step costs about a microsecond, most of it per-step overhead rather than
arithmetic. :class:`PackedModel` puts ``K`` independent throws into one world, so one
``mj_step`` advances ``K`` throws and the overhead is shared.

The packed model is the course's dynamics in joint space, built in code: per throw an
"arm" body of mass 1 on two orthogonal horizontal slides (its coordinates are the joint
angles q1, q2: joint-space inertia exactly diag(1, 1), and gravity, acting along z, exerts
exactly no force on them) driven by the same position and velocity actuators as the
hinges of ``models/pend2d_course.xml``, and the ball body on two slides (x, z) under
gravity. These are exactly the course's equations - the unit-inertia, uncoupled,
gravity-free arm the hinge MJCF approximates with armature 1 and 1e-12 kg links - with
fewer bodies, no geometry, no gravity compensation and one PD actuator per joint (see
:meth:`PackedModel.pack_controls`), which makes a packed step about twice as cheap. The
rewards match the course's numpy specification to ~1e-14 relative (the hinge model's
1e-12 kg links: ~6e-13; tested against :mod:`robolearn.throw.reference`). The copies
share no joint, contact (disabled) or constraint, so each copy's dynamics are exactly
those of ``copies=1``.

:meth:`PackedModel.pack_state` / :meth:`unpack` convert between the packed layout and
the single (hinge) model's full-physics state and sensor layout, so that everything
downstream (hand-over at the release, scoring, divergence checks) works per episode as
if each throw had its own model.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robolearn.throw.profiles import ThrowProfile

_FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS
_JOINTS = ("j1", "j2", "bx", "bz")
_ACTUATORS = ("a1", "a2")
_SENSORS = ("u1", "u2")


def _prefix(k: int) -> str:
    return "" if k == 0 else f"c{k}_"


def _packed_xml(copies: int) -> str:
    """MJCF of ``copies`` joint-space course throws (gains and options are set after compiling)."""
    bodies, acts, sens = [], [], []
    for k in range(copies):
        p = _prefix(k)
        bodies.append(
            f'<body name="{p}arm"><joint name="{p}j1" type="slide" axis="1 0 0"/>'
            f'<joint name="{p}j2" type="slide" axis="0 1 0"/>'
            '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body>'
            f'<body name="{p}ball"><joint name="{p}bx" type="slide" axis="1 0 0"/>'
            f'<joint name="{p}bz" type="slide" axis="0 0 1"/>'
            '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body>')
        acts.append(f'<general name="{p}a1" joint="{p}j1" biastype="affine"/>'
                    f'<general name="{p}a2" joint="{p}j2" biastype="affine"/>')
        sens.append(f'<jointactuatorfrc name="{p}u1" joint="{p}j1"/>'
                    f'<jointactuatorfrc name="{p}u2" joint="{p}j2"/>')
    return ('<mujoco model="pend2d_course_packed"><compiler autolimits="true"/>'
            '<option integrator="Euler"><flag contact="disable"/></option>'
            f'<worldbody>{"".join(bodies)}</worldbody>'
            f'<actuator>{"".join(acts)}</actuator><sensor>{"".join(sens)}</sensor></mujoco>')


class PackedModel:
    """``copies`` course-profile throws in one compiled model.

    Parameters
    ----------
    profile : ThrowProfile
        A profile with ``exact_course``.
    single : MjModel
        The configured single-throw (hinge) model: gains, gravity and time step are
        copied from it, so the profile's overrides carry over.
    copies : int
        Throws per packed model (``K``).
    """

    def __init__(self, profile: ThrowProfile, single: mujoco.MjModel, copies: int) -> None:
        if not profile.exact_course:
            raise ValueError("packing is the course profile's engine")
        self.copies = int(copies)
        model = mujoco.MjModel.from_xml_string(_packed_xml(self.copies))
        self.model = model
        model.opt.gravity[:] = single.opt.gravity
        model.opt.timestep = single.opt.timestep
        model.opt.integrator = single.opt.integrator
        model.opt.disableflags = single.opt.disableflags
        self.nstate = mujoco.mj_stateSize(model, _FULLPHYSICS)
        nq = model.nq
        cols, ctrl, sens = [], [], []
        for k in range(self.copies):
            p = _prefix(k)
            joints = [model.joint(p + j) for j in _JOINTS]
            cols.append([0] + [1 + j.qposadr[0] for j in joints]
                        + [1 + nq + j.dofadr[0] for j in joints])
            acts = [model.actuator(p + a).id for a in _ACTUATORS]
            for a, j in zip(acts, ("1", "2"), strict=True):  # the single model's PD gains
                kp = single.actuator_gainprm[single.actuator("p" + j).id, 0]
                kd = single.actuator_gainprm[single.actuator("v" + j).id, 0]
                model.actuator_gainprm[a, :] = 0.0
                model.actuator_gainprm[a, 0] = kp
                model.actuator_biasprm[a, :] = 0.0
                model.actuator_biasprm[a, 1] = single.actuator_biasprm[single.actuator("p" + j).id, 1]
                model.actuator_biasprm[a, 2] = single.actuator_biasprm[single.actuator("v" + j).id, 2]
                self._kd_over_kp = kd / kp
            ctrl.append(acts)
            sens.append([model.sensor_adr[model.sensor(p + s).id] for s in _SENSORS])
        #: (K, 9): packed state column of each single-model state column, per copy.
        self.state_cols = np.array(cols)
        self.ctrl_cols = np.array(ctrl).ravel()  # copy-major, like the packed controls
        self.sensor_cols = np.array(sens)
        single_cols = 1 + single.nq + single.nv
        if self.state_cols.shape[1] != single_cols or mujoco.mj_stateSize(
            single, _FULLPHYSICS
        ) != single_cols:
            raise ValueError("the packed layout does not match the single model's state")
        # MuJoCo lays the copies out one after the other; then (un)packing is reshaping
        # strided views instead of gathering columns.
        K, nj = self.copies, len(_JOINTS)
        regular = np.concatenate([np.zeros((K, 1), int),
                                  1 + np.arange(K * nj).reshape(K, nj),
                                  1 + K * nj + np.arange(K * nj).reshape(K, nj)], axis=1)
        self._regular = (np.array_equal(self.state_cols, regular)
                         and np.array_equal(self.ctrl_cols, np.arange(model.nu))
                         and np.array_equal(self.sensor_cols.ravel(), np.arange(model.nsensordata))
                         and self.nstate == 1 + 2 * K * nj)

    def rows(self, batch: int) -> int:
        """Packed rollout rows needed for ``batch`` throws."""
        return -(-batch // self.copies)

    def pack_state(self, states: np.ndarray) -> np.ndarray:
        """Single-model states (B, 9) -> packed states (rows, nstate); padding repeats row 0."""
        rows = self.rows(states.shape[0])
        padded = np.empty((rows * self.copies, states.shape[1]))
        padded[: states.shape[0]] = states
        padded[states.shape[0]:] = states[0]
        out = np.empty((rows, self.nstate))
        for k in range(self.copies):
            out[:, self.state_cols[k]] = padded[k:: self.copies]
        return out

    def pack_controls(self, ctrl: np.ndarray) -> np.ndarray:
        """Single-model controls (B, n, 4) -> packed (rows, n, 2K); padding repeats row 0.

        Each packed joint has one PD actuator, ``u = kp c - kp q - kd qd`` with
        ``c = q_des + (kd / kp) qd_des``: the single model's position plus velocity
        actuator in one (equal to rounding, ~1e-16 relative).
        """
        batch, n, _ = ctrl.shape
        rows = self.rows(batch)
        padded = np.empty((rows * self.copies, n, 2))
        np.multiply(ctrl[:, :, 2:4], self._kd_over_kp, out=padded[:batch])
        padded[:batch] += ctrl[:, :, 0:2]
        padded[batch:] = padded[0]
        grouped = padded.reshape(rows, self.copies, n, 2).transpose(0, 2, 1, 3)
        if self._regular:
            return np.ascontiguousarray(grouped).reshape(rows, n, self.model.nu)
        out = np.empty((rows, n, self.model.nu))
        out[:, :, self.ctrl_cols] = grouped.reshape(rows, n, -1)
        return out

    def unpack(self, states: np.ndarray, sensors: np.ndarray, batch: int):
        """Packed outputs (rows, n, .) -> per-throw states (B, n, 9) and sensors (B, n, 2)."""
        rows, n = states.shape[:2]
        K = self.copies
        if self._regular:
            nj = len(_JOINTS)
            st = np.empty((rows, K, n, 1 + 2 * nj))
            st[..., 0] = states[:, None, :, 0]
            st[..., 1:1 + nj] = states[:, :, 1:1 + K * nj].reshape(rows, n, K, nj).transpose(0, 2, 1, 3)
            st[..., 1 + nj:] = states[:, :, 1 + K * nj:].reshape(rows, n, K, nj).transpose(0, 2, 1, 3)
            se = sensors.reshape(rows, n, K, -1).transpose(0, 2, 1, 3)
            return (st.reshape(rows * K, n, -1)[:batch],
                    np.ascontiguousarray(se.reshape(rows * K, n, -1)[:batch]))
        st = states[:, :, self.state_cols]  # (rows, n, K, 9)
        se = sensors[:, :, self.sensor_cols]  # (rows, n, K, 2)
        st = st.transpose(0, 2, 1, 3).reshape(rows * self.copies, n, -1)[:batch]
        se = se.transpose(0, 2, 1, 3).reshape(rows * self.copies, n, -1)[:batch]
        return np.ascontiguousarray(st), np.ascontiguousarray(se)
