"""REPS, MORE, PoWER, PGPE and the course's sigma update (issues 29, 30): closed forms,
bounds, improvement, seeded and resumed runs, the CLI, and the registry that holds them."""

from __future__ import annotations

import inspect
import json
import math
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robolearn.errors import ParameterError
from robolearn.policy_search import distribution as dist
from robolearn.policy_search.config import METHODS, RunConfig
from robolearn.policy_search.methods.more import MORE, fit_quadratic, more_step
from robolearn.policy_search.methods.pgpe import symmetric_gradient
from robolearn.policy_search.methods.power import PoWER, power_update
from robolearn.policy_search.methods.reps import REPS, reps_dual, reps_temperature, reps_weights
from robolearn.policy_search.objectives import Quadratic
from robolearn.policy_search.optimizers import make_method
from robolearn.policy_search.plots import run_label
from robolearn.policy_search.registry import methods
from robolearn.policy_search.runner import run_experiment

from ._runs import interrupted

NEW = ("reps", "more", "power", "pgpe", "pg-course")


def test_the_new_methods_are_registered_with_their_declared_defaults():
    assert set(NEW) <= set(METHODS) and tuple(methods()) == METHODS
    for name in NEW:
        cls = methods()[name]
        sig = inspect.signature(cls.__init__).parameters
        for f in fields(cls.Config):
            assert sig[f.name].default == f.default  # the signature is the config's
        label = run_label(RunConfig(method=name).to_dict())
        assert label == cls.Config().label() and "CMA" not in label


# ---------------------------------------------------------------- REPS


def test_reps_dual_and_temperature_on_a_hand_solvable_case():
    # two returns 0 and -1: the weights are (p, 1 - p) with p = 1 / (1 + exp(-1/eta)).
    # For p = 0.9: KL(weights || uniform) = 0.9 ln 1.8 + 0.1 ln 0.2 = epsilon,
    # eta = 1 / ln 9, and the dual is g(eta) = eta (epsilon - ln(2 p)).
    p = 0.9
    eps = p * math.log(2 * p) + (1 - p) * math.log(2 * (1 - p))
    r = np.array([0.0, -1.0])
    eta = reps_temperature(r, eps)
    assert eta == pytest.approx(1.0 / math.log(9.0), rel=1e-10)
    assert reps_dual(eta, r, eps) == pytest.approx(eta * (eps - math.log(2 * p)), rel=1e-12)
    # the temperature minimises the dual
    assert reps_dual(eta, r, eps) < min(reps_dual(eta * 1.01, r, eps), reps_dual(eta / 1.01, r, eps))
    np.testing.assert_allclose(reps_weights(r, eps), [p, 1 - p], rtol=1e-10)
    # scale and offset of the returns: eta scales, the weights do not change
    assert reps_temperature(1e5 * r - 2e5, eps) == pytest.approx(1e5 * eta, rel=1e-10)
    np.testing.assert_allclose(reps_weights(1e5 * r - 2e5, eps), [p, 1 - p], rtol=1e-9)
    # a bound wider than log N puts every weight on the best sample
    np.testing.assert_allclose(reps_weights(r, 1.0), [1.0, 0.0], atol=1e-300)


@given(st.lists(st.floats(-1e6, 0.0), min_size=3, max_size=40, unique=True),
       st.floats(0.01, 1.0))
@settings(max_examples=60, deadline=None)
def test_reps_weights_meet_the_kl_bound(returns, eps):
    r = np.array(returns)
    w = reps_weights(r, eps)
    kl = float(np.sum(w[w > 0] * np.log(w[w > 0] * r.size)))
    if eps < math.log(r.size):
        assert kl == pytest.approx(eps, abs=1e-7)
    else:
        assert kl <= eps + 1e-9


