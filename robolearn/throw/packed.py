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

from robolearn.errors import ParameterError
from robolearn.throw.kinematics import ee_velocity, forward_kinematics
from robolearn.throw.profiles import ThrowProfile

__all__ = ["PackedModel", "PackedPhysical"]

_FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS
_JOINTS = ("j1", "j2", "bx", "bz")
_ACTUATORS = ("a1", "a2")
_SENSORS = ("u1", "u2")
_NOTHING_TO_DO = ("mjDSBL_CONSTRAINT", "mjDSBL_EQUALITY", "mjDSBL_FRICTIONLOSS", "mjDSBL_LIMIT",
                  "mjDSBL_SPRING", "mjDSBL_DAMPER", "mjDSBL_CLAMPCTRL", "mjDSBL_WARMSTART",
                  "mjDSBL_FILTERPARENT", "mjDSBL_MIDPHASE")


def _prefix(k: int) -> str:
    return "" if k == 0 else f"c{k}_"


_AXES = ("1 0 0", "0 1 0", "0 0 1")


def _pairs(x: np.ndarray) -> np.ndarray:
    """A float array whose last axis pairs up (two joints) as complex items: the same bytes,
    so that transposing copies move 16-byte items instead of 8-byte ones (bit for bit)."""
    return x.view(np.complex128)


