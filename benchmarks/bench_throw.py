"""Benchmark: batched throwing rewards against numpy and bare mujoco.rollout; the vector envs.

Rows (each a ratio against a baseline timed in the same process, alternating call by
call so that both see the same load on the shared 2-core machine; lower quartile of each):

- ``course rewards, B`` (25, 250, 1000): ``ThrowEnv("course").rewards`` (DMP, controls,
  packed two-segment rollout, hand-over, scores, divergence: everything) against the
  plain vectorised numpy implementation of the course task
  (:func:`robolearn.throw.reference.course_throw`, the tests' oracle). Target at B = 250
  and 1000: at most its cost per episode (ratio <= 1).
- the same against the bare :func:`mujoco.rollout` of the packed model ThrowEnv runs
  (its physical limit).
- ``physical rewards, B``: ``ThrowEnv("physical").rewards`` (packed, 13-32 throws per
  MjModel) against bare one-throw-per-model ``mujoco.rollout`` of the same 495 steps with
  the same controls and threads (target <= 0.5x), and against the same with the MJCF's
  default solver options (Newton, dense Jacobian, warm start: ~1e-14 relative away from
  the profile's numbers, which fixes CG, sparse Jacobians and no warm start so that
  packing is exact and cheap; see :class:`robolearn.throw.packed.PackedPhysical`).
- ``course: 150k episodes``: the course figure set's episode count at the B = 250 cost.
- vector envs: episodes (steps) per second of ``gymnasium.make_vec(...,
  vectorization_mode="vector_entry_point")`` against ``SyncVectorEnv`` of the same env.
"""

from __future__ import annotations

import copy
import time

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from benchmarks._timing import row
from robolearn.throw import ThrowEnv
from robolearn.throw.reference import course_throw

BATCHES = (25, 250, 1000)


def _paired(fn_a, fn_b, batch: int, rounds: int) -> tuple[float, float]:
    """Per-episode cost of two functions, alternating single calls; lower quartile of each."""
    ta, tb = [], []
    for _ in range(rounds):
        t = time.perf_counter()
        fn_a()
        ta.append(time.perf_counter() - t)
        t = time.perf_counter()
        fn_b()
        tb.append(time.perf_counter() - t)
    return float(np.percentile(ta, 25)) / batch, float(np.percentile(tb, 25)) / batch


class _Bare:
    """Bare mujoco.rollout of one throw per model: same steps, controls, threads, buffers."""

    def __init__(self, env: ThrowEnv, thetas: np.ndarray) -> None:
        m, batch = env.model, thetas.shape[0]
        nthread = 0 if env.engine.serial(batch) else env.nthread
        self.runner = mj_rollout.Rollout(nthread=nthread)
        self.data = [mujoco.MjData(m) for _ in range(max(nthread, 1))]
        self.models = [m] * batch
        self.spec = env.layout.control_spec
        self.init = np.tile(env.initial_state, (batch, 1))
        self.ctrl = np.ascontiguousarray(env.controls(thetas)[1])  # incl. the weld schedule
        self.nstep = self.ctrl.shape[1]
        self.state = np.empty((batch, self.nstep, self.init.shape[1]))
        self.sens = np.empty((batch, self.nstep, m.nsensordata))
        self.chunk = env.engine.chunk_size(batch)

    def __call__(self) -> None:
        self.runner.rollout(self.models, self.data, self.init, self.ctrl, control_spec=self.spec,
                            skip_checks=True, nstep=self.nstep, state=self.state,
                            sensordata=self.sens, chunk_size=self.chunk)

    def close(self) -> None:
        self.runner.close()


