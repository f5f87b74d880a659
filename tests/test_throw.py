"""ThrowEnv: the course profile against an independent numpy implementation of the spec."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from robolearn.errors import ParameterError
from robolearn.throw import DIVERGENCE_PENALTY, ThrowEnv


def spec_throw(theta: np.ndarray) -> dict:
    """The course task written straight from the issue text, one episode, plain loops."""
    dt, n = 0.01, 100
    alpha, tau, alpha_z = 25.0, 1.0, 8.0 / 3.0
    beta = alpha / 4.0
    start = np.array([-np.pi, 0.0])
    goal = start.copy()
    c = np.array([np.exp(-alpha_z * k / 4.0) for k in range(5)])
    h = np.array([0.5 / (0.65 * (c[k + 1] - c[k]) ** 2) for k in range(4)] + [0.0])
    h[4] = h[3]
    w = np.asarray(theta, dtype=float)
    w1, w2 = w[0:5], w[5:10]
    q_des = np.zeros((n, 2))
    qd_des = np.zeros((n, 2))
    q_des[0] = start
    x = 1.0
    for i in range(n - 1):
        psi = np.exp(-h * (x - c) ** 2)
        f = np.array([w1 @ psi, w2 @ psi]) * x / psi.sum()
        qdd = (alpha * (beta * (goal - q_des[i]) - qd_des[i] / tau) + f) * tau**2
        qd_des[i + 1] = qd_des[i] + qdd * dt
        q_des[i + 1] = q_des[i] + qd_des[i + 1] * dt
        x = x - alpha_z * x * tau * dt

    def fk(q):
        return np.array(
            [np.sin(q[0]) + np.sin(q[0] + q[1]), np.cos(q[0]) + np.cos(q[0] + q[1])]
        )

    def jac(q):
        s1, c1 = np.sin(q[0]), np.cos(q[0])
        s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
        return np.array([[c1 + c12, c12], [-s1 - s12, -s12]])

    kp = 1400.0
    kd = 2.0 * np.sqrt(kp)
    q = np.zeros((n, 2))
    qd = np.zeros((n, 2))
    u = np.zeros((n - 1, 2))
    b = np.zeros((n, 2))
    bd = np.zeros((n, 2))
    q[0] = start
    b[0] = fk(q[0])
    for i in range(n - 1):
        u[i] = kp * (q_des[i] - q[i]) + kd * (qd_des[i] - qd[i])
        qd[i + 1] = qd[i] + u[i] * dt
        q[i + 1] = q[i] + qd[i + 1] * dt
        if i <= 50:
            b[i + 1] = fk(q[i + 1])
            bd[i + 1] = jac(q[i + 1]) @ qd[i + 1]
        else:
            b[i + 1] = b[i] + bd[i] * dt
            bd[i + 1] = bd[i] - np.array([0.0, 10.0 * dt])
    torque = 1e-4 * np.sum(u**2)
    dist = 1e4 * np.sum((np.array([2.0, 1.0]) - b[-1]) ** 2)
    return {"reward": -torque - dist, "torque": torque, "dist": dist, "q": q, "qd": qd,
            "u": u, "b": b, "bd": bd, "q_des": q_des, "qd_des": qd_des}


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
    ref = np.array([spec_throw(t)["reward"] for t in thetas])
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