def test_reps_update_is_weighted_ml_and_respects_its_bound():
    m = REPS(np.zeros(3), 2.0, samples=12, seed=3, centre="new", spread_floor=0.0,
             epsilon=0.4)
    th = m.ask()
    r = -np.sum((th - 1.0) ** 2, axis=1)
    w = reps_weights(r, 0.4)
    m.tell(th, r)
    mu = w @ th
    np.testing.assert_allclose(m.mean, mu, rtol=1e-12)
    np.testing.assert_allclose(m.dist.cov, ((th - mu) * w[:, None]).T @ (th - mu), rtol=1e-10)
    assert np.sum(w * np.log(w * 12)) == pytest.approx(0.4, abs=1e-9)
    with pytest.raises(ParameterError, match="covariance"):
        RunConfig(method="reps", covariance="banded")


# ---------------------------------------------------------------- MORE


def test_more_fits_an_exact_quadratic_and_steps_to_its_optimum():
    rng = np.random.default_rng(0)
    a_true = -np.array([[2.0, 0.5], [0.5, 1.0]])
    a_vec = np.array([1.0, -3.0])
    z = rng.standard_normal((12, 2))
    r = np.einsum("ni,ij,nj->n", z, a_true, z) + z @ a_vec + 4.0
    a_fit, v_fit, c_fit = fit_quadratic(z, r, ridge=0.0)
    np.testing.assert_allclose(a_fit, a_true, atol=1e-10)
    np.testing.assert_allclose(v_fit, a_vec, atol=1e-10)
    assert c_fit == pytest.approx(4.0)
    # with a bound that does not bind the step lands on the maximiser -A^-1 a / 2
    mu, cov, eta, omega = more_step(a_true, a_vec, 1e3, 0.5)
    np.testing.assert_allclose(mu, -0.5 * np.linalg.solve(a_true, a_vec), rtol=1e-9)
    assert eta < 1e-9 and omega > 0  # the KL bound is slack, the entropy bound binds
    assert dist.entropy_full(cov) == pytest.approx(dist.entropy_full(np.eye(2)) - 0.5, abs=1e-9)
    # a binding bound: KL = epsilon exactly (to the bisection's tolerance)
    mu, cov, _, _ = more_step(a_true, a_vec, 0.1, 0.5)
    assert dist.kl_full(mu, cov, np.zeros(2), np.eye(2)) == pytest.approx(0.1, rel=1e-9)


def test_more_reaches_the_exact_optimum_and_keeps_its_bounds():
    """On a 3-D quadratic MORE's mean is at the optimum to 1e-6 after 12 iterations
    (KL bound 1, entropy bound gamma 0.9 from H_0 = -10), and both bounds hold at
    every step."""
    center = np.array([3.0, -2.0, 1.0])
    q = Quadratic(center=center, scale=[1.0, 4.0, 0.5])
    m = MORE(np.zeros(3), 1.0, samples=20, seed=0, epsilon=1.0, gamma=0.9,
             entropy_floor=-10.0, reuse=1, ridge=0.0)
    for it in range(12):
        mu, cov = m.mean.copy(), m.dist.cov.copy()
        th = m.ask()
        m.tell(th, q(th))
        kl = dist.kl_full(m.mean, m.dist.cov, mu, cov)
        h_old, h_new = dist.entropy_full(cov), dist.entropy_full(m.dist.cov)
        assert kl <= 1.0 * (1 + 1e-9), it
        assert h_new >= 0.9 * (h_old + 10.0) - 10.0 - 1e-9, it
    np.testing.assert_allclose(m.mean, center, atol=1e-6)


# ---------------------------------------------------------------- PoWER


