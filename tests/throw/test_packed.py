"""Several course throws per MuJoCo model give exactly the numbers of one throw per model."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robolearn import dmp
from robolearn.throw import DIVERGENCE_PENALTY, RolloutEngine, ThrowEnv, get_profile, hold, scoring
from robolearn.throw.model import ThrowLayout, build_model, configure_model, initial_state
from robolearn.throw.packed import PackedPhysical


@pytest.fixture(scope="module")
def env():
    with ThrowEnv("course", nthread=2) as e:
        yield e


@pytest.fixture(scope="module")
def engine():
    eng = RolloutEngine(get_profile("course"), 2)
    yield eng
    eng.close()


@pytest.mark.parametrize("copies", [2, 7, 25])
def test_packed_equals_single(engine, copies):
    rng = np.random.default_rng(copies)
    thetas = rng.normal(scale=300, size=(31, 10))  # not a multiple of the copies: padding
    traj = dmp.trajectories(thetas, engine.profile.dmp)
    with engine.lock:
        one = engine.simulate(traj.q, traj.qd, copies=1)
        single = [(s.copy(), e.copy()) for s, e in one.segments()]
        packed = engine.simulate(traj.q, traj.qd, copies=copies)
        for (s1, e1), (s2, e2) in zip(single, packed.segments(), strict=True):
            np.testing.assert_array_equal(s1, s2)
            np.testing.assert_array_equal(e1, e2)
    for name in ("torque_sq", "ball", "diverged"):
        np.testing.assert_array_equal(getattr(one, name), getattr(packed, name))


def test_packed_layout_and_read_outs(engine):
    pack = engine.pack(5)
    assert pack.nstate == 1 + 8 * 5 and pack.model.nu == 10 and pack.model.nsensordata == 10
    arms = engine.pack(5, ball=False).model  # nothing feels gravity: three joints a body
    assert arms.nbody == 1 + 4 and arms.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_GRAVITY
    assert [arms.joint(i).name for i in range(arms.njnt)][:4] == ["j1", "j2", "c1_j1", "c1_j2"]
    rng = np.random.default_rng(2)
    states = rng.normal(size=(3, 7, pack.nstate))
    sens = rng.normal(size=(3, 7, pack.model.nsensordata))
    st, se = pack.unpack(states, sens, 13)
    np.testing.assert_array_equal(pack.last_states(states, 13), st[:, -1])
    np.testing.assert_array_equal(pack.ball(states, 13), st[:, -1, 3:5])
    np.testing.assert_array_equal(pack.torque_sq(sens, 13), (se * se).reshape(13, -1).sum(axis=1))
    peak, upeak, final = pack.peaks(states, sens, 13)
    np.testing.assert_array_equal(peak, np.abs(st).reshape(13, -1).max(axis=1))
    np.testing.assert_array_equal(upeak, np.abs(se).reshape(13, -1).max(axis=1))
    np.testing.assert_array_equal(final, st[:, -1, 0])
    back = pack.last_states(pack.pack_state(st[:, 2])[:, None], 13)
    np.testing.assert_array_equal(back[:, 1:], st[:, 2, 1:])


def test_a_diverging_throw_leaves_its_row_neighbours_alone(env):
    rng = np.random.default_rng(0)
    thetas = rng.normal(scale=300, size=(60, 10))
    reference = np.array([env.reward(t) for t in thetas[:5]])
    thetas[2] = 1e300  # blows up; MuJoCo resets the whole packed model it shares
    out = env.evaluate(thetas)
    assert env._engine.copies(60) > 1  # really packed
    assert out.diverged.tolist() == [i == 2 for i in range(60)]
    assert out.rewards[2] == DIVERGENCE_PENALTY
    np.testing.assert_allclose(out.rewards[[0, 1, 3, 4]], reference[[0, 1, 3, 4]], rtol=1e-12)


def test_batch_size_picks_copies(engine):
    assert engine.copies(1) == 1 and engine.copies(7) == 7  # serial: one row
    assert engine.copies(25) == 32 and engine.copies(60) == 64  # serial: one row, padded
    assert engine.copies(250) == 128 and engine.copies(1000) == 128  # pool: rows of <= 128
    assert engine.copies(100) == 56  # two rows, one per thread
    for batch in (9, 63, 64, 100, 250, 1000, 1500):
        k = engine.copies(batch)
        assert k <= 128 and -(-batch // k) * k - batch < max(8, batch // 4)  # little padding


def test_hold_segment_without_ball_bodies_is_bitwise_the_same_arm(engine):
    """The hold segment runs arms only: the arm's states and torques do not change a bit."""
    rng = np.random.default_rng(4)
    thetas = rng.normal(scale=300, size=(16, 10))
    traj = dmp.trajectories(thetas, engine.profile.dmp)
    init = np.tile(engine.initial, (16, 1))
    outs = []
    for ball in (True, False):
        pk = engine.pack(8, ball=ball)
        assert pk.model.nq == (32 if ball else 16)
        x0 = pk.pack_state(init)
        u = pk.pack_references(traj.q[:, :51], traj.qd[:, :51])
        st = np.empty((pk.rows(16), 51, pk.nstate))
        se = np.empty((pk.rows(16), 51, pk.model.nsensordata))
        engine.roll(pk.model, 16, x0, u, st, se, mujoco.mjtState.mjSTATE_CTRL.value)
        outs.append(pk.unpack(st, se, 16))
    (s_ball, e_ball), (s_arm, e_arm) = outs
    arm = [0, 1, 2, 5, 6]
    np.testing.assert_array_equal(s_ball[:, :, arm], s_arm[:, :, arm])
    np.testing.assert_array_equal(e_ball, e_arm)


