"""Batched, headless simulation of the ball throw: :class:`ThrowEnv`.

``ThrowEnv(profile)`` maps DMP parameter vectors ``theta`` (10 numbers: five
basis weights per joint, joint 1 first) to rewards. A batch is simulated in
one go: the DMP's desired trajectories come from one matrix product
(:func:`robolearn.dmp.trajectories`), they become the open-loop controls of
the position and velocity actuators (the PD law runs inside MuJoCo), and
:func:`mujoco.rollout` integrates all episodes in native code on a persistent
thread pool with one ``MjData`` per thread. There is no Python loop over time
steps.

``course`` profile: the ball sits on the end effector up to the release. The
rollout runs in two native segments, up to the release and after it; in
between the ball body receives the end effector's position and velocity
(plus the explicit-Euler offset documented in ``models/pend2d_course.xml``).
``physical`` profile: one rollout; the weld equality holding the ball is
switched off at the release time through ``eq_active`` in the controls.

Divergence (a non-finite or exploding state, or MuJoCo resetting the
simulation after a bad acceleration, which shows as the time jumping back)
sets ``diverged`` and replaces the reward by
:data:`~robolearn.throw.profiles.DIVERGENCE_PENALTY`; rewards are never NaN.
"""

from __future__ import annotations

import os
import threading
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from robolearn import dmp
from robolearn.assets import model_path
from robolearn.errors import ParameterError
from robolearn.mjwarn import captured_warnings
from robolearn.throw.packed import PackedModel
from robolearn.throw.profiles import (
    DIVERGENCE_BOUND,
    DIVERGENCE_PENALTY,
    ThrowProfile,
    get_profile,
)

__all__ = [
    "ThrowBatch",
    "ThrowEnv",
    "ThrowRollout",
    "build_model",
    "configure_model",
    "forward_kinematics",
    "jacobian",
]

_FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
_CTRL = mujoco.mjtState.mjSTATE_CTRL.value
_EQ_ACTIVE = mujoco.mjtState.mjSTATE_EQ_ACTIVE.value

# Below this batch size the calling thread runs the rollouts itself: handing
# a few 100-step episodes to a pool costs more than it saves.
_SERIAL_BELOW = 8
# The same for packed course throws (measured: up to ~60 throws a pool does not pay).
_COURSE_SERIAL_BELOW = 64

# Rollout chunks per thread: fewer than mujoco's default of ~10 (less hand-over
# between threads) but enough that a preempted thread does not stall a call.
_CHUNK_DIV = 4
#: Most course-profile throws simulated per packed MuJoCo model (one mj_step advances
#: them all); a batch is spread over as many packed rows as there are threads.
MAX_PACKED_COPIES = 25


def forward_kinematics(q: np.ndarray) -> np.ndarray:
    """End-effector position ``(x, z)`` of the unit-length 2-link arm, ``q`` of shape (..., 2).

    ``p(q) = (sin q1 + sin(q1 + q2), cos q1 + cos(q1 + q2))`` (the course's convention).
    """
    q = np.asarray(q, dtype=float)
    q12 = q[..., 0] + q[..., 1]
    return np.stack(
        [np.sin(q[..., 0]) + np.sin(q12), np.cos(q[..., 0]) + np.cos(q12)], axis=-1
    )


def jacobian(q: np.ndarray) -> np.ndarray:
    """Jacobian ``dp/dq`` of :func:`forward_kinematics`, shape (..., 2, 2)."""
    q = np.asarray(q, dtype=float)
    q12 = q[..., 0] + q[..., 1]
    c1, c12, s1, s12 = np.cos(q[..., 0]), np.cos(q12), np.sin(q[..., 0]), np.sin(q12)
    return np.stack([np.stack([c1 + c12, c12], -1), np.stack([-s1 - s12, -s12], -1)], -2)