def _packed_xml(copies: int, ball: bool = True) -> str:
    """MJCF of ``copies`` joint-space course throws (gains and options are set after compiling).

    ``ball=False``: the arms only, for the segment in which the ball sits on the end
    effector (its body would be simulated for nothing). Without a ball nothing feels
    gravity (it is switched off), so the arms' joints go three to a body, on slides along
    x, y and z (joint-space inertia still exactly the identity): a third fewer bodies, whose
    per-body stages cost about as much as a joint's (~14% fewer instructions per step).
    The joints keep their copy-major order.
    """
    bodies, acts, sens = [], [], []
    if not ball:
        joints = [f"{_prefix(k)}{j}" for k in range(copies) for j in ("j1", "j2")]
        for b in range(0, len(joints), 3):
            slides = "".join(f'<joint name="{name}" type="slide" axis="{axis}"/>'
                             for name, axis in zip(joints[b : b + 3], _AXES, strict=False))
            bodies.append(f'<body name="arms{b // 3}">{slides}'
                          '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body>')
    for k in range(copies):
        p = _prefix(k)
        if ball:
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
    ball : bool
        False: arms only (the hold segment); states and sensors (un)pack to the single
        model's layout all the same, the ball on the end effector.
    """

    def __init__(self, profile: ThrowProfile, single: mujoco.MjModel, copies: int,
                 ball: bool = True) -> None:
        if not profile.exact_course:
            raise ValueError("packing is the course profile's engine")
        self.copies = int(copies)
        self.has_ball = bool(ball)
        self._joints = _JOINTS if ball else _JOINTS[:2]
        self._scratch: dict[tuple[int, ...], np.ndarray] = {}
        model = mujoco.MjModel.from_xml_string(_packed_xml(self.copies, self.has_ball))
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
            joints = [model.joint(p + j) for j in self._joints]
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
        if single.nq != len(_JOINTS) or mujoco.mj_stateSize(single, _FULLPHYSICS) != single_cols:
            raise ValueError("the packed layout does not match the single model's state")
        # MuJoCo lays the copies out one after the other; then (un)packing is reshaping
        # strided views instead of gathering columns (the layout the code relies on).
        K, nj = self.copies, len(self._joints)
        regular = np.concatenate([np.zeros((K, 1), int),
                                  1 + np.arange(K * nj).reshape(K, nj),
                                  1 + K * nj + np.arange(K * nj).reshape(K, nj)], axis=1)
        if not (np.array_equal(self.state_cols, regular)
                and np.array_equal(self.ctrl_cols, np.arange(model.nu))
                and np.array_equal(self.sensor_cols.ravel(), np.arange(model.nsensordata))
                and self.nstate == 1 + 2 * K * nj):
            raise ValueError("unexpected layout of the packed model")
        # Stages this model has nothing for (no constraint, limit, spring, damper or
        # friction): skipping them changes no bit and saves ~15% of a step.
        for name in _NOTHING_TO_DO + (() if self.has_ball else ("mjDSBL_GRAVITY",)):
            model.opt.disableflags |= getattr(mujoco.mjtDisableBit, name).value

    def rows(self, batch: int) -> int:
        """Packed rollout rows needed for ``batch`` throws."""
        return -(-batch // self.copies)

    def pack_state(self, states: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Single-model states (B, 9) -> packed states (rows, nstate); padding repeats row 0."""
        batch, K, nj = states.shape[0], self.copies, len(self._joints)
        sq, sv = slice(1, 1 + nj), slice(1 + len(_JOINTS), 1 + len(_JOINTS) + nj)
        rows = self.rows(batch)
        if out is None:
            out = np.empty((rows, self.nstate))
        if rows * K != batch:
            padded = np.empty((rows * K, states.shape[1]))
            padded[:batch] = states
            padded[batch:] = states[0]
            states = padded
        grouped = states.reshape(rows, K, -1)
        out[:, 1 : 1 + K * nj].reshape(rows, K, nj)[...] = grouped[:, :, sq]
        out[:, 1 + K * nj :].reshape(rows, K, nj)[...] = grouped[:, :, sv]
        # One time per packed model, its first throw's: never another row's throw (a throw 0
        # reset by a blow-up would put every row off time and flag the whole batch).
        out[:, 0] = grouped[:, 0, 0]
        return out

    def pack_references(self, q_des: np.ndarray, qd_des: np.ndarray,
                        out: np.ndarray | None = None) -> np.ndarray:
        """References (B, n, 2) -> packed controls (rows, n, 2K); padding repeats row 0.

        Each packed joint has one PD actuator, ``u = kp c - kp q - kd qd`` with
        ``c = q_des + (kd / kp) qd_des``: the single model's position plus velocity
        actuator in one (equal to rounding, ~1e-16 relative).
        """
        batch, n, _ = q_des.shape
        rows, K = self.rows(batch), self.copies
        if out is None:
            out = np.empty((rows, n, 2 * K))
        # Computed per (throw, joint) along the steps, the DMP's own memory order (its
        # trajectories are views with the steps contiguous), then transposed once into the
        # packed (step, throw, joint) order.
        c = self._scratch.get(c_shape := (rows * K, 2, n))
        if c is None:  # kept: a fresh buffer per call costs page faults (the engine's lock
            if len(self._scratch) > 8:  # serialises the calls that share it)
                self._scratch.clear()
            c = self._scratch[c_shape] = np.empty(c_shape)
        np.multiply(qd_des.transpose(0, 2, 1), self._kd_over_kp, out=c[:batch])
        c[:batch] += q_des.transpose(0, 2, 1)
        c[batch:] = c[0]
        out[...] = c.reshape(rows, 2 * K, n).transpose(0, 2, 1)
        return out

    def pack_controls(self, ctrl: np.ndarray) -> np.ndarray:
        """Single-model controls (B, n, 4) (desired angles, desired rates) -> packed (rows, n, 2K)."""
        return self.pack_references(ctrl[:, :, 0:2], ctrl[:, :, 2:4])

    # ------------------------------------------------------- per-throw read-outs
    def _blocks(self, states: np.ndarray):
        rows, n = states.shape[:2]
        K, nj = self.copies, len(self._joints)
        return (states[:, :, 1 : 1 + K * nj].reshape(rows, n, K, nj),
                states[:, :, 1 + K * nj :].reshape(rows, n, K, nj))

    def _single(self, states: np.ndarray) -> np.ndarray:
        """Packed states (rows, n, .) -> single-layout (rows * K, n, 9); without a ball
        model, the ball where it is held: on the end effector, with its velocity."""
        rows, n = states.shape[:2]
        K, nj, nfull = self.copies, len(self._joints), len(_JOINTS)
        st = np.empty((rows, K, n, 1 + 2 * nfull))
        st[..., 0] = states[:, None, :, 0]
        q, v = self._blocks(states)
        st[..., 1 : 1 + nj] = q.transpose(0, 2, 1, 3)
        st[..., 1 + nfull : 1 + nfull + nj] = v.transpose(0, 2, 1, 3)
        if not self.has_ball:
            arm_q, arm_v = st[..., 1:3], st[..., 1 + nfull : 3 + nfull]
            st[..., 3:5] = forward_kinematics(arm_q)
            st[..., 3 + nfull :] = ee_velocity(arm_q, arm_v)
        return st.reshape(rows * K, n, -1)

    def last_states(self, states: np.ndarray, batch: int) -> np.ndarray:
        """Single-model states (B, 9) after the last step of packed ``states`` (rows, n, .)."""
        return self._single(states[:, -1:])[:batch, 0]

    def peaks(self, states: np.ndarray, sensors: np.ndarray, batch: int):
        """Per throw: largest ``|state coordinate|`` and ``|torque|`` over the steps, final time (B,).

        Reduced over the steps first (contiguous, vectorised over the columns), then per
        copy; max and min propagate NaN.
        """
        rows = states.shape[0]
        K, nj = self.copies, len(self._joints)
        col = np.maximum(states.max(axis=1), -states.min(axis=1))  # (rows, nstate)
        peak = np.maximum(col[:, 1 : 1 + K * nj].reshape(rows, K, nj).max(axis=2),
                          col[:, 1 + K * nj :].reshape(rows, K, nj).max(axis=2))
        peak = np.maximum(peak, col[:, :1])  # the row's time
        ucol = np.maximum(sensors.max(axis=1), -sensors.min(axis=1))  # (rows, 2K)
        u = ucol.reshape(rows, K, 2).max(axis=2)
        final = np.repeat(states[:, -1, 0], K)
        return peak.ravel()[:batch], u.ravel()[:batch], final[:batch]

    def torque_sq(self, sensors: np.ndarray, batch: int) -> np.ndarray:
        """Sum over the steps of ``||u||^2`` per throw (B,), in the order of the unpacked rows."""
        rows, n = sensors.shape[:2]
        u = np.ascontiguousarray(_pairs(sensors).reshape(rows, n, self.copies).transpose(0, 2, 1))
        u = u.view(np.float64).reshape(rows * self.copies, 2 * n)[:batch]
        with np.errstate(over="ignore", invalid="ignore"):
            return (u * u).sum(axis=1)

    def ball(self, states: np.ndarray, batch: int) -> np.ndarray:
        """Ball position (x, z) after the last step, per throw (B, 2)."""
        if not self.has_ball:
            return self.last_states(states, batch)[:, 3:5].copy()
        q = self._blocks(states[:, -1:])[0][:, 0]  # (rows, K, 4)
        return q[:, :, 2:4].reshape(-1, 2)[:batch].copy()

    def unpack(self, states: np.ndarray, sensors: np.ndarray, batch: int):
        """Packed outputs (rows, n, .) -> per-throw states (B, n, 9) and sensors (B, n, 2)."""
        rows, n = states.shape[:2]
        se = sensors.reshape(rows, n, self.copies, -1).transpose(0, 2, 1, 3)
        return (self._single(states)[:batch],
                np.ascontiguousarray(se.reshape(rows * self.copies, n, -1)[:batch]))