# ------------------------------------------------------------------ physical profile
@pytest.mark.parametrize("options", [{}, {"torque_limit": 20.0}, {"ground": True}])
def test_packed_physical_equals_single_bitwise(options):
    """Held, arm and ball models packed: a packed physical throw is its single-model self."""
    eng = RolloutEngine(get_profile("physical", **options), 2)
    try:
        thetas = np.random.default_rng(7).normal(scale=300, size=(19, 10))  # padding: 19
        _assert_packed_is_single(eng, thetas, (2, 8))
    finally:
        eng.close()


def _assert_packed_is_single(eng, thetas, copies):
    """States, sensors, torque sums, balls and flags of packed physical throws are the
    single-model ones, bit for bit."""
    traj = dmp.trajectories(thetas, eng.profile.dmp)
    with eng.lock:
        one = eng.simulate(traj.q, traj.qd, copies=1)
        (s1, e1), = [(s.copy(), e.copy()) for s, e in one.segments()]
        for k in copies:
            packed = eng.simulate(traj.q, traj.qd, copies=k)
            (s2, e2), = packed.segments()
            np.testing.assert_array_equal(s1, s2)
            np.testing.assert_array_equal(e1, e2)
            for name in ("torque_sq", "ball", "diverged"):
                np.testing.assert_array_equal(getattr(one, name), getattr(packed, name))
    return s1


