"""ThrowEnv: the course profile against an independent numpy implementation of the spec."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from robolearn.errors import ParameterError
from robolearn.throw import DIVERGENCE_PENALTY, ThrowEnv
from robolearn.throw.reference import course_throw


def spec_throw(theta: np.ndarray) -> dict:
    """One episode of the numpy implementation of the course spec (the benchmark's baseline)."""
    out = course_throw(np.asarray(theta, dtype=float)[None])
    return {k: (float(v[0]) if v.ndim == 1 else v[0]) for k, v in out.items()}


@pytest.fixture(scope="module")
def course() -> ThrowEnv:
    return ThrowEnv("course")


def test_theta_zero_reference(course):
    assert course.reward(np.zeros(10)) == pytest.approx(-210403.84, abs=1e-6)
    assert course.getReward(np.zeros(10)) == course.reward(np.zeros(10))
    assert spec_throw(np.zeros(10))["reward"] == pytest.approx(-210403.84, abs=1e-6)


@settings(max_examples=25, deadline=None)
@given(arrays(np.float64, 10, elements=st.floats(-2000, 2000)))
def test_course_matches_spec(theta):
    env = _shared_course()
    ref = spec_throw(theta)["reward"]
    assert env.reward(theta) == pytest.approx(ref, rel=1e-6)


_ENV: list[ThrowEnv] = []


def _shared_course() -> ThrowEnv:
    if not _ENV:
        _ENV.append(ThrowEnv("course"))
    return _ENV[0]


def test_batch_equals_single_and_spec(course):
    rng = np.random.default_rng(3)
    thetas = rng.normal(scale=500.0, size=(40, 10))
    batch = course.evaluate(thetas)
    single = np.array([course.reward(t) for t in thetas])
    ref = course_throw(thetas)["reward"]
    np.testing.assert_allclose(ref, [spec_throw(t)["reward"] for t in thetas], rtol=1e-14)
    np.testing.assert_allclose(batch.rewards, single, rtol=1e-12)
    np.testing.assert_allclose(batch.rewards, ref, rtol=1e-6)
    np.testing.assert_allclose(
        batch.torque_cost[:5], [spec_throw(t)["torque"] for t in thetas[:5]], rtol=1e-6
    )
    np.testing.assert_allclose(
        batch.distance_cost[:5], [spec_throw(t)["dist"] for t in thetas[:5]], rtol=1e-6
    )
    assert not batch.diverged.any()
    np.testing.assert_allclose(batch.rewards, -batch.torque_cost - batch.distance_cost)


def test_batched_rewards_match_the_numpy_spec_to_1e12(course):
    thetas = np.random.default_rng(21).normal(scale=500.0, size=(300, 10))
    thetas[0] = 0.0
    ref = course_throw(thetas)
    out = course.evaluate(thetas)
    np.testing.assert_allclose(out.rewards, ref["reward"], rtol=1e-12)
    np.testing.assert_allclose(out.torque_cost, ref["torque"], rtol=1e-11, atol=1e-9)
    np.testing.assert_allclose(out.ball_final, ref["b"][:, -1], rtol=0, atol=1e-11)


def test_rollout_trajectory_matches_spec(course):
    theta = np.random.default_rng(7).normal(scale=400.0, size=10)
    ref = spec_throw(theta)
    r = course.rollout(theta)
    assert r.time.shape == (100,) and r.q.shape == (100, 2) and r.u.shape == (99, 2)
    np.testing.assert_allclose(r.q, ref["q"], atol=1e-9)
    np.testing.assert_allclose(r.qd, ref["qd"], atol=1e-8)
    np.testing.assert_allclose(r.u, ref["u"], rtol=1e-8, atol=1e-7)
    np.testing.assert_allclose(r.q_des, ref["q_des"], atol=1e-10)
    np.testing.assert_allclose(r.ball_pos, ref["b"], atol=1e-9)
    np.testing.assert_allclose(r.ball_vel, ref["bd"], atol=1e-8)
    assert r.reward == pytest.approx(ref["reward"], rel=1e-9)
    np.testing.assert_allclose(r.ball_final, ref["b"][-1], atol=1e-9)
    assert r.release_index == 51 and not r.diverged


@pytest.mark.parametrize(
    "bad",
    [np.zeros(9), np.zeros((2, 5)), np.array([np.nan] + [0.0] * 9), np.full(10, np.inf)],
)
def test_bad_theta(course, bad):
    with pytest.raises(ParameterError, match="theta"):
        course.reward(bad)


@pytest.mark.parametrize("bad", [np.zeros((3, 9)), np.zeros(10), np.zeros((0, 10))])
def test_bad_thetas(course, bad):
    with pytest.raises(ParameterError, match="thetas"):
        course.rewards(bad)


def test_bad_profile():
    with pytest.raises(ParameterError, match="profile"):
        ThrowEnv("nope")
    with pytest.raises(ParameterError, match="profile"):
        ThrowEnv("course", torque_limit=10.0)


def test_divergence_flagged_not_nan(course):
    thetas = np.zeros((3, 10))
    thetas[1] = 1e300  # finite input, overflowing physics
    out = course.evaluate(thetas)
    assert out.diverged.tolist() == [False, True, False]
    assert out.rewards[1] == DIVERGENCE_PENALTY
    assert np.isfinite(out.rewards).all()
    assert out.rewards[0] == pytest.approx(-210403.84)


@pytest.mark.parametrize("profile, sizes", [("course", (1, 7, 25, 250, 1000)),
                                            ("physical", (1, 7, 25, 250))])
def test_reward_depends_only_on_its_own_theta_bitwise(profile, sizes):
    """Batch size, position and order do not change a single bit of any reward."""
    env = ThrowEnv(profile, nthread=2)
    n = sizes[-1]
    thetas = np.random.default_rng(12).normal(scale=300.0, size=(n, 10))
    thetas[5] = 1e300  # a diverged neighbour must not matter either
    ref = env.rewards(thetas)
    for size in sizes[:-1]:
        picks = range(0, n, size) if size > 1 else range(0, n, max(1, n // 30))
        for start in picks:
            got = env.rewards(thetas[start : start + size])
            np.testing.assert_array_equal(got, ref[start : start + size])
    perm = np.random.default_rng(1).permutation(n)
    np.testing.assert_array_equal(env.rewards(thetas[perm]), ref[perm])
    np.testing.assert_array_equal(ThrowEnv(profile, nthread=0).rewards(thetas[:25]), ref[:25])
