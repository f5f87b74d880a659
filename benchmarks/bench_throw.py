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
- ``physical rewards, B``: ``ThrowEnv("physical").rewards`` (everything; the rigid hold,
  packed, 13-64 throws per MjModel, :mod:`robolearn.throw.hold`) against the naive floor:
  ``mujoco.rollout`` of the former weld model (:func:`robolearn.throw.reference.
  weld_model`), one throw per model, one ``MjData``, the same 495 physics steps (target at
  B = 250 and 1000: <= 0.15x), and against the same floor on ours' threads (one
  ``MjData`` per thread, the bare reference of the weld's time).
- ``physical figure set``: the 150 000 episodes of Figures 5-8 on the physical profile
  through ``run_many`` with run folders, its wall time against the sum of its
  ``ThrowEnv`` calls (target: the overhead under 25%).
- ``course: 150k episodes``: the course figure set's episode count at the B = 250 cost.
- vector envs: episodes (steps) per second of ``gymnasium.make_vec(...,
  vectorization_mode="vector_entry_point")`` against ``SyncVectorEnv`` of the same env.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from benchmarks._timing import row
from robolearn.throw import ThrowEnv, reference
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


class _BarePacked:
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

    def __call__(self) -> None:
        self.runner.rollout(self.models, self.data, self.init, self.ctrl, control_spec=self.spec,
                            skip_checks=True, nstep=self.nstep, state=self.state,
                            sensordata=self.sens, chunk_size=self.chunk)

    def close(self) -> None:
        self.runner.close()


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


class _Naive:
    """The naive floor: the former weld model rolled with ``mujoco.rollout`` one throw per
    model, one ``MjData`` (the calling thread), the weld on/off as control, the same physics
    steps; outputs preallocated, checks skipped (the floor as cheap as it gets)."""

    def __init__(self, env: ThrowEnv, thetas: np.ndarray, nthread: int = 0) -> None:
        prof, batch = env.profile, thetas.shape[0]
        model = reference.weld_model(prof)
        traj = env.controls(thetas)[0]
        self.ctrl = np.ascontiguousarray(reference.weld_controls(prof, traj.q, traj.qd))
        self.init = np.tile(reference.weld_initial_state(model, prof), (batch, 1))
        self.runner = mj_rollout.Rollout(nthread=nthread)
        self.data = [mujoco.MjData(model) for _ in range(max(nthread, 1))]
        self.models = [model] * batch
        self.spec = mujoco.mjtState.mjSTATE_CTRL.value | mujoco.mjtState.mjSTATE_EQ_ACTIVE.value
        self.nstep = self.ctrl.shape[1]
        self.state = np.empty((batch, self.nstep, self.init.shape[1]))
        self.sens = np.empty((batch, self.nstep, model.nsensordata))
        self.chunk = env.engine.chunk_size(batch) if nthread else None

    def __call__(self) -> None:
        kw = {} if self.chunk is None else {"chunk_size": self.chunk}
        self.runner.rollout(self.models, self.data, self.init, self.ctrl, control_spec=self.spec,
                            skip_checks=True, nstep=self.nstep, state=self.state,
                            sensordata=self.sens, **kw)

    def close(self) -> None:
        self.runner.close()


