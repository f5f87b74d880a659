"""The rollout engine every batched throw runs on (private; users: ThrowEnv, StepBasedThrow).

:class:`RolloutEngine` turns desired joint trajectories (one row per episode, one entry per
control step) into open-loop controls for MuJoCo's native PD actuators and integrates
the batch with :func:`mujoco.rollout` on a persistent thread pool (no Python loop over
steps or episodes). It owns the runners, the per-thread ``MjData``, reusable buffers and
the packed models.

``course`` profile: several throws per packed MjModel (:mod:`robolearn.throw.packed`),
rolled in two native segments, up to the release and after it; in between the ball
receives the end effector's position and velocity (:func:`~robolearn.throw.kinematics.
release_ball`). MuJoCo resets a whole model when one of its copies blows up, so packed
rows holding a diverged throw are run again one throw per model.
``physical`` profile: several throws per packed MjModel too
(:class:`~robolearn.throw.packed.PackedPhysical`: one weld, constraint island and ball per
copy, no contact between copies), rolled in two native segments: up to the release
with the welds on, after it on the same throws compiled without welds (an inactive weld
still costs checks every step; the state layout is the same, so the flight starts from
the held segment's last state as it is). A copy's numbers are those of a
single-throw model bit for bit; rows holding a diverged throw are run again one throw
per model, as for the course.
"""

from __future__ import annotations

import os
import threading
from typing import Self

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from robolearn.errors import ParameterError
from robolearn.mjwarn import captured_warnings
from robolearn.throw import scoring
from robolearn.throw.kinematics import release_ball
from robolearn.throw.model import ThrowLayout, build_model, eq_schedule, initial_state
from robolearn.throw.packed import PackedModel, PackedPhysical
from robolearn.throw.profiles import ThrowProfile

_CTRL = mujoco.mjtState.mjSTATE_CTRL.value

# Below this batch size the calling thread runs the rollouts itself: handing
# a few 100-step episodes to a pool costs more than it saves.
SERIAL_BELOW = 8
# The same for packed course throws (measured: up to ~60 throws a pool does not pay).
COURSE_SERIAL_BELOW = 64
# Rollout chunks per thread: fewer than mujoco's default of ~10 (less hand-over
# between threads) but enough that a preempted thread does not stall a call.
CHUNK_DIV = 4
#: Most course-profile throws simulated per packed MuJoCo model (one mj_step advances
#: them all; measured: the cost per throw-step falls up to ~100-150 copies); a batch is
#: spread over as many packed rows as there are threads.
MAX_PACKED_COPIES = 128
#: The same for physical throws (measured per throw-step against one throw per model:
#: 0.53-0.55x while the welds hold, 0.40-0.45x in flight, flat from 16 to 64 copies).
MAX_PHYSICAL_COPIES = 32
# Course copies are rounded up to a multiple of this, so that few packed models get
# compiled; physical ones are not (a physical throw costs ~20x a course one, padding is
# dear, and a packed model compiles in ~2 ms per copy).
_COPIES_STEP = 8


def check_nthread(nthread: int | None) -> int:
    """Validate a thread count (None: ``os.cpu_count()``, at most 8)."""
    if nthread is None:
        nthread = min(os.cpu_count() or 1, 8)
    if not isinstance(nthread, int | np.integer) or isinstance(nthread, bool) or nthread < 0:
        raise ParameterError("nthread", f"must be a non-negative integer, got {nthread!r}")
    return int(nthread)


def _diverged(outs, packs, batch: int, expected: float) -> np.ndarray:
    """:func:`robolearn.throw.scoring.diverged` of consecutive packed segments (B,)."""
    peak = upeak = 0.0
    for (st, se), pk in zip(outs, packs, strict=True):
        sp, up, final = pk.peaks(st, se, batch)
        peak, upeak = np.maximum(peak, sp), np.maximum(upeak, up)
    return scoring.diverged_from_peaks(final, peak, upeak, expected)


