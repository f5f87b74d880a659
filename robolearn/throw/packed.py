"""K throws in one MuJoCo model: the course profile's batch engine.

A course-profile throw is a 4-DoF model (two hinges, two ball slides) whose
MuJoCo step costs about a microsecond, most of it per-step overhead rather
than arithmetic. :class:`PackedModel` attaches ``K`` independent copies of the
arm and ball to one world, so one ``mj_step`` advances ``K`` throws and the
overhead is shared. The copies share no joint, contact or constraint (the
course model has contacts disabled), so each copy's dynamics are exactly those
of the single model.

:meth:`PackedModel.pack_state` / :meth:`unpack` convert between the packed
layout and the single model's full-physics state and sensor layout, so that
everything downstream (hand-over at the release, scoring, divergence checks)
works per episode as if each throw had its own model.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robolearn.assets import model_path
from robolearn.throw.profiles import ThrowProfile

_FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS
_JOINTS = ("j1", "j2", "bx", "bz")
_ACTUATORS = ("p1", "p2", "v1", "v2")
_SENSORS = ("u1", "u2")
_SCENERY = ("backdrop", "target", "shoulder_marker")


def _prefix(k: int) -> str:
    return "" if k == 0 else f"c{k}_"


class PackedModel:
    """``copies`` course-profile throws in one compiled model.

    Parameters
    ----------
    profile : ThrowProfile
        A profile with ``exact_course`` (the model file must hold bodies
        ``link1`` and ``ball`` and the joints, actuators and sensors above).
    single : MjModel
        The configured single-throw model (gains, gravity, time step are copied
        from it, so the profile's overrides carry over).
    copies : int
        Throws per packed model (``K``).
    """

    def __init__(self, profile: ThrowProfile, single: mujoco.MjModel, copies: int) -> None:
        self.copies = int(copies)
        spec = mujoco.MjSpec.from_file(str(model_path(profile.model_file)))
        for k in range(1, self.copies):
            child = mujoco.MjSpec.from_file(str(model_path(profile.model_file)))
            for item in list(child.geoms) + list(child.sites) + list(child.lights):
                if item.name in _SCENERY or isinstance(item, mujoco.MjsLight):
                    child.delete(item)
            for body in ("link1", "ball"):
                spec.worldbody.add_frame().attach_body(child.body(body), _prefix(k), "")
        model = spec.compile()
        self.model = model
        model.opt.gravity[:] = single.opt.gravity
        model.opt.timestep = single.opt.timestep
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
            for a, name in zip(acts, _ACTUATORS, strict=True):  # the single model's gains
                src = single.actuator(name).id
                model.actuator_gainprm[a] = single.actuator_gainprm[src]
                model.actuator_biasprm[a] = single.actuator_biasprm[src]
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
        """Single-model controls (B, n, 4) -> packed (rows, n, 4K); padding repeats row 0."""
        batch, n, _ = ctrl.shape
        rows = self.rows(batch)
        padded = np.empty((rows * self.copies, n, ctrl.shape[2]))
        padded[:batch] = ctrl
        padded[batch:] = ctrl[0]
        grouped = padded.reshape(rows, self.copies, n, -1).transpose(0, 2, 1, 3)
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
