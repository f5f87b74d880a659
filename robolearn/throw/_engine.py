"""The rollout engine every batched throw runs on (private; users: ThrowEnv, StepBasedThrow).

The profile's strategy (:mod:`robolearn.throw.strategy`) decides the packing and the
segments; the engine holds the resources they run on.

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
(:class:`~robolearn.throw.packed.PackedPhysical`, no contact between copies)
(:mod:`robolearn.throw.hold`): up to the release on the held model (the ball rigidly part
of link 2, no constraint), after it the arm on the arm model and the ball on the ball
model, started from the held segment's last states with the free ball on link 2's tip at
its velocity. A copy's numbers are those of a single-throw model bit for bit; rows holding
a diverged throw are run again one throw per model, as for the course.
"""

from __future__ import annotations

import os
import threading
from typing import Self

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.mjwarn import captured_warnings
from robolearn.throw.model import ThrowLayout, build_model, initial_state
from robolearn.throw.packed import PackedModel, PackedPhysical
from robolearn.throw.profiles import ThrowProfile
from robolearn.throw.simulation import Simulation
from robolearn.throw.strategy import strategy_of

__all__ = ["CHUNK_DIV", "MAX_COPIES", "MAX_NTHREAD", "EngineUser", "RolloutEngine", "check_nthread"]

# Rollout chunks per thread: fewer than mujoco's default of ~10 (less hand-over
# between threads) but enough that a preempted thread does not stall a call.
CHUNK_DIV = 4
# Batches up to this size are one packed row (one packed model of that many throws).
_ONE_ROW = 8
#: Most throws in one packed model: the strategies pack at most 128 (course) or 64
#: (physical); a packed model of ~10^4 throws does not fit MuJoCo's arena.
MAX_COPIES = 1024


#: Most rollout threads one engine may start (0: run serially in the calling thread).
MAX_NTHREAD = 256