class Simulation:
    """A simulated batch of B throws.

    Attributes
    ----------
    torque_sq : ndarray (B,)
        Sum over all physics steps of ``||u||^2``.
    ball : ndarray (B, 2)
        Ball position after the last step.
    diverged : ndarray (B,) of bool
        :func:`robolearn.throw.scoring.diverged`.

    :meth:`segments` gives the full states and sensors (built on demand: the course's
    packed outputs are unpacked only when asked for).
    """

    def __init__(self, torque_sq, ball, diverged, segments) -> None:
        self.torque_sq = torque_sq
        self.ball = ball
        self.diverged = diverged
        self._segments = segments

    def segments(self) -> list:
        """[(states (B, n, nstate), sensordata (B, n, nsensor)), ...] of consecutive segments.

        Call it under the engine's lock, before the next simulation (it may read the
        engine's reused buffers). Concatenated, ``states[:, k]`` is the state after physics step ``k`` and
        ``sensordata[:, k]`` the sensors evaluated during step ``k``.
        """
        if callable(self._segments):
            self._segments = self._segments()
        return self._segments

    def concatenated(self) -> tuple[np.ndarray, np.ndarray]:
        """States and sensors of all segments joined on the step axis (copies)."""
        segs = self.segments()
        if len(segs) == 1:
            s, e = segs[0]
            return s.copy(), e.copy()
        return (np.concatenate([s for s, _ in segs], axis=1),
                np.concatenate([e for _, e in segs], axis=1))


class EngineUser:
    """Base of the objects that run on a :class:`RolloutEngine` held as ``self._engine``.

    :meth:`close` shuts its pool down; the object is a context manager and closes when
    collected.
    """

    _engine: RolloutEngine

    def close(self) -> None:
        """Shut the rollout pool down (also done when the object is collected)."""
        self._engine.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass


