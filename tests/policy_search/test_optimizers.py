"""Policy search: gradients, estimators, methods, runner (resume, parallel, Dask), CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from robolearn.cli import main
from robolearn.errors import ParameterError
from robolearn.policy_search import distribution as dist
from robolearn.policy_search.config import RunConfig
from robolearn.policy_search.gradients import baseline_values, likelihood_ratio_gradient
from robolearn.policy_search.objectives import Quadratic
from robolearn.policy_search.optimizers import make_method
from robolearn.policy_search.runner import run_experiment
from robolearn.stats import confidence_interval

RNG = np.random.default_rng(12345)
MU = RNG.normal(size=4)
SIGMA = RNG.uniform(0.5, 2.0, size=4)
THETAS = MU + SIGMA * RNG.normal(size=(3, 4))


def _fd(f, x, h=1e-6):
    g = np.zeros_like(x)
    for k in range(x.size):
        e = np.zeros_like(x)
        e[k] = h
        g[k] = (f(x + e) - f(x - e)) / (2 * h)
    return g


# ---------------------------------------------------------------- distribution


def test_log_likelihood_matches_scipy():
    from scipy.stats import multivariate_normal

    ref = multivariate_normal(MU, np.diag(SIGMA**2)).logpdf(THETAS)
    np.testing.assert_allclose(dist.log_likelihood(THETAS, MU, SIGMA), ref, rtol=1e-12)


def test_grad_mu_matches_finite_differences():
    g = dist.grad_log_mu(THETAS, MU, SIGMA)
    for i, th in enumerate(THETAS):
        fd = _fd(lambda m, th=th: dist.log_likelihood(th[None], m, SIGMA)[0], MU.copy())
        np.testing.assert_allclose(g[i], fd, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("param", ["variance", "std", "log_std"])
def test_grad_spread_matches_finite_differences(param):
    to_sigma = {"variance": np.sqrt, "std": lambda s: s, "log_std": np.exp}[param]
    from_sigma = {"variance": np.square, "std": lambda s: s, "log_std": np.log}[param]
    g = dist.grad_log_spread(THETAS, MU, SIGMA, param)
    for i, th in enumerate(THETAS):
        fd = _fd(lambda p, th=th: dist.log_likelihood(th[None], MU, to_sigma(p))[0],
                 from_sigma(SIGMA).copy())
        np.testing.assert_allclose(g[i], fd, rtol=1e-6, atol=1e-8)


def test_full_covariance_gradient_matches_finite_differences():
    from scipy.stats import multivariate_normal

    a = RNG.normal(size=(3, 3))
    cov = a @ a.T + 3 * np.eye(3)
    mu, th = RNG.normal(size=3), RNG.normal(size=3)
    g = dist.grad_log_full_covariance(th, mu, cov)
    fd = np.zeros((3, 3))
    h = 1e-6
    for i in range(3):
        for j in range(3):
            e = np.zeros((3, 3))
            e[i, j] = h  # entries treated independently (non-symmetric perturbation)
            fd[i, j] = (multivariate_normal(mu, cov + e, allow_singular=True).logpdf(th)
                        - multivariate_normal(mu, cov - e, allow_singular=True).logpdf(th)) / (2 * h)
    # logpdf symmetrises its argument, so compare with the symmetric part
    np.testing.assert_allclose(0.5 * (g + g.T), 0.5 * (fd + fd.T), rtol=1e-5, atol=1e-8)
    np.testing.assert_allclose(np.diag(g), dist.grad_log_spread(th[None], mu, np.sqrt(np.diag(
        cov)), "variance")[0] if np.allclose(cov, np.diag(np.diag(cov))) else np.diag(g))


@pytest.mark.parametrize("param", ["variance", "std", "log_std"])
def test_fisher_closed_form_equals_score_covariance(param):
    rng = np.random.default_rng(7)
    th = MU + SIGMA * rng.standard_normal((200_000, 4))
    s = np.hstack([dist.grad_log_mu(th, MU, SIGMA), dist.grad_log_spread(th, MU, SIGMA, param)])
    emp = s.T @ s / len(s)
    f = dist.fisher_diagonal(SIGMA, param)
    np.testing.assert_allclose(np.diag(emp), f, rtol=0.03)
    off = emp - np.diag(np.diag(emp))
    assert np.max(np.abs(off) / np.sqrt(np.outer(f, f))) < 0.03


def test_kl_closed_form_and_sampling_is_seeded():
    assert dist.kl_diagonal(MU, SIGMA, MU, SIGMA) == 0.0
    kl = dist.kl_diagonal(np.zeros(1), np.ones(1), np.ones(1), 2 * np.ones(1))
    assert kl == pytest.approx(np.log(2) + (1 + 1) / 8 - 0.5)
    a = dist.DiagonalGaussian(MU, SIGMA, seed=3).sample(5)
    b = dist.DiagonalGaussian(MU, SIGMA, seed=3).sample(5)
    np.testing.assert_array_equal(a, b)
    with pytest.raises(ParameterError, match="sigma"):
        dist.DiagonalGaussian(MU, -1.0)


# ---------------------------------------------------------------- estimators


def _estimates(baseline, loo, n=10, reps=4000, seed=0):
    q = Quadratic(center=[1.0, -2.0, 0.5], scale=[1.0, 0.5, 2.0], offset=3.0)
    mu, sigma = np.array([0.3, 0.2, -0.4]), np.array([0.8, 1.2, 0.6])
    rng = np.random.default_rng(seed)
    th = mu + sigma * rng.standard_normal((reps, n, 3))
    r = q(th.reshape(-1, 3)).reshape(reps, n)
    est = []
    for k in range(reps):
        s = np.hstack([dist.grad_log_mu(th[k], mu, sigma),
                       dist.grad_log_spread(th[k], mu, sigma, "std")])
        est.append(likelihood_ratio_gradient(s, r[k], baseline, leave_one_out=loo))
    est = np.array(est)
    true = np.concatenate(q.true_gradient(mu, sigma))
    return est, true


@pytest.mark.parametrize(("baseline", "loo"), [("none", False), ("mean", True), ("optimal", True)])
def test_estimators_unbiased_on_quadratic(baseline, loo):
    est, true = _estimates(baseline, loo)
    se = est.std(axis=0, ddof=1) / np.sqrt(len(est))
    z = (est.mean(axis=0) - true) / se
    assert np.all(np.abs(z) < 4.0), z


def test_course_mean_baseline_has_known_shrinkage_and_lower_variance():
    n = 10
    est, true = _estimates("mean", False, n=n)
    se = est.std(axis=0, ddof=1) / np.sqrt(len(est))
    # E[1/N sum s_i (R_i - mean R)] = (N - 1)/N grad J exactly
    assert np.all(np.abs((est.mean(axis=0) - (n - 1) / n * true) / se) < 4.0)
    none, _ = _estimates("none", False, n=n)
    opt, _ = _estimates("optimal", True, n=n)
    assert np.all(est.var(axis=0) < none.var(axis=0))
    assert np.sum(opt.var(axis=0)) < np.sum(none.var(axis=0))


def test_baseline_values_closed_form():
    s = np.array([[1.0, 2.0], [3.0, 0.0], [0.0, 1.0]])
    r = np.array([1.0, 2.0, 4.0])
    b = baseline_values(s, r, "optimal")
    np.testing.assert_allclose(b[0], [(1 * 1 + 9 * 2) / 10, (4 * 1 + 1 * 4) / 5])
    np.testing.assert_allclose(baseline_values(s, r, "mean", leave_one_out=True)[:, 0], [3, 2.5, 1.5])
    with pytest.raises(ParameterError, match="samples"):
        likelihood_ratio_gradient(s[:1], r[:1], "mean")
    with pytest.raises(ParameterError, match="baseline"):
        likelihood_ratio_gradient(s, r, "median")


# ---------------------------------------------------------------- methods


def test_policy_gradient_update_is_the_course_formula():
    m = make_method("pg", dim=3, samples=5, alpha=0.1, baseline="mean", sigma0=2.0, seed=4)
    th = m.ask()
    r = -np.sum(th**2, axis=1)
    mu0 = m.mean.copy()
    m.tell(th, r)
    grad = np.sum((th - mu0) / 4.0 * (r - r.mean())[:, None], axis=0)
    np.testing.assert_allclose(m.mean, mu0 + 0.1 * grad / 5)


@pytest.mark.parametrize("method", ["pg", "natural", "em", "cma"])
def test_every_method_improves_a_quadratic(method):
    q = Quadratic(center=np.full(4, 3.0), scale=1.0)
    kw = {"alpha": 0.05, "learn_sigma": method != "em", "epsilon": 0.5}
    m = make_method(method, dim=4, samples=20, sigma0=1.0, seed=1, **kw)
    for _ in range(60):
        th = m.ask()
        m.tell(th, q(th))
    assert np.linalg.norm(m.mean - 3.0) < 0.5


def test_natural_gradient_respects_kl_bound():
    m = make_method("natural", dim=3, samples=10, epsilon=0.05, learn_sigma=True, seed=2)
    q = Quadratic(center=np.full(3, 50.0))
    for _ in range(5):
        mu, sig = m.mean.copy(), m.sigma.copy()
        th = m.ask()
        m.tell(th, q(th))
        assert dist.kl_diagonal(m.mean, m.sigma, mu, sig) <= 0.05 * (1 + 1e-9)
        assert dist.kl_diagonal(m.mean, m.sigma, mu, sig) > 0.01


def test_learned_sigma_respects_lower_bound_and_em_weights():
    m = make_method("pg", dim=2, samples=10, alpha=0.01, learn_sigma=True, sigma_min=0.5,
                    alpha_sigma=1.0, sigma0=1.0, seed=0)
    q = Quadratic(center=np.zeros(2), scale=10.0)
    for _ in range(50):
        th = m.ask()
        m.tell(th, q(th))
    assert np.all(m.sigma >= 0.5) and np.any(m.sigma < 1.0)
    em = make_method("em", dim=2, samples=3, temperature=7.0, seed=0)
    w = em.weights(np.array([0.0, -1.0, -0.5]))
    np.testing.assert_allclose(w, np.exp([0.0, -7.0, -3.5]) / np.exp([0.0, -7.0, -3.5]).sum())


def test_cma_does_not_touch_global_rng():
    np.random.seed(0)  # noqa: NPY002 - checking that cma leaves it alone
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    m = make_method("cma", dim=3, samples=6, seed=5)
    th = m.ask()
    m.tell(th, -np.sum(th**2, axis=1))
    np.testing.assert_array_equal(np.random.get_state()[1], before)  # noqa: NPY002


# ---------------------------------------------------------------- runner

QUAD = Quadratic(center=[2.0, -1.0, 0.5], scale=1.0)


def _cfg(**kw):
    base = {"trials": 4, "iterations": 6, "samples": 8, "sigma0": 1.0}
    if kw.get("method", "pg") == "pg":
        base["alpha"] = 0.05
    return RunConfig(**(base | kw))


def test_resume_after_interrupt_gives_identical_numbers(tmp_path):
    full = run_experiment(_cfg(method="cma"), tmp_path / "full", objective=QUAD)

    class Stop(Exception):
        pass

    def interrupt(it, records):
        if it == 3:
            raise Stop

    with pytest.raises(Stop):
        run_experiment(_cfg(method="cma"), tmp_path / "cut", objective=QUAD, callback=interrupt)
    assert not (tmp_path / "cut" / "summary.json").exists()
    with pytest.raises(ParameterError, match="resume"):
        run_experiment(_cfg(method="cma"), tmp_path / "cut", objective=QUAD)
    with pytest.raises(ParameterError, match="sigma_min"):
        run_experiment(_cfg(method="cma", sigma_min=0.3), tmp_path / "cut", objective=QUAD,
                       resume=True)
    resumed = run_experiment(_cfg(method="cma"), tmp_path / "cut", objective=QUAD, resume=True)
    a = np.load(tmp_path / "full" / "results.npz")
    b = np.load(tmp_path / "cut" / "results.npz")
    for k in a.files:
        np.testing.assert_array_equal(a[k], b[k])
    assert resumed["final_mean_return"] == full["final_mean_return"]
    assert len(list((tmp_path / "cut" / "log").glob("iter_*.json"))) == 6


def test_resume_after_killed_subprocess(tmp_path):
    code = (
        "import os, sys\n"
        "from robolearn.policy_search import RunConfig, run_experiment, Quadratic\n"
        "q = Quadratic(center=[2.0, -1.0, 0.5])\n"
        "cfg = RunConfig(trials=3, iterations=8, samples=6, sigma0=1.0, alpha=0.05,"
        " learn_sigma=True)\n"
        "def kill(it, rec):\n"
        "    if it == 4: os._exit(9)\n"
        "run_experiment(cfg, sys.argv[1], objective=q, callback=kill)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path / "r")], check=False)
    assert proc.returncode == 9
    cfg = RunConfig(trials=3, iterations=8, samples=6, sigma0=1.0, alpha=0.05, learn_sigma=True)
    resumed = run_experiment(cfg, tmp_path / "r", objective=QUAD, resume=True)
    ref = run_experiment(cfg, None, objective=QUAD)
    np.testing.assert_array_equal(np.load(tmp_path / "r" / "results.npz")["returns"],
                                  ref["arrays"]["returns"])
    assert resumed["final_mean_return"] == ref["final_mean_return"]


def test_trial_seeds_do_not_depend_on_trial_count():
    a = run_experiment(_cfg(trials=2), None, objective=QUAD)["arrays"]["returns"]
    b = run_experiment(_cfg(trials=4), None, objective=QUAD)["arrays"]["returns"]
    np.testing.assert_array_equal(a, b[:2])
    assert not np.array_equal(b[0], b[1])


def test_divergence_is_recorded_not_raised():
    # no baseline, big step on a steep quadratic: the return explodes (as in the course,
    # -2e2 -> -1e57) and then freezes once sigma is below the spacing of the floats of mu
    steep = Quadratic(center=np.zeros(3), scale=100.0)
    s = run_experiment(_cfg(baseline="none", alpha=1.0, iterations=20), None, objective=steep)
    assert s["diverged"] and s["diverged_trials"] == 4
    assert np.all(np.isfinite(s["arrays"]["mean_returns"]))
    assert s["final_mean_return"] < -1e40
    # returns that overflow to -inf: recorded, trial frozen, never raised
    huge = Quadratic(center=np.zeros(3), scale=1e306)
    s1 = run_experiment(_cfg(iterations=5, sigma0=30.0), None, objective=huge)
    assert s1["diverged_trials"] == 4 and s1["nonfinite_at"] == [0, 0, 0, 0]
    assert math.isnan(s1["final_mean_return"])
    # a simulator reporting divergence (NaN beyond a radius) freezes the trial
    wall = Quadratic(center=np.full(3, 10.0), diverge_radius=3.0)
    s2 = run_experiment(_cfg(alpha=0.2, iterations=30), None, objective=wall)
    assert s2["diverged"]
    mr = s2["arrays"]["mean_returns"]
    for t, k in enumerate(s2["nonfinite_at"]):
        assert k is not None and np.all(np.isnan(mr[t, k:])) and np.all(np.isfinite(mr[t, :k]))


def test_confidence_interval_is_student_t():
    v = np.array([1.0, 2.0, 3.0, 4.0])
    m, lo, hi = confidence_interval(v)
    assert m == 2.5
    assert hi - m == pytest.approx(3.182446305284263 * np.std(v, ddof=1) / 2)
    assert lo == pytest.approx(2 * m - hi)


def test_config_validation_names_the_parameter():
    for kw, name in [({"alpha": 0.0}, "alpha"), ({"sigma_min": -1.0}, "sigma_min"),
                     ({"method": "sgd"}, "method"), ({"samples": 1}, "samples"),
                     ({"baseline": "x"}, "baseline"), ({"profile": "moon"}, "profile"),
                     ({"trials": 0}, "trials")]:
        with pytest.raises(ParameterError, match=name):
            RunConfig(**kw).validate()
    RunConfig(baseline="none", samples=1).validate()


# ---------------------------------------------------------------- CLI


def _cli(argv):
    """``main`` with argparse's own errors (SystemExit 2) turned into the exit code."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--alpha", "0"], "alpha"),
        (["--alpha", "-0.1"], "alpha"),
        (["--samples", "1"], "samples"),
        (["--sigma-min", "-1", "--learn-sigma"], "sigma_min"),
        (["--method", "sgd"], "method"),
        (["--baseline", "median"], "baseline"),
        (["--workers", "0"], "workers"),
    ],
)
def test_cli_invalid_hyper_parameters_are_one_line_errors(tmp_path, capsys, args, needle):
    rc = _cli(["search", "run", "--out", str(tmp_path / "r"), "--quiet", *args])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("error: ") and err.count("\n") == 1 and needle in err
    assert not (tmp_path / "r" / "config.json").exists()