def check_nthread(nthread: int | None) -> int:
    """Validate a thread count in ``[0, MAX_NTHREAD]`` (None: ``os.cpu_count()``, at most 8)."""
    if nthread is None:
        nthread = min(os.cpu_count() or 1, 8)
    return validate.integer("nthread", nthread, minimum=0, maximum=MAX_NTHREAD)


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
        self.profile = validate.instance("profile", profile, ThrowProfile)
        self.nthread = check_nthread(nthread)
        self.model = build_model(profile)
        self.layout = ThrowLayout.of(self.model)
        self.initial = initial_state(self.model, profile, self.layout)
        self.initial.setflags(write=False)
        self.n_phys = profile.n_control_steps * profile.n_substeps
        self.lock = threading.Lock()
        self.strategy = strategy_of(profile)
        self._pool: mj_rollout.Rollout | None = None
        self._serial: mj_rollout.Rollout | None = None
        self._datas: dict[tuple[int, bool], list[mujoco.MjData]] = {}
        self._models: dict[tuple[int, int], list[mujoco.MjModel]] = {}
        self._bufs: dict[str, np.ndarray] = {}
        self._packs: dict[tuple[int, bool, str], PackedModel | PackedPhysical] = {}

    # ------------------------------------------------------------------ resources
    def close(self) -> None:
        """Shut the thread pools down."""
        for r in (self._pool, self._serial):
            if r is not None:
                r.close()
        self._pool = self._serial = None

    def pack(self, copies: int, ball: bool = True, part: str = "held") -> PackedModel | PackedPhysical:
        """The packed model with ``copies`` throws (cached); course ``ball=False``: arms only;
        physical: the ``part`` (``"held"``, ``"arm"``, ``"ball"``, see
        :class:`~robolearn.throw.packed.PackedPhysical`)."""
        copies = validate.positive_int("copies", copies, maximum=MAX_COPIES)
        ball = validate.flag("ball", ball)
        if not isinstance(part, str) or part not in PackedPhysical.PARTS:
            raise ParameterError("part", f"must be one of {PackedPhysical.PARTS}, got {part!r}")
        key = (copies, ball, part)
        pack = self._packs.get(key)
        if pack is None:
            pack = self._packs[key] = self.strategy.new_pack(self.profile, self.model, copies,
                                                             ball, part)
        return pack

    def copies(self, batch: int) -> int:
        """Throws per packed model for a batch: rows a multiple of the threads, each at most
        the strategy's ``max_copies`` (course 128, physical 64), rounded up to its
        ``copies_step``.

        The results do not depend on it (packing is exact, tested bitwise).
        """
        batch = validate.positive_int("batch", batch)
        if batch <= _ONE_ROW:
            return batch
        s = self.strategy
        lanes = 1 if self.serial(batch) else self.nthread
        rows = lanes * -(-batch // (lanes * s.max_copies))
        copies = -(-batch // rows)
        return min(s.max_copies, s.copies_step * -(-copies // s.copies_step))

    def serial(self, batch: int) -> bool:
        """Whether a batch runs on the calling thread."""
        batch = validate.integer("batch", batch, minimum=0)
        return batch < self.strategy.serial_below or self.nthread <= 1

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
        validate.instance("key", key, str)
        arr = self._bufs.get(key)
        if arr is None or arr.shape != shape:
            # Checked where it is allocated: a hit has the shape of an earlier, checked one
            # (the engine asks for its buffers several times a call).
            validate.instance("shape", shape, tuple)
            size = 1
            for d in shape:
                size *= validate.integer("shape", d, minimum=0)
            validate.check_memory("shape", 8 * size, f"a buffer of shape {shape}")
            if len(self._bufs) > 32:
                self._bufs.clear()
            arr = self._bufs[key] = np.empty(shape)
        return arr

    def _references(self, q_des, qd_des) -> tuple[np.ndarray, np.ndarray]:
        """Checked references: arrays of one shape (B, >= n_control_steps, 2)."""
        n = self.profile.n_control_steps
        q_des = validate.array("q_des", q_des, shape=(None, None, 2), finite=False)
        qd_des = validate.array("qd_des", qd_des, shape=q_des.shape, finite=False)
        if q_des.shape[1] < n:
            raise ParameterError("q_des", f"needs at least {n} control steps, got shape "
                                 f"{q_des.shape}")
        return q_des, qd_des

    # ------------------------------------------------------------------- controls
    def controls(self, q_des: np.ndarray, qd_des: np.ndarray) -> np.ndarray:
        """Open-loop controls (B, n_phys, ncontrol) from references (B, n_control_steps, 2).

        Desired angle and desired velocity per control step, held over its physics steps.
        """
        q_des, qd_des = self._references(q_des, qd_des)
        p = self.profile
        batch, n, k = q_des.shape[0], p.n_control_steps, p.n_substeps
        ctrl = np.empty((batch, n, k, self.layout.ncontrol))
        ctrl[:, :, :, 0:2] = q_des[:, :n, None]  # held over the control step's physics steps
        ctrl[:, :, :, 2:4] = qd_des[:, :n, None]
        return ctrl.reshape(batch, n * k, -1)

    # ----------------------------------------------------------------- simulation
    def simulate(self, q_des: np.ndarray, qd_des: np.ndarray, copies: int | None = None) -> Simulation:
        """Roll a batch tracking references (B, >= n_control_steps, 2); hold :attr:`lock`.

        The profile's strategy (:mod:`robolearn.throw.strategy`) runs the segments.
        ``copies``: throws per packed model (default :meth:`copies`; 1: one throw per model,
        the single-model reference; the results do not depend on it). MuJoCo's instability
        warnings are collected, not printed: divergence is flagged by
        :func:`robolearn.throw.scoring.diverged`.
        """
        q_des, qd_des = self._references(q_des, qd_des)
        if copies is not None:
            copies = validate.positive_int("copies", copies, maximum=MAX_COPIES)
        n = self.profile.n_control_steps
        q_des, qd_des = q_des[:, :n], qd_des[:, :n]
        with captured_warnings():
            return self.strategy.simulate(self, q_des, qd_des, copies=copies)

    def chunk_size(self, rows: int) -> int:
        """Rollouts per chunk handed to a pool thread for ``rows`` rollouts."""
        rows = validate.integer("rows", rows, minimum=0)
        return max(1, -(-rows // max(CHUNK_DIV * self.nthread, 1)))

    def roll(self, model: mujoco.MjModel, batch: int, x0: np.ndarray, u: np.ndarray,
             states: np.ndarray, sens: np.ndarray, spec: int) -> None:
        """``mujoco.rollout`` of ``x0`` (rows, nstate) under ``u`` (rows, n, ncontrol) into
        ``states`` / ``sens`` on the runner for a batch of ``batch`` throws."""
        validate.instance("model", model, mujoco.MjModel)
        validate.positive_int("batch", batch)
        validate.integer("spec", spec, minimum=0)
        for name, arr, ndim in (("x0", x0, 2), ("u", u, 3), ("states", states, 3),
                                ("sens", sens, 3)):
            validate.instance(name, arr, np.ndarray, "numpy array")
            if arr.ndim != ndim or arr.shape[0] != x0.shape[0]:
                raise ParameterError(name, f"must have {ndim} dimensions and one row per row "
                                     f"of x0, got shape {arr.shape}")
        self._roll(model, batch, x0, u, states, sens, spec)

    def _roll(self, model, batch: int, x0, u, states, sens, spec: int) -> None:
        """:meth:`roll` without its checks: the strategies' hot path, whose arrays the engine
        itself allocated with the packed model's shapes (``mujoco.rollout`` runs with
        ``skip_checks``, so a caller from outside goes through :meth:`roll`)."""
        rows = x0.shape[0]
        runner, datas = self._runner(batch, model)
        chunk = self.chunk_size(rows)
        runner.rollout(
            self._model_list(rows, model), datas, x0, u, control_spec=spec, skip_checks=True,
            nstep=u.shape[1], state=states, sensordata=sens if sens.shape[-1] else None,
            chunk_size=chunk,
        )

    def redo(self, sim: Simulation, q_des: np.ndarray, qd_des: np.ndarray, bad: np.ndarray,
             copies: int) -> Simulation:
        """Run the packed rows holding a diverged throw again, one throw per model."""
        validate.instance("sim", sim, Simulation)
        q_des, qd_des = self._references(q_des, qd_des)
        validate.array("bad", bad, shape=(q_des.shape[0],), finite=False)
        copies = validate.positive_int("copies", copies, maximum=MAX_COPIES)
        batch = q_des.shape[0]
        rows = np.unique(np.flatnonzero(bad) // copies)
        redo = (rows[:, None] * copies + np.arange(copies)).ravel()
        redo = redo[redo < batch]
        again = self.strategy.simulate(self, q_des[redo], qd_des[redo], copies=1, tag="redo")
        usq, ball, flags = sim.torque_sq.copy(), sim.ball.copy(), sim.diverged.copy()
        usq[redo], ball[redo], flags[redo] = again.torque_sq, again.ball, again.diverged
        base = sim._segments

        def segments():
            full = base() if callable(base) else base
            for (st, se), (st1, se1) in zip(full, again.segments(), strict=True):
                st[redo], se[redo] = st1, se1
            return full

        return Simulation(usq, ball, flags, segments)
