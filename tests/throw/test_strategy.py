"""The profile strategies own what the profiles do differently (robolearn.throw.strategy)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import robolearn.throw as throw_pkg
from robolearn.throw import RolloutEngine, get_profile
from robolearn.throw.model import ThrowLayout, build_model, initial_state
from robolearn.throw.packed import PackedModel, PackedPhysical
from robolearn.throw.strategy import CourseStrategy, PhysicalStrategy, strategy_of


def test_each_profile_has_its_strategy():
    course, physical = get_profile("course"), get_profile("physical")
    assert isinstance(strategy_of(course), CourseStrategy)
    assert isinstance(strategy_of(get_profile("physical", ground=True)), PhysicalStrategy)
    eng = RolloutEngine(course, 0)
    assert isinstance(eng.pack(9), PackedModel) and eng.pack(9) is eng.pack(9)  # cached
    assert (eng.strategy.max_copies, eng.strategy.copies_step) == (128, 8)
    eng.close()
    eng = RolloutEngine(physical, 0)
    assert isinstance(eng.pack(3, part="ball"), PackedPhysical)
    assert (eng.strategy.max_copies, eng.strategy.copies_step) == (64, 1)
    eng.close()


def test_release_rules_and_reported_balls():
    course, physical = get_profile("course"), get_profile("physical")
    c, p = strategy_of(course), strategy_of(physical)
    assert [c.released(course, i, 0.0) for i in (49, 50, 51)] == [False, True, True]
    assert [p.released(physical, 0, t) for t in (0.49, 0.5)] == [False, True]
    q = np.tile([-np.pi, 0.0], (100, 1))
    ball = np.zeros((100, 2))
    assert c.rollout_ball(course, q, q, ball, ball, 0.01)[2] == 51
    assert p.rollout_ball(physical, q, q, ball, ball, 0.002)[2] == 50
    # the course's hand-over puts the ball on the end effector, one gravity step ahead
    m = build_model(course)
    lay = ThrowLayout.of(m)
    x = initial_state(m, course, lay)[None].copy()
    x[:, lay.state.arm_q], x[:, lay.state.arm_v] = (0.3, -0.2), (1.0, 2.0)
    after = c.release(course, x, lay.state, m.opt.timestep)
    pos, vel = c.ball(course, after, lay.state, np.array([True]))
    held_pos, held_vel = c.ball(course, x, lay.state, np.array([False]))
    np.testing.assert_allclose(pos, held_pos, atol=1e-15)
    np.testing.assert_allclose(vel, held_vel, atol=1e-15)
    assert p.release(physical, x, lay.state, 0.002) is x  # the engine's model switch did it


def test_profile_branches_live_in_the_strategies():
    """The engine, the env, the stepper and the vector step engine ask the strategy."""
    root = Path(throw_pkg.__file__).parent
    for name in ("_engine.py", "env.py", "stepping.py", "hold.py", "simulation.py"):
        assert "exact_course" not in (root / name).read_text(), name
