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
``physical`` profile: one rollout per throw; the weld holding the ball is switched off
at the release time through ``eq_active`` in the controls.
"""

from __future__ import annotations

import os
import threading
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from robolearn.errors import ParameterError
from robolearn.mjwarn import captured_warnings
from robolearn.throw import scoring
from robolearn.throw.kinematics import release_ball
from robolearn.throw.model import ThrowLayout, build_model, eq_schedule, initial_state
from robolearn.throw.packed import PackedModel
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
# Copies are rounded up to a multiple of this, so that few packed models get compiled.
_COPIES_STEP = 8


def check_nthread(nthread: int | None) -> int:
    """Validate a thread count (None: ``os.cpu_count()``, at most 8)."""
    if nthread is None:
        nthread = min(os.cpu_count() or 1, 8)
    if not isinstance(nthread, int | np.integer) or isinstance(nthread, bool) or nthread < 0:
        raise ParameterError("nthread", f"must be a non-negative integer, got {nthread!r}")
    return int(nthread)


@dataclass
class Simulation:
    """A simulated batch: ``segments`` [(states, sensordata), ...] and ``diverged`` (B,).

    Concatenated over the segments, ``states[:, k]`` is the state after physics step
    ``k`` and ``sensordata[:, k]`` the sensors evaluated during step ``k``. The arrays
    may be the engine's reused buffers: copy what must outlive the engine's lock.
    """

    segments: list
    diverged: np.ndarray

    def torque_sq(self, layout: ThrowLayout) -> np.ndarray:
        """Sum of ``||u||^2`` over all physics steps, per episode (batch-independent order)."""
        total = 0.0
        for _, sens in self.segments:
            u = sens[:, :, layout.torque]
            with np.errstate(over="ignore", invalid="ignore"):
                total = total + (u * u).reshape(u.shape[0], -1).sum(axis=1)
        return total

    def final_ball(self, layout: ThrowLayout) -> np.ndarray:
        """Ball position (x, z) after the last physics step, (B, 2)."""
        return self.segments[-1][0][:, -1, layout.state.ball_q]

    def concatenated(self) -> tuple[np.ndarray, np.ndarray]:
        """States and sensors of all segments joined on the step axis (copies)."""
        if len(self.segments) == 1:
            s, e = self.segments[0]
            return s.copy(), e.copy()
        return (np.concatenate([s for s, _ in self.segments], axis=1),
                np.concatenate([e for _, e in self.segments], axis=1))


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
        self._packs: dict[int, PackedModel] = {}

    # ------------------------------------------------------------------ resources
    def close(self) -> None:
        """Shut the thread pools down."""
        for r in (self._pool, self._serial):
            if r is not None:
                r.close()
        self._pool = self._serial = None

    def pack(self, copies: int) -> PackedModel:
        """The packed course model with ``copies`` throws (cached)."""
        pack = self._packs.get(copies)
        if pack is None:
            pack = self._packs[copies] = PackedModel(self.profile, self.model, copies)
        return pack

    def copies(self, batch: int) -> int:
        """Throws per packed model for a batch: rows a multiple of the threads, <= 128 each.

        The results do not depend on it (packing is exact, tested bitwise).
        """
        if batch <= _COPIES_STEP:
            return batch
        lanes = 1 if self.serial(batch) else self.nthread
        rows = lanes * -(-batch // (lanes * MAX_PACKED_COPIES))
        copies = -(-batch // rows)
        return min(MAX_PACKED_COPIES, _COPIES_STEP * -(-copies // _COPIES_STEP))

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
        batch, n = q_des.shape[0], p.n_control_steps
        ctrl = np.empty((batch, n, 4))
        ctrl[:, :, 0:2] = q_des[:, :n]
        ctrl[:, :, 2:4] = qd_des[:, :n]
        if p.n_substeps > 1:
            ctrl = np.repeat(ctrl, p.n_substeps, axis=1)
        if self.eq is not None:
            full = np.empty((batch, ctrl.shape[1], self.layout.ncontrol))
            full[:, :, :4] = ctrl
            full[:, :, 4] = self.eq
            ctrl = full
        return ctrl

    # ----------------------------------------------------------------- simulation
    def simulate(self, ctrl: np.ndarray) -> Simulation:
        """Roll a batch under ``ctrl`` (from :meth:`controls`); call with :attr:`lock` held.

        MuJoCo's instability warnings are collected, not printed: divergence is
        flagged by :func:`robolearn.throw.scoring.diverged`.
        """
        with captured_warnings():
            return self._simulate(ctrl)

    def _simulate(self, ctrl: np.ndarray) -> Simulation:
        batch = ctrl.shape[0]
        init = self.buf(f"init{batch}", (batch, self.layout.nstate))
        init[:] = self.initial
        expected = self.n_phys * self.model.opt.timestep
        if not self.profile.exact_course:
            segment = self._segment(init, ctrl, None)
            return Simulation([segment], scoring.diverged([segment], expected))
        pack = self.pack(self.copies(batch))
        segments = self.course(init, ctrl, pack)
        bad = scoring.diverged(segments, expected)
        if bad.any() and pack.copies > 1:
            copies = pack.copies
            rows = np.unique(np.flatnonzero(bad) // copies)
            redo = (rows[:, None] * copies + np.arange(copies)).ravel()
            redo = redo[redo < batch]
            again = self.course(init[redo], ctrl[redo], self.pack(1))
            for (st, se), (st1, se1) in zip(segments, again, strict=True):
                st[redo], se[redo] = st1, se1
            bad[redo] = scoring.diverged(again, expected)
        return Simulation(segments, bad)

    def _segment(self, init: np.ndarray, ctrl: np.ndarray, packed: PackedModel | None):
        """Roll ``init`` (B, nstate) under ``ctrl`` (B, n, .), packed or one throw per model."""
        batch, nstep = ctrl.shape[:2]
        if packed is None:
            model, rows, nstate, spec = self.model, batch, self.layout.nstate, \
                self.layout.control_spec
            tag = f"s{batch}_{nstep}"
            x0, u = init, np.ascontiguousarray(ctrl)
        else:
            model, rows, nstate, spec = packed.model, packed.rows(batch), packed.nstate, _CTRL
            tag = f"p{packed.copies}_{rows}_{nstep}"
            x0, u = packed.pack_state(init), packed.pack_controls(ctrl)
        states = self.buf("st" + tag, (rows, nstep, nstate))
        sens = self.buf("se" + tag, (rows, nstep, model.nsensordata))
        runner, datas = self._runner(batch, model)
        chunk = max(1, -(-rows // max(CHUNK_DIV * self.nthread, 1)))
        runner.rollout(
            self._model_list(rows, model), datas, x0, u, control_spec=spec, skip_checks=True,
            nstep=nstep, state=states, sensordata=sens, chunk_size=chunk,
        )
        if packed is None:
            return states, sens
        return packed.unpack(states, sens, batch)

    def course(self, init: np.ndarray, ctrl: np.ndarray, packed: PackedModel):
        """Course throws: hold segment (steps 0..r), hand-over, flight segment."""
        p = self.profile
        n1 = p.release_step + 1
        s1, e1 = self._segment(init, ctrl[:, :n1], packed)
        if n1 == p.n_control_steps:
            return [(s1, e1)]
        mid = release_ball(s1[:, -1], self.layout.state, p.gravity * self.model.opt.timestep)
        return [(s1, e1), self._segment(mid, ctrl[:, n1:], packed)]