def release_ball(state, arm_q, arm_v, ball_q, ball_v, gravity_step: float) -> np.ndarray:
    """The course's hand-over: batch states (B, nstate) with the ball put on the end effector.

    The ball takes the end effector's position and velocity. MuJoCo's semi-implicit
    Euler flight then equals the course's explicit-Euler flight when the ball's
    velocity runs one gravity increment ``gravity_step = g dt`` ahead (see the MJCF),
    so that increment is added to the vertical velocity. Returns a new array.
    """
    mid = np.array(state, dtype=float, copy=True)
    q, qd = mid[:, arm_q], mid[:, arm_v]
    mid[:, ball_q] = forward_kinematics(q)
    bd = _ee_velocity(q, qd)
    bd[:, 1] += gravity_step
    mid[:, ball_v] = bd
    return mid


def _ee_velocity(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """``J(q) qd`` for batches of shape (..., 2) without forming J."""
    q12 = q[..., 0] + q[..., 1]
    c12, s12 = np.cos(q12), np.sin(q12)
    w12 = qd[..., 0] + qd[..., 1]
    vx = np.cos(q[..., 0]) * qd[..., 0] + c12 * w12
    vz = -np.sin(q[..., 0]) * qd[..., 0] - s12 * w12
    return np.stack([vx, vz], axis=-1)


@dataclass(frozen=True)
class ThrowBatch:
    """Outcome of a batch of throws (each array has length B on its first axis).

    Attributes
    ----------
    rewards : ndarray (B,)
        ``-torque_cost - distance_cost``, or the divergence penalty.
    torque_cost : ndarray (B,)
        ``torque_weight * sum_i ||u_i||^2``.
    distance_cost : ndarray (B,)
        ``distance_weight * ||target - ball_final||^2``.
    ball_final : ndarray (B, 2)
        Ball position (x, z) at the last step (m).
    diverged : ndarray (B,) of bool
        The physics blew up; ``rewards`` holds the penalty there.
    """

    rewards: np.ndarray
    torque_cost: np.ndarray
    distance_cost: np.ndarray
    ball_final: np.ndarray
    diverged: np.ndarray


@dataclass(frozen=True)
class ThrowRollout:
    """One throw in full, sampled at the 100 control points (0, 0.01, ..., 0.99 s).

    Attributes
    ----------
    time : ndarray (100,)
    q, qd : ndarray (100, 2)
        Joint angles (rad) and velocities (rad/s).
    q_des, qd_des : ndarray (100, 2)
        DMP's desired angles and velocities.
    u : ndarray (99, 2)
        Joint torques applied on each control step (N m; for the physical
        profile, the mean over its physics steps).
    ball_pos, ball_vel : ndarray (100, 2)
        Ball position (x, z) and velocity.
    ee_pos : ndarray (100, 2)
        End-effector position.
    release_index : int
        First index at which the ball flies free.
    reward, torque_cost, distance_cost : float
    ball_final : ndarray (2,)
    diverged : bool
    target : ndarray (2,)
    profile : str
    """

    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    u: np.ndarray
    ball_pos: np.ndarray
    ball_vel: np.ndarray
    ee_pos: np.ndarray
    release_index: int
    reward: float
    torque_cost: float
    distance_cost: float
    ball_final: np.ndarray
    diverged: bool
    target: np.ndarray
    profile: str

    def summary(self) -> dict:
        """The scalar outcome as a JSON-friendly dict (the CLI's ``--json`` keys)."""
        return {
            "profile": self.profile,
            "reward": float(self.reward),
            "ball_final": [float(v) for v in self.ball_final],
            "torque_cost": float(self.torque_cost),
            "distance_cost": float(self.distance_cost),
            "diverged": bool(self.diverged),
        }


def build_model(profile: ThrowProfile) -> mujoco.MjModel:
    """Load the profile's MJCF and write the profile's constants into it.

    The gains, gravity and control period in the XML already equal the
    defaults; setting them from the profile keeps one source of truth and
    allows overrides (``get_profile("physical", torque_limit=50)``).
    """
    model = mujoco.MjModel.from_xml_path(str(model_path(profile.model_file)))
    configure_model(model, profile)
    return model


def configure_model(model: mujoco.MjModel, profile: ThrowProfile) -> None:
    """Write the profile's gains, gravity, timestep, target and options into ``model``."""
    for name in ("p1", "p2"):
        a = model.actuator(name).id
        model.actuator_gainprm[a, 0] = profile.kp
        model.actuator_biasprm[a, 1] = -profile.kp
    for name in ("v1", "v2"):
        a = model.actuator(name).id
        model.actuator_gainprm[a, 0] = profile.kd
        model.actuator_biasprm[a, 2] = -profile.kd
    model.opt.gravity[:] = (0.0, 0.0, -profile.gravity)
    model.opt.timestep = profile.control_dt / profile.n_substeps
    site = model.site("target").id
    model.site_pos[site] = (profile.target[0], 0.0, profile.target[1])
    if profile.torque_limit is not None:
        for name in ("j1", "j2"):
            j = model.joint(name).id
            model.jnt_actfrclimited[j] = 1
            model.jnt_actfrcrange[j] = (-profile.torque_limit, profile.torque_limit)
    if "ground" in {model.geom(i).name for i in range(model.ngeom)}:
        g = model.geom("ground").id
        if profile.ground:
            model.geom_conaffinity[g] = 1
            # The broad phase filters on per-body unions compiled from the geoms.
            body = model.geom_bodyid[g]
            model.body_conaffinity[body] |= 1
        else:  # no contact: do not draw a floor the ball would pass through
            model.geom_rgba[g, 3] = 0.0


class ThrowEnv:
    """The ball-throwing task, batched through :func:`mujoco.rollout`.

    Parameters
    ----------
    profile : str or ThrowProfile
        ``"course"`` (default; exactly the course's simulation) or ``"physical"``.
    nthread : int or None
        Threads of the persistent rollout pool; None uses ``os.cpu_count()``
        (at most 8). Batches smaller than 8 (course profile: 64) run on the calling
        thread.
    **overrides
        Fields of :class:`~robolearn.throw.profiles.ThrowProfile` to change,
        e.g. ``torque_limit=50.0`` or ``ground=True`` for ``physical``.

    Examples
    --------
    >>> env = ThrowEnv("course")
    >>> round(env.reward(np.zeros(10)), 2)
    -210403.84
    """

    def __init__(
        self, profile: str | ThrowProfile = "course", *, nthread: int | None = None, **overrides
    ) -> None:
        self.profile = get_profile(profile, **overrides)
        if nthread is None:
            nthread = min(os.cpu_count() or 1, 8)
        if not isinstance(nthread, int | np.integer) or nthread < 0:
            raise ParameterError("nthread", f"must be a non-negative integer, got {nthread!r}")
        self.nthread = int(nthread)
        self.model = build_model(self.profile)
        m = self.model
        self._nq, self._nv = m.nq, m.nv
        self._nstate = mujoco.mj_stateSize(m, _FULLPHYSICS)
        self._qpos = slice(1, 1 + m.nq)
        self._qvel = slice(1 + m.nq, 1 + m.nq + m.nv)
        arm = [m.joint(n) for n in ("j1", "j2")]
        self._arm_q = np.array([1 + j.qposadr[0] for j in arm])
        self._arm_v = np.array([1 + m.nq + j.dofadr[0] for j in arm])
        if self.profile.exact_course:
            bx, bz = m.joint("bx"), m.joint("bz")
            self._ball_q = np.array([1 + bx.qposadr[0], 1 + bz.qposadr[0]])
            self._ball_v = np.array([1 + m.nq + bx.dofadr[0], 1 + m.nq + bz.dofadr[0]])
            self._control_spec = _CTRL
        else:
            adr, dadr = m.joint("ball").qposadr[0], m.joint("ball").dofadr[0]
            self._ball_q = np.array([1 + adr, 1 + adr + 2])
            self._ball_v = np.array([1 + m.nq + dadr, 1 + m.nq + dadr + 2])
            self._control_spec = _CTRL | _EQ_ACTIVE
        self._ncontrol = mujoco.mj_stateSize(m, self._control_spec)
        self._sens_u = np.array([m.sensor_adr[m.sensor(n).id] for n in ("u1", "u2")])
        self._initial = self._initial_state()
        self._lock = threading.Lock()
        self._pool: mj_rollout.Rollout | None = None
        self._serial: mj_rollout.Rollout | None = None
        self._datas: dict[tuple[int, bool], list[mujoco.MjData]] = {}
        self._models: dict[tuple[int, int], list[mujoco.MjModel]] = {}
        self._bufs: dict[str, np.ndarray] = {}
        self._eq_schedule = self._eq_active_schedule()
        # The course profile runs PACKED_COPIES throws per packed model (see packed.py).
        self._packs: dict[int, PackedModel] = {}  # course profile: copies -> packed model
        self._serial_below = (_COURSE_SERIAL_BELOW if self.profile.exact_course
                              else _SERIAL_BELOW)

    # ------------------------------------------------------------------ set-up
    def _initial_state(self) -> np.ndarray:
        """Full-physics state at t = 0: arm at the DMP start, ball on the end effector."""
        m = self.model
        d = mujoco.MjData(m)
        d.qpos[self._arm_q - 1] = self.profile.dmp.start
        d.qvel[:] = 0.0
        if self.profile.exact_course:
            d.qpos[self._ball_q - 1] = forward_kinematics(np.array(self.profile.dmp.start))
        else:
            mujoco.mj_kinematics(m, d)
            adr = m.joint("ball").qposadr[0]
            link2 = m.body("link2").id
            # Place the ball where the weld (relative pose taken at qpos0) wants it.
            d.qpos[adr : adr + 3] = d.site("ee").xpos
            d.qpos[adr + 3 : adr + 7] = d.xquat[link2]
        state = np.empty(self._nstate)
        mujoco.mj_getState(m, d, state, _FULLPHYSICS)
        return state

    def _eq_active_schedule(self) -> np.ndarray | None:
        if self.profile.exact_course:
            return None
        n = self.profile.n_control_steps * self.profile.n_substeps
        t = np.arange(n) * self.model.opt.timestep
        return (t < self.profile.release_time - 1e-9).astype(float)

    def _pack(self, copies: int) -> PackedModel:
        pack = self._packs.get(copies)
        if pack is None:
            pack = self._packs[copies] = PackedModel(self.profile, self.model, copies)
        return pack

    def _copies(self, batch: int) -> int:
        """Throws per packed model for a batch: one packed row per thread, at most 25 each."""
        if batch < self._serial_below or self.nthread <= 1:
            return min(batch, MAX_PACKED_COPIES)
        return max(1, min(MAX_PACKED_COPIES, -(-batch // self.nthread)))

    def _runner(
        self, batch: int, model: mujoco.MjModel | None = None
    ) -> tuple[mj_rollout.Rollout, list[mujoco.MjData]]:
        """The serial or pooled rollout runner for ``batch`` throws, with MjData of ``model``."""
        model = self.model if model is None else model
        serial = batch < self._serial_below or self.nthread <= 1
        if serial and self._serial is None:
            self._serial = mj_rollout.Rollout(nthread=0)
        if not serial and self._pool is None:
            self._pool = mj_rollout.Rollout(nthread=self.nthread)
        key = (id(model), serial)
        datas = self._datas.get(key)
        if datas is None:
            datas = [mujoco.MjData(model) for _ in range(1 if serial else self.nthread)]
            self._datas[key] = datas
        return (self._serial if serial else self._pool), datas

    def _model_list(self, batch: int, model: mujoco.MjModel | None = None) -> list[mujoco.MjModel]:
        model = self.model if model is None else model
        key = (id(model), batch)
        lst = self._models.get(key)
        if lst is None:
            lst = [model] * batch
            if len(self._models) > 16:
                self._models.clear()
            self._models[key] = lst
        return lst

    def close(self) -> None:
        """Shut the thread pool down (also done when the object is collected)."""
        for r in (self._pool, self._serial):
            if r is not None:
                r.close()
        self._pool = self._serial = None

    def __enter__(self) -> ThrowEnv:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass

    def __repr__(self) -> str:
        return f"ThrowEnv(profile={self.profile.name!r}, nthread={self.nthread})"

    # ------------------------------------------------------------- validation
    def _thetas(self, thetas, name: str = "thetas") -> np.ndarray:
        n = self.profile.n_params
        arr = np.asarray(thetas, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != n or arr.shape[0] == 0:
            raise ParameterError(name, f"expected shape (B, {n}) with B >= 1, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr))[0]
            raise ParameterError(name, f"contains NaN or inf (first at index {tuple(bad)})")
        return arr

    def _theta(self, theta) -> np.ndarray:
        n = self.profile.n_params
        arr = np.asarray(theta, dtype=float)
        if arr.shape != (n,):
            raise ParameterError("theta", f"expected {n} numbers, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ParameterError("theta", "contains NaN or inf")
        return arr[None]

    # -------------------------------------------------------------- simulation
    def _controls(self, traj: dmp.DMPTrajectories, batch: int) -> np.ndarray:
        """Open-loop controls (B, nstep, ncontrol): desired angle, desired velocity (, eq)."""
        p = self.profile
        n = p.n_control_steps
        ctrl = np.empty((batch, n, 4))
        ctrl[:, :, 0:2] = traj.q[:, :n]
        ctrl[:, :, 2:4] = traj.qd[:, :n]
        if p.n_substeps > 1:
            ctrl = np.repeat(ctrl, p.n_substeps, axis=1)
        if self._eq_schedule is not None:
            full = np.empty((batch, ctrl.shape[1], self._ncontrol))
            full[:, :, :4] = ctrl
            full[:, :, 4] = self._eq_schedule
            ctrl = full
        return ctrl

    def _buf(self, key: str, shape: tuple[int, ...]) -> np.ndarray:
        """A reusable output buffer (fresh arrays cost page faults on every call)."""
        arr = self._bufs.get(key)
        if arr is None or arr.shape != shape:
            if len(self._bufs) > 32:
                self._bufs.clear()
            arr = np.empty(shape)
            self._bufs[key] = arr
        return arr

    def _simulate(self, thetas: np.ndarray):
        """:meth:`_simulate_quietly` with MuJoCo's instability warnings collected, not printed.

        Diverging episodes are flagged by :meth:`_diverged`; MuJoCo's own stderr
        messages (and its ``MUJOCO_LOG.TXT``) would only repeat that.
        """
        with captured_warnings():
            return self._simulate_quietly(thetas)

    def _simulate_quietly(self, thetas: np.ndarray):
        """Run the batch; return ``(traj, segments, diverged)``, segments = [(states, sensordata), ...].

        ``diverged`` is the per-throw flag when the course path already computed it
        (else None, and :meth:`_score` computes it).

        Concatenated over the segments, ``states[:, k]`` is the state after physics
        step ``k`` and ``sensordata[:, k]`` the sensors evaluated during step ``k`` (at
        the state before it). The arrays are reused buffers: call with ``self._lock``
        held and copy what must outlive the call.
        """
        p = self.profile
        batch = thetas.shape[0]
        traj = dmp.trajectories(thetas, p.dmp, validate=False)
        ctrl = self._controls(traj, batch)
        init = self._buf(f"init{batch}", (batch, self._nstate))
        init[:] = self._initial
        if not p.exact_course:
            models = self._model_list(batch)
            nsens = self.model.nsensordata
            chunk = max(1, -(-batch // max(_CHUNK_DIV * self.nthread, 1)))
            runner, datas = self._runner(batch)
            nstep = ctrl.shape[1]
            states = self._buf(f"s{batch}", (batch, nstep, self._nstate))
            sens = self._buf(f"e{batch}", (batch, nstep, nsens))
            runner.rollout(
                models, datas, init, ctrl, control_spec=self._control_spec,
                skip_checks=True, nstep=nstep, state=states, sensordata=sens, chunk_size=chunk,
            )
            return traj, [(states, sens)], None
        # Course: several throws per packed model. MuJoCo resets a whole model when one
        # of its copies blows up, so rows holding a diverged throw are run again one throw
        # per model: only the diverged throws themselves stay diverged.
        pack = self._pack(self._copies(batch))
        segments = self._course(init, ctrl, pack)
        bad = self._diverged(segments)
        if bad.any() and pack.copies > 1:
            copies = pack.copies
            rows = np.unique(np.flatnonzero(bad) // copies)
            redo = (rows[:, None] * copies + np.arange(copies)).ravel()
            redo = redo[redo < batch]
            again = self._course(init[redo], ctrl[redo], self._pack(1))
            for (st, se), (st1, se1) in zip(segments, again, strict=True):
                st[redo], se[redo] = st1, se1
            bad[redo] = self._diverged(again)
        return traj, segments, bad

    def _packed_segment(self, init: np.ndarray, ctrl: np.ndarray, packed: PackedModel):
        """Roll course throws from ``init`` (B, nstate) under ``ctrl`` (B, n, 4), packed."""
        batch, nstep = ctrl.shape[:2]
        rows = packed.rows(batch)
        states = self._buf(f"ps{packed.copies}_{rows}_{nstep}", (rows, nstep, packed.nstate))
        sens = self._buf(f"pe{packed.copies}_{rows}_{nstep}",
                         (rows, nstep, packed.model.nsensordata))
        runner, datas = self._runner(batch, packed.model)
        chunk = max(1, -(-rows // max(_CHUNK_DIV * self.nthread, 1)))
        runner.rollout(
            self._model_list(rows, packed.model), datas, packed.pack_state(init),
            packed.pack_controls(ctrl), control_spec=_CTRL, skip_checks=True, nstep=nstep,
            state=states, sensordata=sens, chunk_size=chunk,
        )
        return packed.unpack(states, sens, batch)

    def _course(self, init: np.ndarray, ctrl: np.ndarray, packed: PackedModel):
        """Course throws: hold segment (steps 0..r), hand-over, flight segment."""
        p = self.profile
        n1 = p.release_step + 1
        s1, e1 = self._packed_segment(init, ctrl[:, :n1], packed)
        mid = release_ball(s1[:, -1], self._arm_q, self._arm_v, self._ball_q, self._ball_v,
                           p.gravity * self.model.opt.timestep)
        if n1 == p.n_control_steps:
            return [(s1, e1)]
        return [(s1, e1), self._packed_segment(mid, ctrl[:, n1:], packed)]

    def _diverged(self, segments) -> np.ndarray:
        h = self.model.opt.timestep
        expected = sum(s.shape[1] for s, _ in segments) * h
        final_time = segments[-1][0][:, -1, 0]
        bad = ~(np.abs(final_time - expected) <= 1e-6 * max(expected, 1.0))
        with np.errstate(invalid="ignore", over="ignore"):
            for states, sens in segments:
                # |time| <= the episode length, far below the bound: include it, so the
                # reduction runs over contiguous rows
                peak = np.abs(states.reshape(states.shape[0], -1)).max(axis=1)
                bad |= ~(peak < DIVERGENCE_BOUND)
                bad |= ~np.isfinite(sens.reshape(sens.shape[0], -1).sum(axis=1))
        return bad

    def _score(self, segments, diverged: np.ndarray | None = None) -> ThrowBatch:
        p = self.profile
        with np.errstate(over="ignore", invalid="ignore"):
            usq = 0.0
            for _, sens in segments:
                u = sens[:, :, self._sens_u]
                usq = usq + np.einsum("bkj,bkj->b", u, u)
            torque_cost = p.torque_weight * usq / p.n_substeps
            ball = segments[-1][0][:, -1, self._ball_q]
            diff = np.asarray(p.target) - ball
            distance_cost = p.distance_weight * np.einsum("bj,bj->b", diff, diff)
            rewards = -torque_cost - distance_cost
        if diverged is None:
            diverged = self._diverged(segments)
        diverged = diverged | ~np.isfinite(rewards)
        if diverged.any():
            rewards = np.where(diverged, DIVERGENCE_PENALTY, rewards)
        return ThrowBatch(rewards, torque_cost, distance_cost, ball, diverged)

    # ---------------------------------------------------------------- public API
    def evaluate(self, thetas) -> ThrowBatch:
        """Simulate a batch of throws and return rewards, costs, final ball and flags.

        Parameters
        ----------
        thetas : array_like, shape (B, 10)
            DMP weights, one row per episode (``[:, 0:5]`` joint 1, ``[:, 5:10]`` joint 2).

        Raises
        ------
        ParameterError
            Wrong shape, or a NaN/inf entry.
        """
        thetas = self._thetas(thetas)
        with self._lock:
            _, segments, diverged = self._simulate(thetas)
            return self._score(segments, diverged)

    def rewards(self, thetas) -> np.ndarray:
        """Rewards of a batch of throws, shape (B,) (see :meth:`evaluate`)."""
        return self.evaluate(thetas).rewards

    def reward(self, theta) -> float:
        """Reward of one throw, ``theta`` of shape (10,)."""
        return float(self.evaluate(self._theta(theta)).rewards[0])

    def getReward(self, theta) -> float:  # the course's name
        """Alias of :meth:`reward` so the course's scripts run unchanged."""
        return self.reward(theta)

    def rollout(self, theta) -> ThrowRollout:
        """Simulate one throw and return its whole trajectory (see :class:`ThrowRollout`)."""
        theta = self._theta(theta)
        p = self.profile
        with self._lock:
            traj, segments, diverged = self._simulate(theta)
            score = self._score(segments, diverged)
            states = np.concatenate([st for st, _ in segments], axis=1)
            sens = np.concatenate([se for _, se in segments], axis=1)
        k = p.n_substeps
        n = p.dmp.n_steps
        # Control-point samples: the initial state, then every k-th physics state.
        pts = np.concatenate([self._initial[None], states[0, k - 1 :: k]], axis=0)[:n]
        q, qd = pts[:, self._arm_q], pts[:, self._arm_v]
        u = sens[0][:, self._sens_u].reshape(p.n_control_steps, k, 2).mean(axis=1)
        ee = forward_kinematics(q)
        ball, ball_vel = pts[:, self._ball_q].copy(), pts[:, self._ball_v].copy()
        if p.exact_course:
            r = p.release_step + 1  # b_i = p(q_i) for i <= r, flight afterwards
            ball[: r + 1] = ee[: r + 1]
            ball_vel[: r + 1] = _ee_velocity(q[: r + 1], qd[: r + 1])
            ball_vel[r + 1 :, 1] -= p.gravity * self.model.opt.timestep
            release = r
        else:
            release = int(np.ceil(p.release_time / p.control_dt - 1e-9))
        return ThrowRollout(
            time=p.dmp.time.copy(),
            q=q,
            qd=qd,
            q_des=traj.q[0].copy(),
            qd_des=traj.qd[0].copy(),
            u=u,
            ball_pos=ball,
            ball_vel=ball_vel,
            ee_pos=ee,
            release_index=release,
            reward=float(score.rewards[0]),
            torque_cost=float(score.torque_cost[0]),
            distance_cost=float(score.distance_cost[0]),
            ball_final=score.ball_final[0].copy(),
            diverged=bool(score.diverged[0]),
            target=np.asarray(p.target, dtype=float),
            profile=p.name,
        )