def _single_model_rewards(prof, thetas):
    """The physical rewards from the MJCF's own single-throw models (the held model, and
    after the release the arm and the ball alone, geoms and all, one throw per model)."""
    flight = build_model(prof)
    lay = ThrowLayout.of(flight)
    held_m = hold.build_held_model(prof)
    arm_m = hold.arm_spec(prof).compile()
    configure_model(arm_m, prof)
    hold.configure_held(arm_m)
    ball_m = hold.ball_spec(prof).compile()
    hold.configure_ball(ball_m, prof)
    traj = dmp.trajectories(thetas, prof.dmp)
    n, k, h = prof.n_control_steps, prof.n_substeps, hold.held_steps(prof)
    ctrl = np.empty((len(thetas), n * k, 4))
    ctrl[..., 0:2] = np.repeat(traj.q[:, :n], k, axis=1)
    ctrl[..., 2:4] = np.repeat(traj.qd[:, :n], k, axis=1)
    arm0 = hold.held_states(np.tile(initial_state(flight, prof), (len(thetas), 1)), lay.state)

    def roll(model, x0, u):
        return mujoco.rollout.rollout(model, mujoco.MjData(model), x0, np.ascontiguousarray(u),
                                      control_spec=mujoco.mjtState.mjSTATE_CTRL.value)

    s_held, e_held = roll(held_m, arm0, ctrl[:, :h])
    s_arm, e_arm = roll(arm_m, s_held[:, -1], ctrl[:, h:])
    s_ball, _ = roll(ball_m, hold.ball_states(s_held[:, -1]), np.zeros((len(thetas), n * k - h, 0)))
    u = np.concatenate([e_held, e_arm], axis=1).reshape(len(thetas), -1)
    dt = flight.opt.timestep  # each segment's end time checked (MuJoCo resets a blow-up)
    bad = (scoring.diverged([(s_held, e_held)], h * dt)
           | scoring.diverged([(s_held, e_held), (s_arm, e_arm)], n * k * dt)
           | scoring.diverged([(s_ball, e_arm)], n * k * dt))
    return scoring.score(prof, (u * u).sum(axis=1), s_ball[:, -1, [1, 3]], bad)[0]


@pytest.mark.parametrize("options", [{}, {"torque_limit": 50.0}])
def test_physical_rewards_are_the_single_mjcf_models_bitwise(options):
    """300 throws (scales 10-3e4, some diverge) in batches of 300, 250 and 7 on the pool:
    ThrowEnv's rewards are those of the MJCF's single-throw models, bit for bit (what the
    packed models leave out - drawing geoms, the ball's geom without ground - changes no bit)."""
    prof = get_profile("physical", **options)
    rng = np.random.default_rng(23)
    thetas = rng.normal(size=(300, 10)) * 10.0 ** rng.uniform(1, 4.5, size=(300, 1))
    ref = _single_model_rewards(prof, thetas)
    assert 0 < (ref == DIVERGENCE_PENALTY).sum() < 100 or options  # the limit keeps all finite
    with ThrowEnv(prof, nthread=2) as env:
        for size in (300, 250, 7):
            got = np.concatenate([env.rewards(thetas[i : i + size]) for i in range(0, 300, size)])
            assert got.tobytes() == ref.tobytes()


@pytest.mark.parametrize("release_time", [0.0, 0.505, 0.5, 2.0])
def test_packed_physical_segments_equal_single_bitwise(release_time):
    """Held steps on the held model, the flight on the arm and ball models (split anywhere,
    even inside a control step), or only one of the two: the single models' bits."""
    prof = get_profile("physical", release_time=release_time)
    eng = RolloutEngine(prof, 2)
    try:
        held, n = hold.held_steps(prof), eng.n_phys
        assert held == min(n, int(np.ceil(release_time / 0.002 - 1e-6)))
        expect = ([(0, held, "held")] if held else []) + (
            [(held, n, "arm"), (held, n, "ball")] if held < n else [])
        assert eng.strategy.segments(eng) == expect
        states = _assert_packed_is_single(
            eng, np.random.default_rng(11).normal(scale=300, size=(9, 10)), (4,))
        cols = eng.layout.state
        tip = hold.flight_states(hold.held_states(states, cols), cols, eng.layout.nstate)
        np.testing.assert_array_equal(states[:, :held], tip[:, :held])  # held: on the tip
        if 0 < held < n:  # released: the flight starts at the tip, then leaves it
            assert np.abs(states[:, held:, cols.ball_q] - tip[:, held:, cols.ball_q]).max() > 0.1
    finally:
        eng.close()