def _physical_rows(quick: bool, rng) -> list[dict]:
    rows = []
    budget = 100 if quick else 3_000
    env = ThrowEnv("physical")
    for batch in BATCHES[:2] if quick else BATCHES:  # ~0.2-2 ms per episode
        thetas = 100.0 * rng.standard_normal((batch, 10))
        naive = _Naive(env, thetas)
        bare = _Naive(env, thetas, nthread=0 if env.engine.serial(batch) else env.nthread)
        rounds = max(2 if quick else 5, budget // batch)
        env.rewards(thetas)
        naive()
        bare()
        ours, naive_t = _paired(lambda t=thetas: env.rewards(t), naive, batch, rounds)
        ours_b, bare_t = _paired(lambda t=thetas: env.rewards(t), bare, batch, rounds)
        naive.close()
        bare.close()
        copies = env.engine.copies(batch)
        steps = naive.nstep
        target = "<= 0.15x" if batch >= 250 else "report"
        rows.append(row("throw", f"physical rewards, B={batch}", ours * 1e6, "us/episode",
                        f"naive floor: mujoco.rollout of the former weld model, one throw per "
                        f"model, one MjData, {steps} steps ({naive_t * 1e6:.1f} us/episode; ours: "
                        f"{copies} throws per MjModel, {env.nthread} threads)",
                        ours / naive_t, target))
        rows.append(row("throw", f"physical rewards, B={batch}, vs bare threaded rollout",
                        ours_b * 1e6, "us/episode", "the same floor on ours' threads, one MjData "
                        f"per thread ({bare_t * 1e6:.1f} us/episode)", ours_b / bare_t, "report"))
    env.close()
    # The work ratio, whatever the load: ours on the calling thread against the naive floor.
    batch = 250
    thetas = 100.0 * rng.standard_normal((batch, 10))
    with ThrowEnv("physical", nthread=0) as serial:
        naive = _Naive(serial, thetas)
        serial.rewards(thetas)
        ours, naive_t = _paired(lambda: serial.rewards(thetas), naive, batch,
                                2 if quick else max(5, budget // batch))
        naive.close()
    rows.append(row("throw", f"physical rewards, B={batch}, one thread", ours * 1e6, "us/episode",
                    f"the naive floor ({naive_t * 1e6:.1f} us/episode; both on the calling thread)",
                    ours / naive_t, "report"))
    return rows


def _step_cost(model, x0: np.ndarray, ctrl: np.ndarray, throws: int, reps: int) -> float:
    """CPU time (thread) per throw and physics step of a serial rollout, lower quartile."""
    runner, data = mj_rollout.Rollout(nthread=0), [mujoco.MjData(model)]
    rows, n = ctrl.shape[:2]
    st, se = np.empty((rows, n, x0.shape[1])), np.empty((rows, n, model.nsensordata))
    times = []
    for _ in range(reps):
        t = time.thread_time()
        runner.rollout([model] * rows, data, x0, ctrl, skip_checks=True, nstep=n, state=st,
                       sensordata=se if model.nsensordata else None,
                       control_spec=mujoco.mjtState.mjSTATE_CTRL.value
                       | mujoco.mjtState.mjSTATE_EQ_ACTIVE.value * (model.neq > 0))
        times.append(time.thread_time() - t)
    runner.close()
    return float(np.percentile(times, 25)) / (throws * n)


def _step_rows(quick: bool, rng) -> list[dict]:
    """Cost per throw and physics step of each model, one thread (CPU time: whatever the
    load): the former weld model one throw per model (weld on / off) against ours packed."""
    from robolearn.throw import hold

    reps, batch = (3, 64) if quick else (7, 256)
    env = ThrowEnv("physical", nthread=0)
    thetas = 100.0 * rng.standard_normal((batch, 10))
    weld = _Naive(env, thetas)
    k = env.profile.n_substeps
    held_n = hold.held_steps(env.profile)
    w_held = _step_cost(weld.models[0], weld.init, np.ascontiguousarray(weld.ctrl[:, :held_n]),
                        batch, reps)
    traj = env.controls(thetas)[0]
    # The rows' pack size (their names key docs/throw.md's values; ThrowEnv packs up to its
    # strategy's max_copies, 63-64 at these batches, a few percent cheaper a step).
    copies = 32
    arm = hold.held_states(np.tile(env.initial_state, (batch, 1)), env.layout.state)
    held = env.engine.pack(copies, part="held")
    u = held.pack_references(traj.q, traj.qd, k, steps=slice(0, held_n))
    p_held = _step_cost(held.model, held.pack_state(arm), u, batch, reps)
    # the flight from the held segment's end: the weld model off, ours on arm and ball models
    with env.engine.lock:
        sim = env.engine.simulate(traj.q, traj.qd)
        full = sim.concatenated()[0]
    start = full[:, held_n - 1]
    wx = np.zeros((batch, weld.init.shape[1]))
    wx[:, : start.shape[1]] = start  # the weld model's state: the flight model's and eq_active
    w_flight = _step_cost(weld.models[0], wx, np.ascontiguousarray(weld.ctrl[:, held_n:]), batch,
                          reps)
    arm_pk, ball_pk = env.engine.pack(copies, part="arm"), env.engine.pack(copies, part="ball")
    a0 = hold.held_states(start, env.layout.state)
    ua = arm_pk.pack_references(traj.q, traj.qd, k, steps=slice(held_n, None))
    p_arm = _step_cost(arm_pk.model, arm_pk.pack_state(a0), ua, batch, reps)
    ub = np.empty((ball_pk.rows(batch), ua.shape[1], 0))
    p_ball = _step_cost(ball_pk.model, ball_pk.pack_state(hold.ball_states(a0)), ub, batch, reps)
    weld.close()
    env.close()
    us = 1e9
    return [
        row("throw", f"physical held step, packed ({copies} per MjModel), one thread", p_held * us,
            "ns/throw-step", f"the former weld model, one throw per model, weld on "
            f"({w_held * us:.0f} ns)", p_held / w_held, "report"),
        row("throw", "physical flight step (arm + ball models), packed, one thread",
            (p_arm + p_ball) * us, "ns/throw-step", f"the weld model, weld off ({w_flight * us:.0f} "
            f"ns; ours: arm {p_arm * us:.0f} + ball {p_ball * us:.0f} ns)",
            (p_arm + p_ball) / w_flight, "report"),
    ]


def _physical_set_rows(quick: bool) -> list[dict]:
    """The physical figure set through ``run_many`` (run folders, logs, results), its wall
    time beside the sum of the ``ThrowEnv`` calls it made (timed around each call)."""
    import tempfile
    from pathlib import Path

    from robolearn.policy_search.config import RunConfig
    from robolearn.policy_search.experiments import COURSE_SET
    from robolearn.policy_search.runner import run_many
    from robolearn.throw.env import ThrowEnv as Env

    iterations = 2 if quick else 100
    configs = [RunConfig(profile="physical", trials=10, iterations=iterations, samples=25, **kw)
               for _, kw in COURSE_SET.values()]
    inner = Env.evaluate
    spent = [0.0, 0]

    def timed(self, thetas):
        t = time.perf_counter()
        try:
            return inner(self, thetas)
        finally:
            spent[0] += time.perf_counter() - t
            spent[1] += 1

    Env.evaluate = timed
    try:
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            run_many(configs, [Path(tmp) / str(i) for i in range(len(configs))])
            wall = time.perf_counter() - t
    finally:
        Env.evaluate = inner
    episodes = sum(c.episodes for c in configs)
    return [row("throw", f"physical figure set: 6 runs x 10 trials x {iterations} iterations x 25 "
                f"episodes ({episodes} episodes), run_many with run folders", wall, "s",
                f"the sum of its {spent[1]} ThrowEnv calls ({spent[0]:.1f} s; overhead "
                f"{100 * (wall / spent[0] - 1):.0f}%)", wall / spent[0], "< 1.25x")]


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
    return (_course_rows(quick, rng) + _physical_rows(quick, rng) + _step_rows(quick, rng)
            + _physical_set_rows(quick) + _vector_rows(quick, rng))


if __name__ == "__main__":  # pragma: no cover
    import sys

    from benchmarks.__main__ import format_table

    print(format_table(run(quick="--quick" in sys.argv)))