class RolloutEngine:
    """Batched open-loop throws of one profile (see the module docstring).

    Parameters
    ----------
    profile : ThrowProfile
    nthread : int
        Threads of the rollout pool (0: the calling thread only).
    """

    def __init__(self, profile: ThrowProfile, nthread: int) -> None:
        self.profile = profile
        self.nthread = check_nthread(nthread)
        self.model = build_model(profile)
        self.layout = ThrowLayout.of(self.model)
        self.initial = initial_state(self.model, profile, self.layout)
        self.initial.setflags(write=False)
        self.eq = eq_schedule(profile, self.model)
        self.n_phys = profile.n_control_steps * profile.n_substeps
        self.lock = threading.Lock()
        self._serial_below = COURSE_SERIAL_BELOW if profile.exact_course else SERIAL_BELOW
        self._pool: mj_rollout.Rollout | None = None
        self._serial: mj_rollout.Rollout | None = None
        self._datas: dict[tuple[int, bool], list[mujoco.MjData]] = {}
        self._models: dict[tuple[int, int], list[mujoco.MjModel]] = {}
        self._bufs: dict[str, np.ndarray] = {}
        self._packs: dict[tuple[int, bool, bool], PackedModel | PackedPhysical] = {}
        # Physical: the steps before the release (the schedule is on, then off).
        self._held_steps = None if self.eq is None else int(np.count_nonzero(self.eq))
        self._max_copies = MAX_PACKED_COPIES if profile.exact_course else MAX_PHYSICAL_COPIES
        self._copies_step = _COPIES_STEP if profile.exact_course else 1

    # ------------------------------------------------------------------ resources
    def close(self) -> None:
        """Shut the thread pools down."""
        for r in (self._pool, self._serial):
            if r is not None:
                r.close()
        self._pool = self._serial = None

    def pack(self, copies: int, ball: bool = True, weld: bool = True) -> PackedModel | PackedPhysical:
        """The packed model with ``copies`` throws (cached); course ``ball=False``: arms only;
        physical ``weld=False``: without the welds (the flight)."""
        key = (copies, ball, weld)
        pack = self._packs.get(key)
        if pack is None:
            if self.profile.exact_course:
                pack = PackedModel(self.profile, self.model, copies, ball=ball)
            else:
                pack = PackedPhysical(self.profile, copies, weld=weld)
            self._packs[key] = pack
        return pack

    def copies(self, batch: int) -> int:
        """Throws per packed model for a batch: rows a multiple of the threads, each at most
        :data:`MAX_PACKED_COPIES` (course) / :data:`MAX_PHYSICAL_COPIES` (physical).

        The results do not depend on it (packing is exact, tested bitwise).
        """
        if batch <= _COPIES_STEP:
            return batch
        lanes = 1 if self.serial(batch) else self.nthread
        rows = lanes * -(-batch // (lanes * self._max_copies))
        copies = -(-batch // rows)
        step = self._copies_step
        return min(self._max_copies, step * -(-copies // step))

    def serial(self, batch: int) -> bool:
        """Whether a batch runs on the calling thread."""
        return batch < self._serial_below or self.nthread <= 1

    def _runner(self, batch: int, model: mujoco.MjModel):
        serial = self.serial(batch)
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

    def _model_list(self, rows: int, model: mujoco.MjModel) -> list[mujoco.MjModel]:
        key = (id(model), rows)
        lst = self._models.get(key)
        if lst is None:
            if len(self._models) > 16:
                self._models.clear()
            lst = self._models[key] = [model] * rows
        return lst

    def buf(self, key: str, shape: tuple[int, ...]) -> np.ndarray:
        """A reusable buffer (fresh arrays cost page faults on every call)."""
        arr = self._bufs.get(key)
        if arr is None or arr.shape != shape:
            if len(self._bufs) > 32:
                self._bufs.clear()
            arr = self._bufs[key] = np.empty(shape)
        return arr

    # ------------------------------------------------------------------- controls
    def controls(self, q_des: np.ndarray, qd_des: np.ndarray) -> np.ndarray:
        """Open-loop controls (B, n_phys, ncontrol) from references (B, n_control_steps, 2).

        Desired angle and desired velocity per control step, held over its physics
        steps; with a weld, its on/off schedule as the last column.
        """
        p = self.profile
        batch, n, k = q_des.shape[0], p.n_control_steps, p.n_substeps
        ctrl = np.empty((batch, n, k, self.layout.ncontrol))
        ctrl[:, :, :, 0:2] = q_des[:, :n, None]  # held over the control step's physics steps
        ctrl[:, :, :, 2:4] = qd_des[:, :n, None]
        if self.eq is not None:
            ctrl[:, :, :, 4] = self.eq.reshape(n, k)
        return ctrl.reshape(batch, n * k, -1)

    # ----------------------------------------------------------------- simulation
    def simulate(self, q_des: np.ndarray, qd_des: np.ndarray) -> Simulation:
        """Roll a batch tracking references (B, >= n_control_steps, 2); hold :attr:`lock`.

        MuJoCo's instability warnings are collected, not printed: divergence is
        flagged by :func:`robolearn.throw.scoring.diverged`.
        """
        n = self.profile.n_control_steps
        q_des, qd_des = q_des[:, :n], qd_des[:, :n]
        with captured_warnings():
            if not self.profile.exact_course:
                return self._physical(q_des, qd_des)
            return self._course(q_des, qd_des)

    def _physical(self, q_des, qd_des, copies: int | None = None, tag: str = "") -> Simulation:
        """Physical throws, packed: the held segment (welded model), then the flight
        (the same throws without welds), or one segment when nothing is released.

        Packed: scores and divergence are read from the packed outputs (the same bits as
        from the unpacked ones); the single-model states and sensors are unpacked only
        when asked for. ``tag`` names the buffers (a re-run of diverged rows gets its own).
        """
        batch, n = q_des.shape[0], self.profile.n_control_steps
        q_des, qd_des = q_des[:, :n], qd_des[:, :n]
        copies = self.copies(batch) if copies is None else copies
        nstep = self.n_phys
        expected = self.n_phys * self.model.opt.timestep
        init = np.broadcast_to(self.initial, (batch, self.layout.nstate))
        shapes = ((batch, nstep, self.layout.nstate), (batch, nstep, self.model.nsensordata))
        if copies == 1:
            states = self.buf(f"st{tag}{batch}_{nstep}", shapes[0])
            sens = self.buf(f"se{tag}{batch}_{nstep}", shapes[1])
            x0 = self.buf(f"init{tag}{batch}", (batch, self.layout.nstate))
            x0[:] = init
            ctrl = self.controls(q_des, qd_des)
            self._roll(self.model, batch, x0, ctrl, states, sens, self.layout.control_spec)
            segments = [(states, sens)]
            u = sens[:, :, self.layout.torque]
            with np.errstate(over="ignore", invalid="ignore"):
                usq = (u * u).reshape(batch, -1).sum(axis=1)
            bad = scoring.diverged(segments, expected)
            ball = states[:, -1, self.layout.state.ball_q].copy()
            return Simulation(usq, ball, bad, segments)
        segs = self._physical_segments(copies)
        rows = segs[0][2].rows(batch)
        outs: list[tuple[np.ndarray, np.ndarray]] = []
        for i, (a, b, pk) in enumerate(segs):
            key = f"p{tag}{copies}_{batch}_{i}"
            x0 = self.buf("x" + key, (rows, pk.nstate))
            if i == 0:
                pk.pack_state(init, out=x0)
            else:  # the layouts agree: the flight starts from the held segment's last state
                x0[:] = outs[-1][0][:, -1]
            u = pk.pack_references(q_des, qd_des, self.eq, steps=slice(a, b),
                                   out=self.buf("u" + key, (rows, b - a, pk.ncontrol)))
            st = self.buf("s" + key, (rows, b - a, pk.nstate))
            se = self.buf("e" + key, (rows, b - a, pk.model.nsensordata))
            self._roll(pk.model, batch, x0, u, st, se, pk.control_spec)
            outs.append((st, se))
        packs = [pk for _, _, pk in segs]
        bad = _diverged(outs, packs, batch, expected)
        usq = packs[0].torque_sq([se for _, se in outs], self.layout.torque, batch)
        ball = packs[-1].last_q(outs[-1][0], self.layout.ball_q, batch)

        def segments():  # call before the buffers are reused (under the engine's lock)
            out = (self.buf(f"st{tag}{batch}_{nstep}", shapes[0]),
                   self.buf(f"se{tag}{batch}_{nstep}", shapes[1]))
            for (a, b, pk), (st, se) in zip(segs, outs, strict=True):
                states, sens = pk.unpack(st, se, batch)
                out[0][:, a:b], out[1][:, a:b] = states, sens
            return [out]

        sim = Simulation(usq, ball, bad, segments)
        if bad.any():
            sim = self._redo(sim, q_des, qd_des, bad, copies)
        return sim

    def _physical_segments(self, copies: int) -> list[tuple[int, int, PackedPhysical]]:
        """(first, end, packed model) per segment of a packed physical rollout: the steps the
        welds hold with the welded model, the flight after the release without welds."""
        n, held = self.n_phys, self._held_steps
        if held == 0 or held == n:
            return [(0, n, self.pack(copies, weld=held > 0))]
        return [(0, held, self.pack(copies)), (held, n, self.pack(copies, weld=False))]

    def chunk_size(self, rows: int) -> int:
        """Rollouts per chunk handed to a pool thread for ``rows`` rollouts."""
        return max(1, -(-rows // max(CHUNK_DIV * self.nthread, 1)))

    def _roll(self, model, batch, x0, u, states, sens, spec) -> None:
        rows = x0.shape[0]
        runner, datas = self._runner(batch, model)
        chunk = self.chunk_size(rows)
        runner.rollout(
            self._model_list(rows, model), datas, x0, u, control_spec=spec, skip_checks=True,
            nstep=u.shape[1], state=states, sensordata=sens, chunk_size=chunk,
        )

    def _course(self, q_des, qd_des, copies: int | None = None) -> Simulation:
        """Course throws, packed: hold segment (steps 0..r), hand-over, flight segment.

        Scores and divergence are read from the packed outputs directly; rows holding a
        diverged throw are run again one throw per model (MuJoCo resets a whole packed
        model when one of its copies blows up).
        """
        p = self.profile
        batch = q_des.shape[0]
        copies = self.copies(batch) if copies is None else copies
        pack = self.pack(copies)
        rows = pack.rows(batch)
        n1 = p.release_step + 1
        if n1 < p.n_control_steps:  # the hold segment needs no ball body (it sits on the tip)
            bounds = [(0, n1), (n1, p.n_control_steps)]
            packs = [self.pack(copies, ball=False), pack]
        else:
            bounds, packs = [(0, n1)], [pack]
        outs = []
        state = np.broadcast_to(self.initial, (batch, self.layout.nstate))
        for i, ((a, b), pk) in enumerate(zip(bounds, packs, strict=True)):
            tag = f"{pk.copies}_{pk.has_ball}_{rows}_{i}"
            x0 = pk.pack_state(state, out=self.buf("x" + tag, (rows, pk.nstate)))
            u = pk.pack_references(q_des[:, a:b], qd_des[:, a:b],
                                   out=self.buf("u" + tag, (rows, b - a, pk.model.nu)))
            st = self.buf("s" + tag, (rows, b - a, pk.nstate))
            se = self.buf("e" + tag, (rows, b - a, pk.model.nsensordata))
            self._roll(pk.model, batch, x0, u, st, se, _CTRL)
            outs.append((st, se))
            if i + 1 < len(bounds):
                state = release_ball(pk.last_states(st, batch), self.layout.state,
                                     p.gravity * self.model.opt.timestep)
        bad = _diverged(outs, packs, batch, self.n_phys * self.model.opt.timestep)
        usq = 0.0
        for (_, se), pk in zip(outs, packs, strict=True):
            usq = usq + pk.torque_sq(se, batch)
        ball = pack.ball(outs[-1][0], batch)

        def segments():  # call before the buffers are reused (under the engine's lock)
            return [pk.unpack(st, se, batch) for (st, se), pk in zip(outs, packs, strict=True)]

        sim = Simulation(usq, ball, bad, segments)
        if bad.any() and pack.copies > 1:
            sim = self._redo(sim, q_des, qd_des, bad, pack.copies)
        return sim

    def _redo(self, sim: Simulation, q_des, qd_des, bad, copies) -> Simulation:
        """Run the packed rows holding a diverged throw again, one throw per model."""
        batch = q_des.shape[0]
        rows = np.unique(np.flatnonzero(bad) // copies)
        redo = (rows[:, None] * copies + np.arange(copies)).ravel()
        redo = redo[redo < batch]
        if self.profile.exact_course:
            again = self._course(q_des[redo], qd_des[redo], copies=1)
        else:
            again = self._physical(q_des[redo], qd_des[redo], copies=1, tag="redo")
        usq, ball, flags = sim.torque_sq.copy(), sim.ball.copy(), sim.diverged.copy()
        usq[redo], ball[redo], flags[redo] = again.torque_sq, again.ball, again.diverged
        base = sim._segments

        def segments():
            full = base() if callable(base) else base
            for (st, se), (st1, se1) in zip(full, again.segments(), strict=True):
                st[redo], se[redo] = st1, se1
            return full

        return Simulation(usq, ball, flags, segments)