# ------------------------------------------------------------------------ physical profile
# Per copy: nq, nv, nu, nsensordata.
_PART_SIZES = {"held": (2, 2, 4, 2), "arm": (2, 2, 4, 2), "ball": (7, 6, 0, 0)}


class PackedPhysical:
    """``copies`` physical-profile throws in one compiled model, each exactly as if alone.

    ``part`` (:mod:`robolearn.throw.hold`): ``"held"``, the arm with the ball rigidly part
    of link 2 (2 dofs per throw; no constraint, contact or limit stage); after the
    release ``"arm"``, the arm alone, and ``"ball"``, the free ball alone (6 dofs, no
    actuator or sensor; it collides with the ground when that is on). Copy 0 is the part's
    model itself (names unprefixed, the world's planes, sites and lights); copies ``k >= 1``
    are its bodies, actuators and sensors attached with the prefix ``c{k}_``
    (:class:`mujoco.MjSpec`), each configured like a single model. The copies share no
    joint, so the dynamics are block-diagonal; what keeps a copy's numbers those of a
    single-throw model, bit for bit (tested for any neighbours, torque limit, ground):

    - no contact between copies: the balls keep ``contype`` but get ``conaffinity`` 0, so
      they collide with the ground (when it is on) and never with each other; each
      ball-ground contact is its own constraint island (MuJoCo's island solver);
    - the solver settings that couple copies are fixed for single and packed models alike
      by the profile (:func:`~robolearn.throw.model.configure_model`: no warm start,
      sparse Jacobians; MuJoCo's automatic choice turns sparse above 60 dofs);
    - stages with nothing to do (joint limits, friction loss; contact and constraints
      where nothing can touch) are disabled: a bitwise no-op that saves time.

    MuJoCo lays the copies out one after the other, so (un)packing states, controls and
    sensors is reshaping (the layout is checked at construction).
    """

    PARTS = ("held", "arm", "ball")

    def __init__(self, profile: ThrowProfile, copies: int, part: str = "held") -> None:
        from robolearn.throw import hold
        from robolearn.throw.model import configure_model

        if profile.exact_course:
            raise ParameterError("profile", "PackedPhysical packs the physical profile")
        if not isinstance(part, str) or part not in self.PARTS:
            raise ParameterError("part", f"must be one of {self.PARTS}, got {part!r}")
        self.copies = K = int(copies)
        self.part = part
        self._scratch: dict[tuple, np.ndarray] = {}
        self.held = part == "held"
        build = {"held": hold.held_spec, "arm": hold.arm_spec, "ball": hold.ball_spec}[part]

        # Without ground contact the ball's geom is only its mass: an explicit inertial
        # (the geom's, bit for bit) spares the pipeline placing it every step.
        bare_ball = part == "held" or (part == "ball" and not profile.ground)
        single = build(profile).compile() if bare_ball else None

        def make():
            child = build(profile)
            if part != "ball":  # the links' geoms are drawings only (mass 0, no contact),
                for name in ("link1", "link2"):  # the tip site a marker: not simulated
                    for geom in child.body(name).geoms:
                        child.delete(geom)
                child.delete(child.site("ee"))
            if bare_ball:
                hold.inertial_only(child, "ball", like=single)
            return child

        spec = make()
        for k in range(1, K):
            child = make()
            world = child.worldbody
            for element in [*world.geoms, *world.sites, *world.lights]:
                child.delete(element)
            spec.attach(child, frame=spec.worldbody.add_frame(), prefix=_prefix(k))
        if part == "ball" and profile.ground:
            for k in range(K):
                spec.geom(_prefix(k) + "ball").conaffinity = 0
        model = spec.compile()
        if part == "ball":
            hold.configure_ball(model, profile)
        else:
            for k in range(K):
                configure_model(model, profile, prefix=_prefix(k))
            hold.configure_held(model)
        self.model = model
        self.nstate = mujoco.mj_stateSize(model, _FULLPHYSICS)
        self.control_spec = mujoco.mjtState.mjSTATE_CTRL.value
        #: Columns of one packed control vector (the actuators, copy-major).
        self.ncontrol = mujoco.mj_stateSize(model, self.control_spec)
        # The per-copy sizes and the copy-major layout the reshapes rely on.
        self.nq, self.nv = model.nq // K, model.nv // K
        self.nu, self.nsensor = model.nu // K, model.nsensordata // K
        sizes = (model.nq, model.nv, model.nu, model.nsensordata)
        per_copy = (self.nq, self.nv, self.nu, self.nsensor)
        regular = (self.nstate == 1 + model.nq + model.nv and model.neq == 0
                   and self.ncontrol == model.nu and per_copy == _PART_SIZES[part]
                   and all(K * s == t for s, t in zip(per_copy, sizes, strict=True)))
        first = "ball" if part == "ball" else "j1"
        for k in range(K):
            p = _prefix(k)
            regular &= (model.joint(p + first).qposadr[0] == k * self.nq
                        and model.joint(p + first).dofadr[0] == k * self.nv
                        and (part == "ball" or (
                            model.actuator(p + "p1").id == k * self.nu
                            and model.sensor_adr[model.sensor(p + "u1").id] == k * self.nsensor)))
        if not regular:
            raise ValueError("unexpected layout of the packed physical model")

    def rows(self, batch: int) -> int:
        """Packed rollout rows needed for ``batch`` throws."""
        return -(-batch // self.copies)

    def _grouped(self, x: np.ndarray, batch: int) -> np.ndarray:
        """(B, ...) -> (rows, K, ...), padding with copies of row 0."""
        rows, K = self.rows(batch), self.copies
        if rows * K != batch:
            padded = np.empty((rows * K, *x.shape[1:]))
            padded[:batch] = x
            padded[batch:] = x[0]
            x = padded
        return x.reshape((rows, K, *x.shape[1:]))

    def pack_state(self, states: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Single-model states (B, 1 + nq + nv) -> packed (rows, nstate)."""
        batch, nq, nv, K = states.shape[0], self.nq, self.nv, self.copies
        g = self._grouped(states, batch)
        rows = g.shape[0]
        out = np.empty((rows, self.nstate)) if out is None else out
        # One time per packed model, its first throw's: all copies start together unless one
        # was reset by a blow-up (its row is run again one throw per model); never another
        # row's throw (a reset throw 0 would put every row off time).
        out[:, 0] = g[:, 0, 0]
        out[:, 1 : 1 + K * nq].reshape(rows, K, nq)[...] = g[:, :, 1 : 1 + nq]
        out[:, 1 + K * nq :].reshape(rows, K, nv)[...] = g[:, :, 1 + nq :]
        return out

    def pack_controls(self, ctrl: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Single-model controls (B, n, nu) -> packed (rows, n, ncontrol)."""
        batch, n = ctrl.shape[:2]
        K, nu = self.copies, self.nu
        g = self._grouped(ctrl, batch)  # (rows, K, n, nu)
        rows = g.shape[0]
        out = np.empty((rows, n, self.ncontrol)) if out is None else out
        out.reshape(rows, n, K, nu)[...] = g.transpose(0, 2, 1, 3)
        return out

    def _scratch_buf(self, key: tuple, shape: tuple[int, ...], dtype=np.float64) -> np.ndarray:
        """A reused work array (a fresh one costs page faults on every call; the engine's
        lock serialises the calls that share it)."""
        buf = self._scratch.get(key)
        if buf is None or buf.shape != shape:
            if len(self._scratch) > 8:
                self._scratch.clear()
            buf = self._scratch[key] = np.empty(shape, dtype=dtype)
        return buf

    def pack_references(self, q_des: np.ndarray, qd_des: np.ndarray, sub: int,
                        out: np.ndarray | None = None,
                        steps: slice | None = None) -> np.ndarray:
        """References (B, n, 2) held over ``sub`` physics steps each -> packed controls
        (rows, physics steps, ncontrol).

        ``steps``: only the physics steps ``steps`` of the ``n * sub`` (a segment of the
        rollout). The same numbers as :meth:`pack_controls` of the engine's single-model
        controls (padding repeats throw 0): the packed controls of each control step are
        gathered once, then copied to its physics steps (contiguous rows).
        """
        total = q_des.shape[1] * sub
        start, stop, _ = (steps or slice(None)).indices(total)
        batch = q_des.shape[0]
        K, nu, rows = self.copies, self.nu, self.rows(batch)
        if out is None:
            out = np.empty((rows, stop - start, self.ncontrol))
        if self.nu == 0:  # the balls: nothing to control
            return out
        first, last = start // sub, -(-stop // sub)  # the control steps the segment touches
        n = last - first
        c = self._scratch_buf(("c", rows, n), (rows, n, K, nu))
        full, extra = divmod(batch, K)
        for cols, ref in ((slice(0, 2), q_des), (slice(2, 4), qd_des)):
            ref = ref[:, first:last]
            c[:full, :, :, cols] = ref[: full * K].reshape(full, K, n, 2).transpose(0, 2, 1, 3)
            if full < rows:  # the padded row
                c[full, :, :extra, cols] = ref[full * K :].transpose(1, 0, 2)
                c[full, :, extra:, cols] = ref[0][:, None]
        per_step = c.reshape(rows, n, 1, K * nu)
        if start == first * sub and stop == last * sub:  # whole control steps
            out.reshape(rows, n, sub, K * nu)[...] = per_step
        else:  # a segment boundary inside a control step
            held = np.arange(start, stop) // sub - first
            out.reshape(rows, stop - start, K * nu)[...] = per_step[:, held, 0]
        return out

    def unpack(self, states: np.ndarray, sensors: np.ndarray, batch: int,
               out_states: np.ndarray | None = None, out_sensors: np.ndarray | None = None):
        """Packed outputs (rows, n, .) -> per-throw states (B, n, 1 + nq + nv) and sensors (B, n, .)."""
        rows, n = states.shape[:2]
        K, nq, nv, ns = self.copies, self.nq, self.nv, self.nsensor
        if out_states is None:
            out_states = np.empty((batch, n, 1 + nq + nv))
        if out_sensors is None:
            out_sensors = np.empty((batch, n, ns))
        q = states[:, :, 1 : 1 + K * nq].reshape(rows, n, K, nq).transpose(0, 2, 1, 3)
        v = states[:, :, 1 + K * nq :].reshape(rows, n, K, nv).transpose(0, 2, 1, 3)
        s = sensors.reshape(rows, n, K, ns).transpose(0, 2, 1, 3)
        full, last = divmod(batch, K)  # whole packed rows, then the throws of a padded one
        for dst, src in ((out_states[..., 1 : 1 + nq], q), (out_states[..., 1 + nq :], v),
                         (out_sensors, s), (out_states[..., :1], None)):
            if src is None:  # the time column: one per packed row
                src = np.broadcast_to(states[:, None, :, :1], (rows, K, n, 1))
            dst[: full * K].reshape(full, K, n, dst.shape[-1])[...] = src[:full]
            if last:
                dst[full * K :] = src[full, :last]
        return out_states, out_sensors

    # ------------------------------------------------------- per-throw read-outs
    def grouped_all(self, flags: np.ndarray, batch: int) -> np.ndarray:
        """Per packed row (rows,): whether ``flags`` (B,) hold for all its throws (its
        padding repeats throw 0)."""
        return np.asarray(self._grouped(np.asarray(flags, dtype=bool)[:, None], batch)[:, :, 0].all(axis=1))

    def peaks(self, states: np.ndarray, sensors: np.ndarray, batch: int,
              skip: np.ndarray | None = None):
        """Per throw: largest ``|state coordinate|`` (time included) and ``|sensor|`` over the steps,
        and the final time (B,); reduced over the steps first (contiguous), then per copy.
        Max and min are exact in any order and propagate NaN: the values of the unpacked
        rule (:func:`robolearn.throw.scoring.diverged`) bit for bit.

        ``skip`` (rows,) of bool: rows known to stay far inside the divergence bound
        (:func:`robolearn.throw.hold.calm_flights`) are not read; their peaks are 0 (the
        rule's flags are the same), their final time is read as always.
        """
        if skip is not None and skip.any():
            keep = np.flatnonzero(~skip)
            peak, upeak = np.zeros((2, states.shape[0] * self.copies))
            if keep.size:
                sub = self.peaks(states[keep], sensors[keep], len(keep) * self.copies)
                at = (keep[:, None] * self.copies + np.arange(self.copies)).ravel()
                peak[at], upeak[at] = sub[0], sub[1]
            final = np.repeat(states[:, -1, 0], self.copies)
            return peak[:batch], upeak[:batch], final[:batch]
        rows = states.shape[0]
        K, nq, nv = self.copies, self.nq, self.nv
        col = np.maximum(states.max(axis=1), -states.min(axis=1))  # (rows, nstate)
        peak = np.maximum(col[:, 1 : 1 + K * nq].reshape(rows, K, nq).max(axis=2),
                          col[:, 1 + K * nq :].reshape(rows, K, nv).max(axis=2))
        peak = np.maximum(peak, col[:, :1])
        if self.nsensor:
            ucol = np.maximum(sensors.max(axis=1), -sensors.min(axis=1))
            upeak = ucol.reshape(rows, K, self.nsensor).max(axis=2).ravel()[:batch]
        else:
            upeak = np.zeros(batch)
        final = np.repeat(states[:, -1, 0], K)
        return peak.ravel()[:batch], upeak, final[:batch]

    def torque_sq(self, sensors: list[np.ndarray], torque: np.ndarray, batch: int) -> np.ndarray:
        """Sum over the steps of ``||u||^2`` per throw (B,) from the packed sensors (rows, n, .)
        of consecutive segments; ``torque``: the per-copy sensor columns. Summed over one
        contiguous row per throw, all segments joined, like the unpacked one-segment path
        (the same bits whatever the segmentation)."""
        rows, K = sensors[0].shape[0], self.copies
        n = sum(se.shape[1] for se in sensors)
        torque = np.asarray(torque)
        pairs = len(torque) == 2 and self.nsensor == 2 and tuple(torque) == (0, 1)
        if pairs:  # the two torques of a step move as one 16-byte item (the same bytes)
            u = self._scratch_buf(("u", rows, n), (rows, K, n), np.complex128)
        else:
            u = self._scratch_buf(("u", rows, n, len(torque)), (rows, K, n, len(torque)))
        at = 0
        for se in sensors:
            m = se.shape[1]
            if pairs:
                u[:, :, at : at + m] = se.view(np.complex128).transpose(0, 2, 1)
            else:
                u[:, :, at : at + m] = se.reshape(rows, m, K, self.nsensor)[..., torque].transpose(
                    0, 2, 1, 3)
            at += m
        flat = u.view(np.float64).reshape(rows * K, -1)[:batch]
        with np.errstate(over="ignore", invalid="ignore"):
            np.multiply(flat, flat, out=flat)  # in place: u is scratch
            return flat.sum(axis=1)

    def last_states(self, states: np.ndarray, batch: int) -> np.ndarray:
        """Per-throw states (B, 1 + nq + nv) after the last step of packed ``states``."""
        rows, K, nq = states.shape[0], self.copies, self.nq
        last = states[:, -1]
        out = np.empty((rows, K, 1 + nq + self.nv))
        out[:, :, 0] = last[:, None, 0]
        out[:, :, 1 : 1 + nq] = last[:, 1 : 1 + K * nq].reshape(rows, K, nq)
        out[:, :, 1 + nq :] = last[:, 1 + K * nq :].reshape(rows, K, self.nv)
        return out.reshape(rows * K, -1)[:batch]

    def last_q(self, states: np.ndarray, cols: np.ndarray, batch: int) -> np.ndarray:
        """Per throw (B, len(cols)): the per-copy ``qpos`` entries ``cols`` after the last step."""
        rows = states.shape[0]
        q = states[:, -1, 1 : 1 + self.copies * self.nq].reshape(rows, self.copies, self.nq)
        return q[:, :, cols].reshape(rows * self.copies, -1)[:batch].copy()