def test_power_update_is_its_formula_on_a_fixed_sample():
    m = PoWER(np.array([1.0, -1.0]), [2.0, 0.5], samples=4, seed=0, elite=3,
              temperature=2.0, spread_floor=0.0)
    th = np.array([[1.5, -1.0], [3.0, 0.0], [0.0, -2.0], [2.0, -0.5]])
    r = np.array([-4.0, -1.0, -9.0, -2.0])
    m.tell(th, r)
    best = th[[1, 3, 0]]  # the three best returns: -1, -2, -4
    rb = np.array([-1.0, -2.0, -4.0])
    w = np.exp(2.0 * (rb - rb.max()) / (rb.max() - rb.min()))
    w /= w.sum()
    dev = best - np.array([1.0, -1.0])
    np.testing.assert_allclose(m.mean, np.array([1.0, -1.0]) + w @ dev, rtol=1e-14)
    np.testing.assert_allclose(m.sigma, np.sqrt(w @ dev**2), rtol=1e-14)
    mu, var = power_update(np.array([1.0, -1.0]), best, w * 7.0)  # weights need not sum to 1
    np.testing.assert_allclose(mu, m.mean, rtol=1e-14)
    np.testing.assert_allclose(np.sqrt(var), m.sigma, rtol=1e-14)
    # the buffer is reused: a worse batch leaves the elite (and so the mean's target) alone
    m.tell(th - 50.0, r - 100.0)
    np.testing.assert_array_equal(m._elite_returns, rb)


# ---------------------------------------------------------------- PGPE


@given(st.lists(st.floats(-5, 5), min_size=3, max_size=3), st.floats(0.2, 5.0),
       st.integers(0, 2**32 - 1))