def test_cli_run_json_resume_and_plot(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["search", "run", "--alpha", "0.4", "--trials", "2", "--iterations", "3",
            "--samples", "5", "--seed", "1", "--out", str(out), "--workers", "1", "--json"]
    assert main(args) == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res) >= {"final_mean_return", "final_ci95", "diverged", "wall_seconds", "episodes"}
    assert res["episodes"] == 30 and res["diverged"] is False
    assert main(args) == 2  # the directory already holds a run
    assert "resume" in capsys.readouterr().err
    assert main(["search", "run", "--out", str(out), "--resume", "--json", "-q"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["final_mean_return"] == res["final_mean_return"]
    assert main(["search", "run", "--out", str(out), "--resume", "--alpha", "0.2"]) == 2
    assert "alpha" in capsys.readouterr().err
    fig = tmp_path / "curves.png"
    assert main(["search", "plot", str(out), "--out", str(fig), "--symlog"]) == 0
    assert fig.stat().st_size > 10_000 and fig.with_suffix(".pdf").is_file()
    assert main(["search", "plot", str(tmp_path / "nope"), "--out", str(fig)]) == 2


@pytest.mark.parametrize(("cls", "flag"), [
    ("PolicyGradient", "learn_sigma"), ("PolicyGradient", "leave_one_out"),
    ("NaturalGradient", "learn_sigma"), ("RewardWeightedML", "learn_sigma"),
])
@pytest.mark.parametrize("value", [object(), "no", 1, None, np.array([True, False])])
def test_switches_are_booleans_not_truthy_values(cls, flag, value):
    """``learn_sigma="no"`` would learn sigma if it went through bool(): refused instead."""
    import robolearn.policy_search.optimizers as opt

    with pytest.raises(ParameterError, match=flag):
        getattr(opt, cls)(np.zeros(3), 1.0, **{flag: value})
    method = getattr(opt, cls)(np.zeros(3), 1.0, **{flag: np.bool_(True)})
    assert getattr(method, flag) is True
