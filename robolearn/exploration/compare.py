"""Step-based versus episode-based exploration on the throwing task, at equal episode budgets.

Three learners update the same 10 DMP weights ``theta`` (the mean of the
policy), each from ``episodes`` MuJoCo throws per iteration:

``episode``
    Parameter-space exploration: ``theta_i ~ N(mu, sigma_theta^2 I)``, noise-free
    throws, the likelihood-ratio gradient with the mean baseline (the course's
    estimator).
``reinforce``
    Step-based exploration: the mean ``theta`` is thrown with Gaussian torque
    noise ``N(0, sigma_u^2 I)`` at each of the 99 control steps; episodic
    REINFORCE over the summed per-step scores, mean baseline.
``gpomdp``
    The same episodes, G(PO)MDP: per-step scores times reward-to-go, minus
    the time-dependent mean baseline.

Update rule: normalised gradient ascent, ``theta <- theta + alpha g / ||g||``.
The raw gradients of the three estimators differ in scale by orders of
magnitude (the step-based scores carry ``1 / sigma_u^2`` and the returns shrink
from -2e5 to -10 during learning), so a common raw step size would compare
step sizes rather than exploration strategies; the normalised step makes the
step length ``alpha`` (in weight units) the only knob, and the direction
quality of each estimator what is compared. ``alpha`` is tuned per method on a
grid with tuning seeds disjoint from the reported trials (the whole grid is
reported, not only the winner).

Noise levels: ``sigma_theta = 10`` is the course's. The step-based ``sigma_u``
is matched to it so that both spread the ball's final position equally at
``theta = 0`` (trace of its covariance; the arm is linear, so the spread is
proportional to the noise and one pilot batch fixes the ratio).

All randomness comes from ``numpy.random.SeedSequence(seed)`` children, one per
trial and purpose, so a trial's numbers do not depend on how many trials run.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from robolearn.errors import ParameterError
from robolearn.exploration.estimators import episode_gradient, step_gradient
from robolearn.exploration.step_based import StepBasedThrow
from robolearn.policy_search.runner import confidence_interval
from robolearn.progress import progress
from robolearn.throw import ThrowEnv

__all__ = [
    "FULL",
    "METHODS",
    "QUICK",
    "LearnConfig",
    "curve_summary",
    "gradient_variance",
    "learn",
    "match_noise",
    "run_comparison",
    "true_gradient",
    "tune_step_size",
]

METHODS = ("episode", "reinforce", "gpomdp")
LABELS = {
    "episode": "episode-based (parameter noise, LR + mean baseline)",
    "reinforce": "step-based REINFORCE (torque noise, mean baseline)",
    "gpomdp": "step-based G(PO)MDP (torque noise, reward-to-go + mean baseline)",
}


def _check_method(method: str) -> str:
    if method not in METHODS:
        raise ParameterError("method", f"must be one of {METHODS}, got {method!r}")
    return method


def _positive_int(name: str, value) -> int:
    if not isinstance(value, int | np.integer) or value < 1:
        raise ParameterError(name, f"must be an integer >= 1, got {value!r}")
    return int(value)


def _positive(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, f"must be a number, got {value!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise ParameterError(name, f"must be a finite number > 0, got {value!r}")
    return v


@dataclass(frozen=True)
class LearnConfig:
    """One learning experiment (all trials of one method).

    Attributes
    ----------
    method : {"episode", "reinforce", "gpomdp"}
    alpha : float
        Step length of the normalised update (weight units).
    sigma : float
        Exploration noise: ``sigma_theta`` (weight units) for ``episode``,
        ``sigma_u`` (N m) for the step-based methods.
    trials, iterations, episodes : int
        Episodes per iteration are the budget shared by all methods.
    seed : int
    profile : str
    mu0 : tuple of float
        Initial mean (zeros, as in the course).
    """

    method: str
    alpha: float
    sigma: float
    trials: int = 10
    iterations: int = 100
    episodes: int = 25
    seed: int = 0
    profile: str = "course"
    mu0: tuple[float, ...] = field(default=(0.0,) * 10)

    def validate(self) -> LearnConfig:
        _check_method(self.method)
        _positive("alpha", self.alpha)
        _positive("sigma", self.sigma)
        _positive_int("trials", self.trials)
        _positive_int("iterations", self.iterations)
        if _positive_int("episodes", self.episodes) < 2:
            raise ParameterError("episodes", "the mean baseline needs at least 2 episodes")
        if len(self.mu0) != 10 or not np.all(np.isfinite(self.mu0)):
            raise ParameterError("mu0", "must be 10 finite numbers")
        return self


_SIMS: dict[str, tuple[ThrowEnv, StepBasedThrow]] = {}


class _Sims:
    """The two simulators of a profile, built once per process and shared."""

    @staticmethod
    def get(profile: str) -> tuple[ThrowEnv, StepBasedThrow]:
        if profile not in _SIMS:
            _SIMS[profile] = (ThrowEnv(profile), StepBasedThrow(profile))
        return _SIMS[profile]


def _trial_rngs(seed: int, n: int, purpose: int) -> list[np.random.Generator]:
    root = np.random.SeedSequence([int(seed), int(purpose)])
    return [np.random.default_rng(s) for s in root.spawn(n)]


def _estimate(
    kind: str, mus: np.ndarray, sigma: float, episodes: int, rngs: list[np.random.Generator],
    env: ThrowEnv, sb: StepBasedThrow, *, methods: tuple[str, ...] | None = None,
    leave_one_out: bool = False,
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """One batch of ``episodes`` per row of ``mus``.

    ``kind`` is ``"episode"`` or a step-based kind (``"step"``, ``"reinforce"``,
    ``"gpomdp"``); ``methods`` lists the estimators to evaluate on the same
    episodes (default: ``(kind,)``). Returns ``{method: gradients (K, P)}`` and
    the returns ``(K, episodes)``.
    """
    k, p = mus.shape
    methods = (kind,) if methods is None else methods
    if kind == "episode":
        eps = np.stack([r.standard_normal((episodes, p)) for r in rngs])  # (K, N, P)
        thetas = mus[:, None, :] + sigma * eps
        returns = env.rewards(thetas.reshape(k * episodes, p)).reshape(k, episodes)
        grads = np.stack([episode_gradient(thetas[i], mus[i], sigma, returns[i],
                                           leave_one_out=leave_one_out) for i in range(k)])
        return {"episode": grads}, returns
    t = sb.n_steps
    noise = np.stack([sigma * r.standard_normal((episodes, t, 2)) for r in rngs])  # (K, N, T, 2)
    thetas = np.repeat(mus, episodes, axis=0)
    batch = sb.simulate(thetas, noise.reshape(k * episodes, t, 2))
    scores = sb.scores(batch.noise, sigma).reshape(k, episodes, t, p)
    step_r = batch.step_rewards.reshape(k, episodes, t)
    out = {m: np.stack([step_gradient(m, scores[i], step_r[i], "mean",
                                      leave_one_out=leave_one_out) for i in range(k)])
           for m in methods}
    return out, batch.rewards.reshape(k, episodes)


def learn(cfg: LearnConfig, *, desc: str | None = None) -> dict:
    """Run all trials of one method, vectorised over trials (one batched rollout per iteration).

    Returns
    -------
    dict
        ``returns`` (trials, iterations): mean return of the iteration's
        exploratory episodes; ``mean_returns`` (trials, iterations + 1): the
        noise-free return of the mean parameters before each update and after
        the last (evaluation only, outside the budget); ``final_theta``
        (trials, 10); ``thetas`` (trials, iterations + 1, 10): the means;
        ``diverged`` (trials,) bool; ``episodes`` (total budget
        used); ``wall_seconds``; ``config``.
    """
    cfg.validate()
    env, sb = _Sims.get(cfg.profile)
    rngs = _trial_rngs(cfg.seed, cfg.trials, 1)
    mus = np.tile(np.asarray(cfg.mu0, float), (cfg.trials, 1))
    returns = np.empty((cfg.trials, cfg.iterations))
    mean_returns = np.empty((cfg.trials, cfg.iterations + 1))
    history = np.empty((cfg.trials, cfg.iterations + 1, mus.shape[1]))
    t0 = time.perf_counter()
    for it in progress(range(cfg.iterations), desc=desc or cfg.method):
        mean_returns[:, it] = env.rewards(mus)
        history[:, it] = mus
        out, ret = _estimate(cfg.method, mus, cfg.sigma, cfg.episodes, rngs, env, sb)
        grads = out[cfg.method]
        returns[:, it] = ret.mean(axis=1)
        norm = np.linalg.norm(grads, axis=1, keepdims=True)
        ok = np.isfinite(norm) & (norm > 0)
        step = np.where(ok, grads / np.where(ok, norm, 1.0), 0.0)
        mus = mus + cfg.alpha * step
    mean_returns[:, -1] = env.rewards(mus)
    history[:, -1] = mus
    from robolearn.throw import DIVERGENCE_PENALTY

    diverged = np.any(returns <= DIVERGENCE_PENALTY, axis=1)
    return {
        "config": asdict(cfg),
        "returns": returns,
        "mean_returns": mean_returns,
        "final_theta": mus,
        "thetas": history,
        "diverged": diverged,
        "episodes": cfg.trials * cfg.iterations * cfg.episodes,
        "wall_seconds": time.perf_counter() - t0,
    }


def tune_step_size(
    method: str, sigma: float, alphas: list[float], *, trials: int, iterations: int,
    episodes: int, seed: int, profile: str = "course",
) -> tuple[float, list[dict]]:
    """Pick ``alpha`` by the mean final noise-free return over tuning trials.

    The tuning seed must differ from the evaluation seed. Returns the best
    ``alpha`` and one row per grid point (``alpha``, ``final``: mean final return).
    """
    rows = []
    for a in alphas:
        res = learn(LearnConfig(method, a, sigma, trials, iterations, episodes, seed, profile),
                    desc=f"tune {method} alpha={a:g}")
        # Median over tuning trials: one unlucky trial must not decide the grid.
        rows.append({"alpha": float(a), "final": float(np.median(res["mean_returns"][:, -1]))})
    best = max(rows, key=lambda r: r["final"])["alpha"]
    return best, rows


def match_noise(
    sigma_theta: float = 10.0, *, theta: np.ndarray | None = None, episodes: int = 2000,
    seed: int = 0, profile: str = "course",
) -> dict:
    """Torque noise ``sigma_u`` that spreads the final ball position as much as ``sigma_theta``.

    Both spreads are the trace of the covariance of the ball's final (x, z)
    over ``episodes`` throws at ``theta`` (default zeros). The course arm is
    linear, so the ball spread scales with the noise, and a pilot batch at
    ``sigma_u = 1`` fixes the ratio (the result is checked by a second batch).
    """
    _positive("sigma_theta", sigma_theta)
    env, sb = _Sims.get(profile)
    theta = np.zeros(10) if theta is None else np.asarray(theta, float)
    rng = np.random.default_rng([seed, 7])
    th = theta + sigma_theta * rng.standard_normal((episodes, 10))
    spread_theta = float(np.trace(np.cov(env.evaluate(th).ball_final.T)))
    pilot = sb.sample(theta, 1.0, rng, episodes)
    spread_pilot = float(np.trace(np.cov(pilot.ball_final.T)))
    sigma_u = float(np.sqrt(spread_theta / spread_pilot))
    check = sb.sample(theta, sigma_u, rng, episodes)
    return {"sigma_theta": float(sigma_theta), "sigma_u": sigma_u,
            "ball_spread_episode": spread_theta,
            "ball_spread_step": float(np.trace(np.cov(check.ball_final.T)))}


def true_gradient(theta: np.ndarray, *, h: float = 1e-3, profile: str = "course") -> np.ndarray:
    """Central finite-difference gradient of the noise-free return at ``theta`` (20 throws)."""
    env, _ = _Sims.get(profile)
    theta = np.asarray(theta, float)
    eye = np.eye(theta.size) * h
    r = env.rewards(np.concatenate([theta + eye, theta - eye]))
    return (r[: theta.size] - r[theta.size :]) / (2 * h)


def gradient_variance(
    kind: str, theta: np.ndarray, sigma: float, *, batches: int = 200, episodes: int = 25,
    seed: int = 0, profile: str = "course", reference: np.ndarray | None = None,
) -> list[dict]:
    """Statistics of the gradient estimates over ``batches`` independent batches of ``episodes``.

    Parameters
    ----------
    kind : {"episode", "step"}
        ``"step"`` evaluates REINFORCE and G(PO)MDP on the same noisy episodes
        (a paired comparison); ``"episode"`` the parameter-space estimator.
    theta : ndarray (10,)
        Where the gradient is estimated (the policy mean).
    sigma : float
        ``sigma_theta`` or ``sigma_u``.
    reference : ndarray or None
        Direction to compare against (default: :func:`true_gradient` at ``theta``).

    Returns
    -------
    list of dict
        One per estimator: ``trace_cov`` (trace of the covariance of one
        batch's estimate); ``relative_variance`` = ``trace_cov / ||ref||^2``
        (noise-to-signal, scale free; the reference rather than the sample
        mean, whose norm is itself too noisy for the step-based estimators);
        ``projection`` (mean of ``g . ref / ||ref||^2`` with ``projection_se``:
        1 for an unbiased estimate of ``ref``, (N-1)/N with the batch-mean
        baseline); ``cosine`` (mean cosine between one batch's estimate and
        ``ref``: what a normalised step follows) with ``cosine_se``;
        ``return_mean`` (mean exploratory return).
    """
    if kind not in ("episode", "step"):
        raise ParameterError("kind", f"must be 'episode' or 'step', got {kind!r}")
    sigma = _positive("sigma", sigma)
    batches = _positive_int("batches", batches)
    if batches < 2:
        raise ParameterError("batches", "need at least 2 batches for a covariance")
    if _positive_int("episodes", episodes) < 2:
        raise ParameterError("episodes", "the mean baseline needs at least 2 episodes")
    env, sb = _Sims.get(profile)
    theta = np.asarray(theta, float)
    if theta.shape != (10,) or not np.all(np.isfinite(theta)):
        raise ParameterError("theta", f"must be 10 finite numbers, got shape {theta.shape}")
    ref = true_gradient(theta, profile=profile) if reference is None else np.asarray(reference)
    rngs = _trial_rngs(seed, batches, 2)
    methods = ("episode",) if kind == "episode" else ("reinforce", "gpomdp")
    grads: dict[str, list[np.ndarray]] = {m: [] for m in methods}
    returns = []
    chunk = max(1, 2000 // episodes)  # at most ~2000 episodes per native call
    for lo in range(0, batches, chunk):
        mus = np.tile(theta, (len(rngs[lo:lo + chunk]), 1))
        out, r = _estimate(kind, mus, sigma, episodes, rngs[lo:lo + chunk], env, sb,
                           methods=methods)
        for m in methods:
            grads[m].append(out[m])
        returns.append(r)
    ret_mean = float(np.mean(np.concatenate(returns)))
    rows = []
    for m in methods:
        g = np.concatenate(grads[m])
        trace_cov = float(np.sum(np.var(g, axis=0, ddof=1)))
        ref2 = float(ref @ ref)
        proj = g @ ref / ref2  # component along the reference, in units of the reference
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = (g @ ref) / (np.linalg.norm(g, axis=1) * np.sqrt(ref2))
        rows.append({
            "method": m, "sigma": sigma, "episodes": episodes, "batches": batches,
            "trace_cov": trace_cov, "reference_norm2": ref2,
            "relative_variance": trace_cov / ref2 if ref2 > 0 else float("inf"),
            "projection": float(np.mean(proj)),
            "projection_se": float(np.std(proj, ddof=1) / np.sqrt(batches)),
            "cosine": float(np.mean(cos)),
            "cosine_se": float(np.std(cos, ddof=1) / np.sqrt(batches)),
            "return_mean": ret_mean,
        })
    return rows


def curve_summary(values: np.ndarray) -> dict:
    """Mean over trials with the Student-t 95% interval of the last column."""
    mean, lo, hi = confidence_interval(np.asarray(values, float)[:, -1])
    return {"mean": float(mean), "ci95": [float(lo), float(hi)]}


#: Settings of the full and the quick comparison.
FULL = {"trials": 10, "iterations": 100, "episodes": 25, "tune_trials": 3,
        "alphas": (10.0, 30.0, 100.0, 300.0), "noise_factors": (0.25, 1.0, 4.0),
        "batches": 150}
QUICK = {"trials": 4, "iterations": 30, "episodes": 25, "tune_trials": 2,
         "alphas": (30.0, 100.0, 300.0), "noise_factors": (0.5, 2.0), "batches": 30}


def run_comparison(
    *, quick: bool = False, seed: int = 0, profile: str = "course", sigma_theta: float = 10.0,
    settings: dict | None = None,
) -> dict:
    """The whole experiment: noise matching, step-size tuning, learning curves, variance sweep.

    Parameters
    ----------
    quick : bool
        :data:`QUICK` instead of :data:`FULL` settings.
    seed : int
        Evaluation trials use ``seed``, tuning trials ``seed + 1000``, the
        variance batches ``seed + 2000``.
    settings : dict or None
        Overrides of the chosen settings (keys of :data:`FULL`).

    Returns
    -------
    dict
        ``settings``, ``noise`` (:func:`match_noise`), ``tuning`` (per method:
        grid rows and the chosen alpha), ``runs`` (per method: the
        :func:`learn` result), ``variance`` (rows of :func:`gradient_variance`
        with ``point`` and ``factor``), ``points`` (the thetas of the variance
        study), ``wall_seconds``.
    """
    cfg = dict(QUICK if quick else FULL)
    if settings:
        unknown = set(settings) - set(cfg)
        if unknown:
            raise ParameterError("settings", f"unknown keys {sorted(unknown)}")
        cfg.update(settings)
    t0 = time.perf_counter()
    noise = match_noise(sigma_theta, seed=seed, profile=profile)
    sigmas = {"episode": sigma_theta, "reinforce": noise["sigma_u"], "gpomdp": noise["sigma_u"]}
    tuning, runs = {}, {}
    for m in METHODS:
        best, rows = tune_step_size(m, sigmas[m], list(cfg["alphas"]), trials=cfg["tune_trials"],
                                    iterations=cfg["iterations"], episodes=cfg["episodes"],
                                    seed=seed + 1000, profile=profile)
        tuning[m] = {"alpha": best, "grid": rows}
        runs[m] = learn(LearnConfig(m, best, sigmas[m], cfg["trials"], cfg["iterations"],
                                    cfg["episodes"], seed, profile), desc=f"learn {m}")
    # Variance at the start and at a point on the episode-based learning path.
    mid_it = cfg["iterations"] // 3
    points = {"theta = 0": np.zeros(10),
              f"episode-based mean, iteration {mid_it}": runs["episode"]["thetas"][0, mid_it],
              "episode-based final mean": runs["episode"]["thetas"][0, -1]}
    variance = []
    for p_name, theta in progress(points.items(), desc="gradient variance"):
        ref = true_gradient(theta, profile=profile)
        for f in cfg["noise_factors"]:
            for kind, sig in (("episode", sigma_theta * f), ("step", noise["sigma_u"] * f)):
                for row in gradient_variance(kind, theta, sig, batches=cfg["batches"],
                                             episodes=cfg["episodes"], seed=seed + 2000,
                                             profile=profile, reference=ref):
                    variance.append(row | {"point": p_name, "factor": float(f)})
    return {"settings": cfg, "profile": profile, "seed": seed, "noise": noise,
            "sigmas": sigmas, "tuning": tuning, "runs": runs, "variance": variance,
            "points": {k: v.tolist() for k, v in points.items()},
            "wall_seconds": time.perf_counter() - t0}