def test_packed_physical_references_of_a_segment_are_a_slice_of_the_whole():
    prof = get_profile("physical")
    eng = RolloutEngine(prof, 0)
    q, qd = np.random.default_rng(5).normal(size=(2, 7, prof.n_control_steps, 2))
    held, arm, ball = (eng.pack(3, part=p) for p in ("held", "arm", "ball"))
    sub = prof.n_substeps
    whole = held.pack_references(q, qd, sub)
    for cut in (250, 253):  # on and inside a control step
        np.testing.assert_array_equal(held.pack_references(q, qd, sub, steps=slice(0, cut)),
                                      whole[:, :cut])
        np.testing.assert_array_equal(arm.pack_references(q, qd, sub, steps=slice(cut, None)),
                                      whole[:, cut:])
        assert ball.pack_references(q, qd, sub, steps=slice(cut, None)).shape == (
            3, eng.n_phys - cut, 0)
    eng.close()


def test_packed_physical_model_layout():
    prof = get_profile("physical")
    eng = RolloutEngine(prof, 2)
    assert eng.copies(7) == 7 and eng.copies(25) == 13  # two rows, one per thread, no padding
    assert eng.copies(250) == 63 and eng.copies(1000) == 63  # 4 and 16 rows
    held, arm, ball = (eng.pack(3, part=p) for p in ("held", "arm", "ball"))
    for pk, sizes in ((held, (6, 6, 12, 0, 6, 1 + 3 * 3)), (arm, (6, 6, 12, 0, 6, 1 + 3 * 2)),
                      (ball, (21, 18, 0, 0, 0, 1 + 3))):
        m = pk.model
        assert (m.nq, m.nv, m.nu, m.neq, m.nsensordata, m.nbody) == sizes
        assert [m.geom(i).name for i in range(m.ngeom)].count("ground") == 1  # one world
        assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_WARMSTART
        assert m.opt.jacobian == mujoco.mjtJacobian.mjJAC_SPARSE
    assert held.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    assert held.model.body_parentid[held.model.body("c1_ball").id] == held.model.body("c1_link2").id
    # Without ground contact a ball is its mass alone (no geom to place every step), the
    # geom's mass and inertia bit for bit; with the ground the balls collide with it only.
    single = hold.ball_spec(prof).compile()
    for pk, name in ((held, "ball"), (ball, "ball"), (ball, "c2_ball")):
        m = pk.model
        assert m.body_geomnum[m.body(name).id] == 0
        for field in ("mass", "inertia", "ipos", "iquat"):
            assert getattr(m.body(name), field).tobytes() == getattr(single.body("ball"),
                                                                     field).tobytes()
    eng_ground = RolloutEngine(get_profile("physical", ground=True), 0)
    grounded = eng_ground.pack(3, part="ball").model
    balls = [grounded.geom(p + "ball").id for p in ("", "c1_", "c2_")]
    assert (grounded.geom_conaffinity[balls] == 0).all()  # balls never collide with each other
    assert grounded.geom_conaffinity[grounded.geom("ground").id] == 1
    eng_ground.close()
    assert ball.model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER  # no contact: see hold
    rng = np.random.default_rng(3)
    states = rng.normal(size=(7, 1 + 2 + 2))
    states[:, 0] = 0.25
    packed = held.pack_state(states)
    sens = rng.normal(size=(3, 1, held.model.nsensordata))
    st, se = held.unpack(packed[:, None], sens, 7)
    np.testing.assert_array_equal(st[:, 0], states)
    np.testing.assert_array_equal(held.last_states(packed[:, None], 7), states)
    np.testing.assert_array_equal(se[:, 0], sens.reshape(9, 2)[:7])
    q, qd = rng.normal(size=(2, 7, prof.n_control_steps, 2))
    np.testing.assert_array_equal(held.pack_references(q, qd, prof.n_substeps),
                                  held.pack_controls(eng.controls(q, qd)))
    eng.close()