def _default_solver(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of a physical throw model with the MJCF's default solver options."""
    m = copy.copy(model)
    m.opt.jacobian = mujoco.mjtJacobian.mjJAC_AUTO.value
    m.opt.solver = mujoco.mjtSolver.mjSOL_NEWTON.value
    m.opt.disableflags &= ~mujoco.mjtDisableBit.mjDSBL_WARMSTART.value
    return m


class _BarePacked(_Bare):
    """Bare rollout of the packed course model ThrowEnv uses (K throws per MjModel)."""

    def __init__(self, env: ThrowEnv, thetas: np.ndarray) -> None:
        engine, batch = env.engine, thetas.shape[0]
        pack = engine.pack(engine.copies(batch))
        self.copies = pack.copies
        rows = pack.rows(batch)
        nthread = 0 if engine.serial(batch) else env.nthread
        self.runner = mj_rollout.Rollout(nthread=nthread)
        self.data = [mujoco.MjData(pack.model) for _ in range(max(nthread, 1))]
        self.models = [pack.model] * rows
        self.nstep = env.profile.n_control_steps
        self.spec = mujoco.mjtState.mjSTATE_CTRL.value
        self.init = pack.pack_state(np.tile(env.initial_state, (batch, 1)))
        self.ctrl = np.ascontiguousarray(pack.pack_controls(env.controls(thetas)[1]))
        self.state = np.empty((rows, self.nstep, pack.nstate))
        self.sens = np.empty((rows, self.nstep, pack.model.nsensordata))
        self.chunk = engine.chunk_size(rows)


def _course_rows(quick: bool, rng) -> list[dict]:
    rows = []
    budget = 3_000 if quick else 30_000  # episodes per function and case
    env = ThrowEnv("course")
    for batch in BATCHES:
        thetas = 100.0 * rng.standard_normal((batch, 10))
        rounds = max(5 if quick else 9, budget // batch)
        env.rewards(thetas)
        course_throw(thetas)
        ours, numpy_t = _paired(lambda t=thetas: env.rewards(t), lambda t=thetas: course_throw(t),
                                batch, rounds)
        rows.append(row("throw", f"course rewards, B={batch}", ours * 1e6, "us/episode",
                        f"plain vectorised numpy of the course task ({numpy_t * 1e6:.1f} "
                        "us/episode)", ours / numpy_t, "<= 1x" if batch >= 250 else "report"))
        packed = _BarePacked(env, thetas)
        packed()
        ours_p, packed_t = _paired(lambda t=thetas: env.rewards(t), packed, batch, rounds)
        packed.close()
        rows.append(row("throw", f"course rewards, B={batch}, vs packed rollout", ours_p * 1e6,
                        "us/episode", f"bare mujoco.rollout of the packed model ({packed.copies} "
                        f"throws per MjModel; {packed_t * 1e6:.1f} us/episode)",
                        ours_p / packed_t, "report"))
        if batch == 250:
            rows.append(row("throw", "course: 150k episodes in batches of 250 (projected)",
                            150_000 * min(ours, ours_p), "s", "the course figure set", None,
                            "< 6 s"))
    env.close()
    return rows


def _physical_rows(quick: bool, rng) -> list[dict]:
    rows = []
    budget = 100 if quick else 3_000
    env = ThrowEnv("physical")
    for batch in BATCHES[:2] if quick else BATCHES:  # ~1-3 ms per episode
        thetas = 100.0 * rng.standard_normal((batch, 10))
        bare = _Bare(env, thetas)
        default = _Bare(env, thetas)
        default.models = [_default_solver(env.model)] * batch
        rounds = max(2 if quick else 5, budget // batch)
        env.rewards(thetas)
        bare()
        default()
        ours, bare_t = _paired(lambda t=thetas: env.rewards(t), bare, batch, rounds)
        ours_d, default_t = _paired(lambda t=thetas: env.rewards(t), default, batch, rounds)
        bare.close()
        default.close()
        copies = env.engine.copies(batch)
        rows.append(row("throw", f"physical rewards, B={batch}", ours * 1e6, "us/episode",
                        f"bare mujoco.rollout, one throw per model, 495 steps "
                        f"({bare_t * 1e6:.1f} us/episode; ours: {copies} throws per MjModel)",
                        ours / bare_t, "<= 0.5x"))
        rows.append(row("throw", f"physical rewards, B={batch}, vs default solver", ours_d * 1e6,
                        "us/episode", "the same, MJCF's default solver options (Newton, "
                        f"dense, warm start; {default_t * 1e6:.1f} us/episode)",
                        ours_d / default_t, "report"))
    env.close()
    return rows


def _vector_rows(quick: bool, rng) -> list[dict]:
    import gymnasium as gym

    import robolearn  # noqa: F401 - registers the ids

    rows = []
    n_ep = 250
    native = gym.make_vec("robolearn/ThrowEpisodic-v0", num_envs=n_ep,
                          vectorization_mode="vector_entry_point")
    sync = gym.make_vec("robolearn/ThrowEpisodic-v0", num_envs=n_ep, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": gym.vector.AutoresetMode.SAME_STEP})
    actions = 100.0 * rng.standard_normal((n_ep, 10))
    for venv in (native, sync):
        venv.reset(seed=0)
        venv.step(actions)
    ours, base = _paired(lambda: native.step(actions), lambda: sync.step(actions), n_ep,
                         3 if quick else 7)
    rows.append(row("throw", f"episodic vector env, {n_ep} envs", 1.0 / ours, "episodes/s",
                    f"SyncVectorEnv of the same env ({1.0 / base:.0f} episodes/s)", base / ours,
                    ">= 1x"))
    native.close()
    sync.close()
    n_st = 64
    native = gym.make_vec("robolearn/ThrowStep-v0", num_envs=n_st,
                          vectorization_mode="vector_entry_point")
    sync = gym.make_vec("robolearn/ThrowStep-v0", num_envs=n_st, vectorization_mode="sync")
    acts = 0.05 * rng.standard_normal((n_st, 2))
    for venv in (native, sync):
        venv.reset(seed=0)
    steps = 20 if quick else 99
    ours, base = _paired(lambda: native.step(acts), lambda: sync.step(acts), n_st, steps)
    rows.append(row("throw", f"step vector env, {n_st} envs", 1.0 / ours, "env-steps/s",
                    f"SyncVectorEnv of the same env ({1.0 / base:.0f} env-steps/s)", base / ours,
                    ">= 1x"))
    native.close()
    sync.close()
    return rows


def run(quick: bool) -> list[dict]:
    rng = np.random.default_rng(1)
    return _course_rows(quick, rng) + _physical_rows(quick, rng) + _vector_rows(quick, rng)


if __name__ == "__main__":  # pragma: no cover
    import sys

    from benchmarks.__main__ import format_table

    print(format_table(run(quick="--quick" in sys.argv)))
