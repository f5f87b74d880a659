"""Benchmark: batched throwing rewards against bare mujoco.rollout and the course's numpy loop.

For batch sizes 25, 250 and 1000, the cost per episode of ``ThrowEnv(profile).rewards``
(DMP, controls, rollout, hand-over, costs, divergence checks: everything) against

(a) bare :func:`mujoco.rollout` of the same model for the same number of physics steps
    with the same (precomputed) controls, same thread configuration, pre-allocated
    outputs, one call (the physical limit), target: our cost within 1.5x. The course
    profile packs several throws into one MjModel (:mod:`robolearn.throw.packed`), so its
    limit is the bare rollout of that packed model; the one-throw-per-model rollout is
    reported beside it;
(b) a plain numpy loop implementation of the course's specification, one episode at a
    time (how the course ran it; ~5.7 ms per episode on the 2-core machine), target:
    at least 20x faster per episode.

For ``physical`` (5 physics steps per control step, weld switched through ``eq_active``)
(b) has no numpy counterpart; the course loop is reported as the cost reference.
Timings alternate single calls of ours and the baseline and take the lower quartile of
each (the machine is shared, so load changes within seconds).
"""

from __future__ import annotations

import time

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from benchmarks._timing import row
from robolearn.throw import ThrowEnv
from robolearn.throw import _engine as throw_engine

BATCHES = (25, 250, 1000)


def numpy_course_reward(theta: np.ndarray) -> float:
    """The course task as plain per-step numpy code, one episode (the course's way)."""
    dt, n = 0.01, 100
    alpha, alpha_z, tau = 25.0, 8.0 / 3.0, 1.0
    beta = alpha / 4.0
    g = np.array([-np.pi, 0.0])
    c = np.exp(-alpha_z * np.arange(5) / 4.0)
    h = np.empty(5)
    h[:4] = 0.5 / (0.65 * np.diff(c) ** 2)
    h[4] = h[3]
    w = np.asarray(theta, dtype=float).reshape(2, 5)
    q_des = np.zeros((n, 2))
    qd_des = np.zeros((n, 2))
    q_des[0] = g
    x = 1.0
    for i in range(n - 1):
        psi = np.exp(-h * (x - c) ** 2)
        f = w @ psi * x / psi.sum()
        qdd = (alpha * (beta * (g - q_des[i]) - qd_des[i] / tau) + f) * tau**2
        qd_des[i + 1] = qd_des[i] + qdd * dt
        q_des[i + 1] = q_des[i] + qd_des[i + 1] * dt
        x -= alpha_z * x * tau * dt
    kp = 1400.0
    kd = 2 * np.sqrt(kp)
    q = np.zeros((n, 2))
    qd = np.zeros((n, 2))
    q[0] = g
    u = np.zeros((n - 1, 2))
    b = np.zeros(2)
    bd = np.zeros(2)
    for i in range(n - 1):
        u[i] = kp * (q_des[i] - q[i]) + kd * (qd_des[i] - qd[i])
        qd[i + 1] = qd[i] + u[i] * dt
        q[i + 1] = q[i] + qd[i + 1] * dt
        if i <= 50:
            a1, a12 = q[i + 1, 0], q[i + 1, 0] + q[i + 1, 1]
            b = np.array([np.sin(a1) + np.sin(a12), np.cos(a1) + np.cos(a12)])
            jac = np.array([[np.cos(a1) + np.cos(a12), np.cos(a12)],
                            [-np.sin(a1) - np.sin(a12), -np.sin(a12)]])
            bd = jac @ qd[i + 1]
        else:
            b = b + bd * dt
            bd = bd - np.array([0.0, 10.0 * dt])
    return float(-1e-4 * np.sum(u**2) - 1e4 * np.sum((np.array([2.0, 1.0]) - b) ** 2))


