"""DMPs: the course instance, the linear fast path against the literal recursion."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robolearn import dmp
from robolearn.errors import ParameterError


def test_course_constants():
    p = dmp.COURSE_DMP
    assert p.n_joints == 2 and p.n_basis == 5 and p.n_weights == 10 and p.n_steps == 100
    assert p.beta == pytest.approx(25.0 / 4.0)
    c, h = dmp.basis(p)
    np.testing.assert_allclose(c, np.exp(-(8.0 / 3.0) * np.arange(5) / 4.0), rtol=1e-15)
    np.testing.assert_allclose(h[:4], 0.5 / (0.65 * np.diff(c) ** 2), rtol=1e-15)
    assert h[4] == h[3]
    x = dmp.phase(p)
    np.testing.assert_allclose(x, (1.0 - 8.0 / 3.0 * 0.01) ** np.arange(100), rtol=1e-12)


def test_zero_weights_stay_at_goal_equal_start():
    traj = dmp.trajectories(np.zeros((3, 10)))
    assert traj.q.shape == traj.qd.shape == traj.qdd.shape == (3, 100, 2)
    np.testing.assert_allclose(traj.q, np.broadcast_to([-np.pi, 0.0], (3, 100, 2)), atol=1e-14)
    np.testing.assert_allclose(traj.qd, 0.0, atol=1e-14)


def test_recursion_by_hand_first_steps():
    w = np.arange(10.0)
    q = dmp.integrate(w).q[0]
    c, h = dmp.basis(dmp.COURSE_DMP)
    psi = np.exp(-h * (1.0 - c) ** 2)
    f = np.array([w[:5] @ psi, w[5:] @ psi]) / psi.sum()  # x_0 = 1, g - q0 = 0, qd0 = 0
    np.testing.assert_allclose(q[1], np.array([-np.pi, 0.0]) + f * 0.01 * 0.01, rtol=1e-12)


@settings(max_examples=30, deadline=None)
@given(
    st.integers(2, 7), st.integers(1, 3), st.integers(5, 60),
    st.floats(0.1, 2.0), st.floats(5.0, 40.0), st.integers(0, 2**31 - 1),
)
def test_linear_form_equals_recursion(n_basis, n_joints, n_steps, tau, alpha, seed):
    rng = np.random.default_rng(seed)
    p = dmp.DMPParams(start=tuple(rng.normal(size=n_joints)),
                      goal=tuple(rng.normal(size=n_joints)), n_basis=n_basis,
                      n_steps=n_steps, tau=tau, alpha=alpha,
                      start_velocity=tuple(rng.normal(size=n_joints)))
    w = rng.normal(scale=200.0, size=(4, p.n_weights))
    ref = dmp.integrate(w, p)
    fast = dmp.trajectories(w, p)
    for a, b in zip(ref, fast, strict=True):
        np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9 * (1 + np.abs(a).max()))


def test_goal_attracts():
    p = dmp.DMPParams(start=(0.0,), goal=(1.0,), n_basis=3, n_steps=400)
    q = dmp.trajectories(np.zeros(3), p).q[0, :, 0]
    assert q[0] == 0.0 and abs(q[-1] - 1.0) < 1e-3
    assert np.all(np.diff(q) >= -1e-12)  # critically damped: no overshoot


def test_single_vector_and_errors():
    assert dmp.trajectories(np.ones(10)).q.shape == (1, 100, 2)
    with pytest.raises(ParameterError, match="weights"):
        dmp.trajectories(np.ones(9))
    with pytest.raises(ParameterError, match="weights"):
        dmp.trajectories(np.array([np.nan] * 10))
    with pytest.raises(ParameterError, match="n_basis"):
        dmp.DMPParams(n_basis=1)
    with pytest.raises(ParameterError, match="dt"):
        dmp.DMPParams(dt=-0.1)
    with pytest.raises(ParameterError, match="goal"):
        dmp.DMPParams(start=(0.0, 0.0), goal=(1.0,))


def test_rows_are_bitwise_independent_of_the_batch():
    rng = np.random.default_rng(11)
    w = rng.normal(scale=300.0, size=(1000, 10))
    full = dmp.trajectories(w)
    for size in (1, 7, 25, 250):
        for start in (0, 3, 611):
            part = dmp.trajectories(w[start : start + size])
            for a, b in zip(part, full, strict=True):
                np.testing.assert_array_equal(a, b[start : start + size])
    perm = rng.permutation(1000)
    np.testing.assert_array_equal(dmp.trajectories(w[perm]).q, full.q[perm])