@settings(max_examples=25, deadline=None)
def test_pgpe_symmetric_gradient_is_unbiased_on_a_linear_objective(c, sigma, seed):
    c = np.array(c)
    rng = np.random.default_rng(seed)
    n = 4000
    eps = rng.standard_normal((n, 3)) * sigma
    mu = np.array([1.0, -2.0, 0.5])
    rp, rm = (mu + eps) @ c + 7.0, (mu - eps) @ c + 7.0
    # per-pair estimates, so that their standard error bounds the deviation
    g_mu = eps * ((rp - rm) / 2)[:, None] / sigma**2
    g_sig = ((rp + rm) / 2 - (mu @ c + 7.0))[:, None] * (eps**2 - sigma**2) / sigma**3
    se_mu = g_mu.std(axis=0, ddof=1) / math.sqrt(n) + 1e-12
    assert np.all(np.abs(g_mu.mean(axis=0) - c) <= 5 * se_mu)  # E = c = dJ/dmu
    np.testing.assert_allclose(g_sig, 0.0, atol=1e-9)  # dJ/dsigma = 0, exactly per pair
    gm, gs = symmetric_gradient(eps, rp, rm, np.full(3, sigma), mu @ c + 7.0)
    np.testing.assert_allclose(gm, g_mu.mean(axis=0), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(gs, 0.0, atol=1e-9)


def test_pgpe_asks_symmetric_pairs_and_the_mean():
    m = make_method("pgpe", dim=2, samples=5, sigma0=1.0, seed=0)
    th = m.ask()
    np.testing.assert_allclose(th[:2] + th[2:4], np.tile(2 * m.mean, (2, 1)))
    np.testing.assert_array_equal(th[4], m.mean)
    with pytest.raises(ParameterError, match="samples"):
        RunConfig(method="pgpe", samples=1)


# ---------------------------------------------------------------- course's sigma update


def test_course_sigma_update_is_the_course_formula_step_by_step():
    """Sigma <- Sigma + alpha Sigma / N, floor 1: x(1 + alpha/N) per iteration, whatever
    the returns; x4.9 over 100 iterations at alpha 0.4, N 25 (sigma 10 -> 22.1)."""
    m = make_method("pg-course", dim=3, samples=25, alpha=0.4, sigma0=10.0, seed=1)
    q = Quadratic(center=np.full(3, 5.0))
    var0 = 100.0
    for it in range(100):
        mu, sig = m.mean.copy(), m.sigma.copy()
        th = m.ask()
        r = q(th)
        m.tell(th, r)
        grad = np.sum((th - mu) / sig**2 * (r - r.mean())[:, None], axis=0)
        np.testing.assert_allclose(m.mean, mu + 0.4 * grad / 25, rtol=1e-12)
        np.testing.assert_allclose(m.sigma**2, sig**2 + 0.4 * sig**2 / 25, rtol=1e-12)
        np.testing.assert_allclose(m.sigma**2, var0 * (1 + 0.4 / 25) ** (it + 1), rtol=1e-10)
    assert m.sigma[0] ** 2 / var0 == pytest.approx(4.9, abs=0.05)
    assert m.sigma[0] == pytest.approx(22.1, abs=0.05)
    floor = make_method("pg-course", dim=2, samples=4, alpha=0.4, sigma0=0.5, seed=0)
    th = floor.ask()
    floor.tell(th, -np.sum(th**2, axis=1))
    np.testing.assert_array_equal(floor.sigma, [1.0, 1.0])  # the diagonal floor of 1


# ---------------------------------------------------------------- every method

QUAD = Quadratic(center=np.full(4, 3.0), scale=1.0)


@pytest.mark.parametrize("method", NEW)
def test_every_new_method_improves_the_quadratic(method):
    kw = {"pg-course": {"alpha": 0.05}}.get(method, {})
    m = make_method(method, dim=4, samples=20, sigma0=1.0, seed=1, **kw)
    start = np.linalg.norm(m.mean - 3.0)
    for _ in range(60):
        th = m.ask()
        m.tell(th, QUAD(th))
    assert np.linalg.norm(m.mean - 3.0) < 0.25 * start


@pytest.mark.parametrize("method", ["reps", "more", "power", "pgpe"])
def test_every_new_method_improves_the_course_throw(method):
    s = run_experiment(RunConfig(method=method, trials=2, iterations=25), None)
    curve = s["arrays"]["mean_returns"].mean(axis=0)
    assert not s["diverged"] and curve[-1] > 10 * curve[0]  # -2e5 -> above -2e4


@pytest.mark.parametrize("method", NEW)
def test_new_methods_resume_bitwise_and_run_alike_with_workers(tmp_path, method):
    cfg = RunConfig(method=method, trials=2, iterations=6, samples=8, sigma0=1.0)
    full = run_experiment(cfg, tmp_path / "full", objective=QUAD)
    interrupted(tmp_path / "cut", cfg, QUAD, at=3)
    resumed = run_experiment(cfg, tmp_path / "cut", objective=QUAD, resume=True)
    a, b = np.load(tmp_path / "full" / "results.npz"), np.load(tmp_path / "cut" / "results.npz")
    for k in a.files:
        np.testing.assert_array_equal(a[k], b[k])
    assert resumed["final_mean_return"] == full["final_mean_return"]
    stored = json.loads((tmp_path / "full" / "config.json").read_text())
    assert stored["method"] == method and RunConfig.from_dict(stored) == cfg.__class__(
        **(cfg.to_dict() | {"objective": stored["objective"]}))
    again = run_experiment(cfg, None, objective=QUAD)
    np.testing.assert_array_equal(again["arrays"]["mean_returns"], a["mean_returns"])


def test_new_methods_with_a_process_pool_match_serial():
    cfgs = [RunConfig(method=m, trials=2, iterations=3, samples=6, sigma0=1.0) for m in NEW]
    from robolearn.policy_search.runner import run_many

    serial = run_many(cfgs, objective=QUAD)
    pool = run_many(cfgs, objective=QUAD, workers=2)
    for s, p in zip(serial, pool, strict=True):
        np.testing.assert_array_equal(s["arrays"]["mean_returns"], p["arrays"]["mean_returns"])
        np.testing.assert_array_equal(s["arrays"]["sigma"], p["arrays"]["sigma"])


def test_cli_runs_reps_and_refuses_options_of_other_methods(tmp_path, capsys):
    from robolearn.cli import main

    out = tmp_path / "r"
    assert main(["search", "run", "--method", "reps", "--epsilon", "0.3", "--trials", "1",
                 "--iterations", "3", "--out", str(out), "-q", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["method"] == "reps"
    assert json.loads((out / "config.json").read_text())["epsilon"] == 0.3
    rc = main(["search", "run", "--method", "more", "--elite", "5", "--out",
               str(tmp_path / "m"), "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and "elite: does not apply to method more (only to power)" in err
    rc = main(["search", "run", "--method", "power", "--no-learn-sigma", "--spread-floor",
               "0.5", "--out", str(tmp_path / "p"), "-q"])
    assert rc == 2 and "applies only with --learn-sigma" in capsys.readouterr().err
