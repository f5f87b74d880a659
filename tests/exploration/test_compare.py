"""Step-based exploration: noisy MuJoCo throws, per-step scores, estimators, the comparison."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robolearn.errors import ParameterError
from robolearn.exploration import (
    LearnConfig,
    StepBasedThrow,
    episode_gradient,
    gpomdp_gradient,
    gradient_variance,
    learn,
    reinforce_gradient,
    reward_to_go,
    score_jacobian,
    step_gradient,
)
from robolearn.exploration.step_based import log_policy, mean_torque
from robolearn.io import dumps
from robolearn.throw import ThrowEnv
from robolearn.throw.env import build_model
from robolearn.throw.stepping import ThrowStepper


@pytest.fixture(scope="module")
def sb() -> StepBasedThrow:
    return StepBasedThrow("course")


@pytest.fixture(scope="module")
def env() -> ThrowEnv:
    return ThrowEnv("course")


def test_zero_noise_reproduces_throw_env_rewards(sb, env):
    rng = np.random.default_rng(0)
    thetas = rng.normal(0, 80, (20, 10))
    thetas[0] = 0.0
    batch = sb.simulate(thetas, np.zeros((20, sb.n_steps, 2)))
    ref = env.evaluate(thetas)
    np.testing.assert_allclose(batch.rewards, ref.rewards, rtol=1e-12, atol=0)
    np.testing.assert_allclose(batch.ball_final, ref.ball_final, rtol=0, atol=1e-12)
    assert batch.rewards[0] == pytest.approx(-210403.84, abs=0.01)
    # The per-step rewards sum to the return.
    np.testing.assert_allclose(batch.step_rewards.sum(axis=1), batch.rewards, rtol=1e-12)
    # sigma = 0 in sample() is the same noise-free throw.
    np.testing.assert_allclose(sb.sample(thetas[1], 0.0, 5, 3).rewards, ref.rewards[1], rtol=1e-12)


def test_zero_noise_physical_profile_matches_throw_env():
    sbp = StepBasedThrow("physical")
    thetas = np.random.default_rng(1).normal(0, 50, (3, 10))
    got = sbp.simulate(thetas, np.zeros((3, sbp.n_steps, 2))).rewards
    np.testing.assert_allclose(got, ThrowEnv("physical").rewards(thetas), rtol=1e-12)


def test_noise_acts_as_torque_on_the_pd_law(sb):
    theta = np.random.default_rng(2).normal(0, 100, 10)
    batch = sb.sample(theta, 4.0, 7, 20, record=True)
    for i in range(5):
        ubar = mean_torque(sb.profile, theta, batch.q[i], batch.qd[i])
        np.testing.assert_allclose(batch.u[i], ubar + batch.noise[i], atol=1e-9)
    assert np.std(batch.noise) == pytest.approx(4.0, rel=0.05)


def test_noisy_batch_matches_per_step_stepper(sb):
    """The batched rollout equals the step-by-step engine with PD-target offsets eps / Kp."""
    theta = np.random.default_rng(3).normal(0, 100, 10)
    batch = sb.sample(theta, 6.0, 11, 2)
    p = sb.profile
    model = build_model(p)
    for i in range(2):
        stepper = ThrowStepper(p, model, "offset", theta)
        total = 0.0
        for t in range(sb.n_steps):
            out = stepper.step(batch.noise[i, t][None] / p.kp)
            r = out.reward[0]
            assert r == pytest.approx(batch.step_rewards[i, t], rel=1e-9, abs=1e-9)
            total += r
        assert out.done[0]
        assert total == pytest.approx(batch.rewards[i], rel=1e-10)


def test_score_matches_finite_differences_of_log_density(sb):
    theta = np.random.default_rng(4).normal(0, 100, 10)
    sigma = 3.0
    batch = sb.sample(theta, sigma, 9, 2, record=True)
    scores = sb.scores(batch.noise, sigma)  # (B, T, P)
    h = 1e-4
    for i in range(2):
        def logp(th, i=i):
            return log_policy(sb.profile, th, batch.q[i], batch.qd[i], batch.u[i], sigma)

        fd = np.array([(logp(theta + h * e) - logp(theta - h * e)) / (2 * h) for e in np.eye(10)])
        np.testing.assert_allclose(scores[i].sum(axis=0), fd, rtol=1e-6, atol=1e-6)
    # Per-step scores: the Jacobian of the PD mean is Kp dq_des/dtheta + Kd dqd_des/dtheta.
    m = score_jacobian(sb.profile)
    eps = 1e-3
    from robolearn import dmp

    e0 = np.zeros(10)
    e0[2] = 1.0
    tr_p = dmp.trajectories(theta + eps * e0)
    tr_m = dmp.trajectories(theta - eps * e0)
    fd_u = (sb.profile.kp * (tr_p.q - tr_m.q) + sb.profile.kd * (tr_p.qd - tr_m.qd))[0, :99] / (2 * eps)
    np.testing.assert_allclose(m[:, :, 2], fd_u, rtol=1e-7, atol=1e-9)
    assert np.all(m[:, 0, 5:] == 0) and np.all(m[:, 1, :5] == 0)


def test_reward_to_go_and_estimators_on_small_arrays():
    r = np.array([[1.0, 2.0, 3.0], [0.0, -1.0, 5.0]])
    np.testing.assert_array_equal(reward_to_go(r), [[6.0, 5.0, 3.0], [4.0, 4.0, 5.0]])
    s = np.arange(2 * 3 * 2, dtype=float).reshape(2, 3, 2)
    # No baseline: REINFORCE = mean_i (sum_t s_it) R_i; GPOMDP = mean_i sum_t s_it G_it.
    want_r = (s[0].sum(0) * 6 + s[1].sum(0) * 4) / 2
    np.testing.assert_allclose(reinforce_gradient(s, r, "none"), want_r)
    want_g = (s[0].T @ [6.0, 5.0, 3.0] + s[1].T @ [4.0, 4.0, 5.0]) / 2
    np.testing.assert_allclose(gpomdp_gradient(s, r, "none"), want_g)
    # A constant reward per step gives zero with the mean baseline.
    np.testing.assert_allclose(gpomdp_gradient(s, np.ones((2, 3))), 0.0, atol=1e-12)
    np.testing.assert_allclose(step_gradient("gpomdp", s, r), gpomdp_gradient(s, r))


def test_step_estimators_unbiased_on_linear_quadratic_case():
    """Torque cost only: the course arm is linear, so E[R] = R_noise_free + const and the true
    gradient is the finite difference of the noise-free return (exact for a quadratic)."""
    sb0 = StepBasedThrow("course", distance_weight=0.0)
    env0 = ThrowEnv("course", distance_weight=0.0)
    theta = np.random.default_rng(5).normal(0, 50, 10)
    h = 1e-2
    eye = np.eye(10) * h
    r = env0.rewards(np.concatenate([theta + eye, theta - eye]))
    true = (r[:10] - r[10:]) / (2 * h)
    sigma, n, batches = 10.0, 100, 60
    rng = np.random.default_rng(6)
    est = {"reinforce": [], "gpomdp": []}
    noise = sigma * rng.standard_normal((batches * n, sb0.n_steps, 2))
    out = sb0.simulate(theta, noise)
    scores = sb0.scores(out.noise, sigma).reshape(batches, n, sb0.n_steps, 10)
    steps = out.step_rewards.reshape(batches, n, sb0.n_steps)
    for k in range(batches):
        for name in est:
            est[name].append(step_gradient(name, scores[k], steps[k], leave_one_out=True))
    for name, g in est.items():
        g = np.array(g)
        z = (g.mean(0) - true) / (g.std(0, ddof=1) / np.sqrt(batches))
        assert np.max(np.abs(z)) < 4.0, (name, z)
    # Reward-to-go removes the future-independent terms: lower variance than REINFORCE.
    var = {k: np.sum(np.var(np.array(v), axis=0)) for k, v in est.items()}
    assert var["gpomdp"] < 0.8 * var["reinforce"]


def test_episode_gradient_matches_policy_search_estimator():
    from robolearn.policy_search import DiagonalGaussian, likelihood_ratio_gradient

    d = DiagonalGaussian(np.ones(10), 2.0, seed=0)
    th = d.sample(30)
    ret = -np.sum(th**2, axis=1)
    np.testing.assert_allclose(episode_gradient(th, d.mu, 2.0, ret),
                               likelihood_ratio_gradient(d.grad_log_mu(th), ret, "mean"))


def test_step_and_episode_agree_at_theta_zero_within_statistics():
    """Both estimators estimate the gradient of a smoothed version of the same return; at the
    matched noise their means agree with the finite-difference gradient."""
    theta = np.zeros(10)
    ep = gradient_variance("episode", theta, 10.0, batches=40, episodes=25, seed=1)[0]
    assert ep["projection"] == pytest.approx(24 / 25, abs=4 * ep["projection_se"] + 0.02)
    assert ep["cosine"] > 0.7
    st = gradient_variance("step", theta, 5.0, batches=40, episodes=25, seed=1)
    assert [r["method"] for r in st] == ["reinforce", "gpomdp"]
    for row in st:
        assert abs(row["projection"] - 24 / 25) < 4 * row["projection_se"]
        # Step-based exploration is far noisier at equal budgets.
        assert row["relative_variance"] > 20 * ep["relative_variance"]


def test_determinism_by_seed(sb):
    a = sb.sample(np.ones(10), 2.0, 42, 4)
    b = sb.sample(np.ones(10), 2.0, np.random.default_rng(42), 4)
    np.testing.assert_array_equal(a.rewards, b.rewards)
    np.testing.assert_array_equal(a.noise, b.noise)
    c = sb.sample(np.ones(10), 2.0, 43, 4)
    assert not np.array_equal(a.rewards, c.rewards)
    cfg = LearnConfig("gpomdp", 20.0, 5.0, trials=2, iterations=3, episodes=5, seed=3)
    r1, r2 = learn(cfg), learn(cfg)
    np.testing.assert_array_equal(r1["mean_returns"], r2["mean_returns"])
    # A trial's numbers do not depend on how many trials run beside it.
    r3 = learn(LearnConfig("gpomdp", 20.0, 5.0, trials=3, iterations=3, episodes=5, seed=3))
    np.testing.assert_array_equal(r3["mean_returns"][:2], r1["mean_returns"])


def test_learning_improves_and_is_jsonable():
    res = learn(LearnConfig("episode", 100.0, 10.0, trials=2, iterations=15, episodes=10, seed=0))
    assert res["mean_returns"].shape == (2, 16)
    assert np.all(res["mean_returns"][:, -1] > 0.2 * res["mean_returns"][:, 0])  # cost drops 5x
    assert res["episodes"] == 2 * 15 * 10
    json.loads(dumps(res))


@pytest.mark.parametrize("method,sigma", [("episode", 5e7), ("reinforce", 1.85e7)])
def test_one_diverged_episode_in_25_flags_its_trial(method, sigma):
    from robolearn.throw import DIVERGENCE_PENALTY

    # noise at which, on seed 0, exactly one of the 25 throws of the first iteration
    # exceeds the divergence bound (parameter noise on the weights; torque noise)
    res = learn(LearnConfig(method, 1.0, sigma, trials=1, iterations=1, episodes=25, seed=0))
    assert res["diverged_episodes"].tolist() == [1]
    assert res["diverged"].tolist() == [True]
    # the average return hides it: (24 finite + one penalty) / 25 = -4e28 > -1e30
    assert res["returns"][0, 0] == pytest.approx(DIVERGENCE_PENALTY / 25, rel=1e-6)
    assert res["returns"][0, 0] > DIVERGENCE_PENALTY
    # below the bound nothing diverges and nothing is flagged
    calm = learn(LearnConfig(method, 1.0, sigma / 10, trials=1, iterations=1, episodes=25, seed=0))
    assert calm["diverged_episodes"].tolist() == [0] and calm["diverged"].tolist() == [False]


def test_learners_are_ask_tell_methods_with_a_normalised_step(sb):
    from robolearn.exploration.compare import EpisodeLearner, StepLearner
    from robolearn.policy_search.optimizers import SearchMethod

    env = ThrowEnv("course")
    ep = EpisodeLearner(np.zeros(10), 10.0, 8, alpha=30.0, seed=1)
    assert isinstance(ep, SearchMethod)
    th = ep.ask()
    assert th.shape == (8, 10)
    r = env.rewards(th)
    g = episode_gradient(th, np.zeros(10), 10.0, r)
    ep.tell(th, r)
    np.testing.assert_allclose(ep.mean, 30.0 * g / np.linalg.norm(g), rtol=1e-12)
    with pytest.raises(ParameterError, match="returns"):
        ep.tell(th, r[:3])
    st = StepLearner("gpomdp", np.zeros(10), 5.0, 6, sb.n_steps, alpha=20.0, seed=2)
    noise = st.ask()
    batch = sb.simulate(np.zeros((6, 10)), noise)
    scores = sb.scores(batch.noise, 5.0)
    g = step_gradient("gpomdp", scores, batch.step_rewards)
    st.tell(scores, batch.step_rewards)
    np.testing.assert_allclose(st.mean, 20.0 * g / np.linalg.norm(g), rtol=1e-12)
    # a zero gradient (all returns equal) leaves the mean where it is
    flat = EpisodeLearner(np.ones(10), 1.0, 4, alpha=5.0, seed=0)
    flat.tell(flat.ask(), np.zeros(4))
    np.testing.assert_array_equal(flat.mean, np.ones(10))


def test_error_paths(sb):
    with pytest.raises(ParameterError, match="thetas"):
        sb.simulate(np.zeros(9), np.zeros((1, 99, 2)))
    with pytest.raises(ParameterError, match="thetas"):
        sb.simulate(np.full(10, np.nan), np.zeros((1, 99, 2)))
    with pytest.raises(ParameterError, match="noise"):
        sb.simulate(np.zeros((2, 10)), np.zeros((2, 98, 2)))
    with pytest.raises(ParameterError, match="noise"):
        sb.simulate(np.zeros(10), np.full((1, 99, 2), np.inf))
    with pytest.raises(ParameterError, match="sigma"):
        sb.sample(np.zeros(10), -1.0, 0, 2)
    with pytest.raises(ParameterError, match="sigma"):
        sb.scores(np.zeros((1, 99, 2)), 0.0)
    with pytest.raises(ParameterError, match="n"):
        sb.sample(np.zeros(10), 1.0, 0, 0)
    with pytest.raises(ParameterError, match="baseline"):
        gpomdp_gradient(np.zeros((2, 3, 1)), np.zeros((2, 3)), "optimal")
    with pytest.raises(ParameterError, match="episodes"):
        reinforce_gradient(np.zeros((1, 3, 1)), np.zeros((1, 3)))
    with pytest.raises(ParameterError, match="step_rewards"):
        gpomdp_gradient(np.zeros((2, 3, 1)), np.zeros((2, 4)))
    with pytest.raises(ParameterError, match="estimator"):
        step_gradient("ppo", np.zeros((2, 3, 1)), np.zeros((2, 3)))
    with pytest.raises(ParameterError, match="method"):
        learn(LearnConfig("sarsa", 1.0, 1.0))
    with pytest.raises(ParameterError, match="alpha"):
        learn(LearnConfig("episode", 0.0, 1.0))
    with pytest.raises(ParameterError, match="episodes"):
        learn(LearnConfig("episode", 1.0, 1.0, episodes=1))
    with pytest.raises(ParameterError, match="kind"):
        gradient_variance("both", np.zeros(10), 1.0)
    with pytest.raises(ParameterError, match="batches"):
        gradient_variance("step", np.zeros(10), 1.0, batches=1)
    with pytest.raises(ParameterError, match="profile"):
        StepBasedThrow("moon")


@pytest.mark.slow
def test_reproduce_quick(tmp_path):
    from robolearn.exploration.compare import run_comparison
    from robolearn.exploration.report import report

    res = report(run_comparison(quick=True), tmp_path)
    json.loads(dumps(res))
    assert {"figures", "tables", "summary"} <= set(res)
    for fig in res["figures"]:
        png = tmp_path / fig["path"]  # absolute paths stay as they are
        assert png.suffix == ".png" and png.is_file() and png.with_suffix(".pdf").is_file()
    assert res["final_mean_return"]["episode"]["mean"] > res["final_mean_return"]["reinforce"]["mean"]