class _Bare:
    """Bare mujoco.rollout of the env's model: same steps, controls, threads, buffers.

    The controls are the env's own for the same thetas, computed once outside the
    timing (a static arm would make the weld solve of ``physical`` artificially cheap).
    """

    def __init__(self, env: ThrowEnv, batch: int, thetas: np.ndarray) -> None:
        m = env.model
        p = env.profile
        serial = batch < throw_engine.SERIAL_BELOW or env.nthread <= 1  # as one-throw models
        nthread = 0 if serial else env.nthread
        self.runner = mj_rollout.Rollout(nthread=nthread)
        self.data = [mujoco.MjData(m) for _ in range(max(nthread, 1))]
        self.models = [m] * batch
        self.nstep = p.n_control_steps * p.n_substeps
        self.spec = env.layout.control_spec
        ncontrol = mujoco.mj_stateSize(m, self.spec)
        self.init = np.tile(env.initial_state, (batch, 1))
        self.ctrl = np.ascontiguousarray(env.controls(thetas)[1])  # incl. the weld schedule
        assert self.ctrl.shape == (batch, self.nstep, ncontrol)
        self.state = np.empty((batch, self.nstep, self.init.shape[1]))
        self.sens = np.empty((batch, self.nstep, m.nsensordata))
        self.chunk = max(1, -(-batch // max(throw_engine.CHUNK_DIV * env.nthread, 1)))  # as ThrowEnv

    def __call__(self) -> None:
        self.runner.rollout(self.models, self.data, self.init, self.ctrl, control_spec=self.spec,
                            skip_checks=True, nstep=self.nstep, state=self.state,
                            sensordata=self.sens, chunk_size=self.chunk)

    def close(self) -> None:
        self.runner.close()


class _BarePacked(_Bare):
    """Bare rollout of the packed course model ThrowEnv uses (K throws per MjModel)."""

    def __init__(self, env: ThrowEnv, batch: int, thetas: np.ndarray) -> None:
        engine = env._engine
        pack = engine.pack(engine.copies(batch))
        self.copies = pack.copies
        rows = pack.rows(batch)
        serial = engine.serial(batch)
        nthread = 0 if serial else env.nthread
        self.runner = mj_rollout.Rollout(nthread=nthread)
        self.data = [mujoco.MjData(pack.model) for _ in range(max(nthread, 1))]
        self.models = [pack.model] * rows
        self.nstep = env.profile.n_control_steps
        self.spec = env.layout.control_spec
        self.init = pack.pack_state(np.tile(env.initial_state, (batch, 1)))
        self.ctrl = np.ascontiguousarray(pack.pack_controls(env.controls(thetas)[1]))
        self.state = np.empty((rows, self.nstep, pack.nstate))
        self.sens = np.empty((rows, self.nstep, pack.model.nsensordata))
        self.chunk = max(1, -(-rows // max(throw_engine.CHUNK_DIV * env.nthread, 1)))


def _paired(fn_a, fn_b, batch: int, rounds: int) -> tuple[float, float]:
    """Per-episode cost of two functions, alternating single calls; lower quartile of each.

    Alternating call by call lets both see the same machine load (the 2-core machine is
    shared), and the lower quartile discards the calls that were preempted.
    """
    ta, tb = [], []
    for _ in range(rounds):
        t = time.perf_counter()
        fn_a()
        ta.append(time.perf_counter() - t)
        t = time.perf_counter()
        fn_b()
        tb.append(time.perf_counter() - t)
    return float(np.percentile(ta, 25)) / batch, float(np.percentile(tb, 25)) / batch


def _numpy_loop_cost(episodes: int, repeats: int) -> float:
    rng = np.random.default_rng(0)
    thetas = 100.0 * rng.standard_normal((episodes, 10))
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        for th in thetas:
            numpy_course_reward(th)
        best = min(best, (time.perf_counter() - t) / episodes)
    return best


def run(quick: bool) -> list[dict]:
    repeats = 5 if quick else 9
    budget = 2_000 if quick else 20_000  # episodes per function and case
    numpy_cost = _numpy_loop_cost(20 if quick else 100, 2 if quick else 3)
    rows = [row("throw", "course numpy loop (spec, one episode at a time)", numpy_cost * 1e3,
                "ms/episode", "the course's own implementation: ~5.7 ms (issue 4)", None,
                "reference")]
    rng = np.random.default_rng(1)
    for profile in ("course", "physical"):
        env = ThrowEnv(profile)
        for batch in BATCHES:
            thetas = 100.0 * rng.standard_normal((batch, 10))
            bare = _Bare(env, batch, thetas)
            rounds = max(repeats, budget // batch // (5 if profile == "physical" else 1))
            env.rewards(thetas)
            bare()
            ours_t, bare_t = _paired(lambda e=env, t=thetas: e.rewards(t), bare, batch, rounds)
            bare.close()
            nstep = env.profile.n_control_steps * env.profile.n_substeps
            if profile == "course":
                packed = _BarePacked(env, batch, thetas)
                packed()
                ours_p, packed_t = _paired(lambda e=env, t=thetas: e.rewards(t), packed, batch,
                                           rounds)
                packed.close()
                rows.append(row("throw", f"course rewards, B={batch}", ours_p * 1e6,
                                "us/episode", f"bare mujoco.rollout of the packed model "
                                f"ThrowEnv runs ({packed.copies} throws per MjModel, {nstep} "
                                f"steps; {packed_t * 1e6:.1f} us/episode)", ours_p / packed_t,
                                "<= 1.5x"))
            rows.append(row("throw", f"{profile} rewards, B={batch}", ours_t * 1e6, "us/episode",
                            f"bare mujoco.rollout, one throw per model, {nstep} steps "
                            f"({bare_t * 1e6:.1f} us/episode)", ours_t / bare_t,
                            "report" if profile == "course" else "<= 1.5x"))
            if profile == "course":
                # The pooled one-throw baseline's spinning threads slow the serial calls
                # interleaved with it; the quieter of the two pairings is our cost.
                ours_t = min(ours_t, ours_p)
            label = "numpy loop of the spec" if profile == "course" else (
                "course numpy loop (cost reference; no numpy physical model)")
            if batch == 25:
                rows.append(row("throw", f"{profile}: 150k episodes in batches of 25 (projected)",
                                150_000 * ours_t, "s", "policy-search budget", None,
                                "< 60 s" if profile == "course" else "report"))
            rows.append(row("throw", f"{profile} rewards, B={batch} speed-up", ours_t * 1e6,
                            "us/episode", f"{label} ({numpy_cost * 1e3:.2f} ms/episode)",
                            numpy_cost / ours_t, ">= 20x" if profile == "course" else "report"))
            if profile == "course":
                rows.append(row("throw", f"course rewards, B={batch} vs course implementation",
                                ours_t * 1e6, "us/episode",
                                "the course's implementation, 5.7 ms/episode (quoted in issue 4)",
                                5.7e-3 / ours_t, ">= 20x"))
        env.close()
    return rows


if __name__ == "__main__":  # pragma: no cover
    import sys

    from benchmarks.__main__ import format_table

    print(format_table(run(quick="--quick" in sys.argv)))