def test_physical_ball_peaks_skip_only_calm_rows():
    """Rows of calm flights (:func:`hold.calm_flights`) are not read for the divergence
    rule and its flags stay the rule's on all the states; a ball fast enough to diverge
    while its arm is not (tip speed 1.2e8 m/s from joint rates of 6e7 rad/s) is read."""
    prof = get_profile("physical")
    pk = PackedPhysical(prof, 3, part="ball")
    rng = np.random.default_rng(5)
    arm = np.c_[np.full(8, 0.5), rng.uniform(-3, 3, (8, 2)), rng.normal(scale=20, size=(8, 2))]
    arm[4, 2:5] = 0.0, 6e7, 0.0  # straight arm: the tip at twice the shoulder's rate
    start = hold.ball_states(arm)
    calm = hold.calm_flights(prof, start, 0.49)
    assert calm.sum() == 7 and not calm[4]
    x0 = pk.pack_state(start)
    st, _ = mujoco.rollout.rollout(pk.model, mujoco.MjData(pk.model), x0,
                                   np.zeros((pk.rows(8), 245, 0)))
    se = np.empty((pk.rows(8), 245, 0))
    skip = pk.grouped_all(calm, 8)
    np.testing.assert_array_equal(skip, [True, False, True])  # throw 4 is in row 1
    full, part = pk.peaks(st, se, 8), pk.peaks(st, se, 8, skip)
    np.testing.assert_array_equal(full[2], part[2])  # final times read as always
    for peaks in (full, part):
        bad = scoring.diverged_from_peaks(peaks[2], peaks[0], peaks[1], 0.99)
        np.testing.assert_array_equal(bad, np.arange(8) == 4)
    np.testing.assert_array_equal(part[0][3:6], full[0][3:6])  # the row read is exact
    assert (part[0][[0, 1, 2, 6, 7]] == 0).all()


@pytest.mark.parametrize("at", [2, 0])
def test_a_diverging_physical_throw_leaves_its_row_neighbours_alone(at):
    """Also as the batch's first throw, whose reset time once started every packed row."""
    with ThrowEnv("physical", nthread=2) as env:
        rng = np.random.default_rng(0)
        thetas = rng.normal(scale=300, size=(20, 10))
        reference = env.rewards(thetas[:4])
        thetas[at] = 1e300
        out = env.evaluate(thetas)
        assert env._engine.copies(20) > 1
        assert out.diverged.tolist() == [i == at for i in range(20)]
        others = [i for i in range(4) if i != at]
        np.testing.assert_array_equal(out.rewards[others], reference[others])
        assert env.evaluate(thetas[:7]).diverged.tolist() == [i == at for i in range(7)]


@pytest.mark.parametrize("at", [3, 0])
def test_a_diverging_course_throw_leaves_its_batch_alone(at):
    """The course packing too: a blown-up throw 0 once put every packed row off time."""
    with ThrowEnv("course") as env:
        thetas = np.random.default_rng(1).normal(scale=10, size=(8, 10))
        alone = np.array([env.rewards(t[None])[0] for t in thetas])
        thetas[at] = 1e12
        out = env.evaluate(thetas)
        assert out.diverged.tolist() == [i == at for i in range(8)]
        others = np.arange(8) != at
        np.testing.assert_array_equal(out.rewards[others], alone[others])


def test_the_strategies_roll_without_the_public_checks(monkeypatch):
    """RolloutEngine.roll checks its arguments for callers from outside; the strategies' own
    calls (the engine's buffers, packed shapes) take the unchecked path, with equal numbers."""
    thetas = np.random.default_rng(3).normal(0.0, 300.0, (4, 10))
    for profile in ("course", "physical"):
        before = ThrowEnv(profile, nthread=0).evaluate(thetas).rewards

        def refuse(*args, **kwargs):
            raise AssertionError("the hot path went through the checks")

        monkeypatch.setattr(RolloutEngine, "roll", refuse)
        assert np.array_equal(ThrowEnv(profile, nthread=0).evaluate(thetas).rewards, before)
        monkeypatch.undo()
