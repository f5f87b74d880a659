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

from robolearn import validate
from robolearn.errors import ArgumentTypeError, ParameterError
from robolearn.exploration.gradients import ESTIMATORS, episode_gradient, step_gradient
from robolearn.exploration.step_based import StepBasedThrow
from robolearn.policy_search.config import check_fields
from robolearn.policy_search.optimizers import SearchMethod
from robolearn.progress import progress
from robolearn.settings import Settings
from robolearn.stats import diverged_trials, mean_ci, mean_se
from robolearn.throw import ThrowEnv
from robolearn.throw.profiles import PROFILES

__all__ = [
    "METHODS",
    "SETTINGS",
    "EpisodeLearner",
    "LearnConfig",
    "StepLearner",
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


@dataclass(frozen=True)
class LearnConfig:
    """One learning experiment (all trials of one method); validated on construction.

    The fields and their checks use the policy-search configuration machinery
    (:mod:`robolearn.policy_search.config`), so a bad value raises the same
    :class:`~robolearn.errors.ParameterError` naming the field.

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

    method: str = field(metadata={"check": "choice", "choices": METHODS, "help": "learner"})
    alpha: float = field(metadata={"check": "positive", "help": "normalised step length"})
    sigma: float = field(metadata={"check": "positive", "help": "exploration noise"})
    trials: int = field(default=10, metadata={"check": "count", "help": "trials"})
    iterations: int = field(default=100, metadata={"check": "count", "help": "iterations"})
    episodes: int = field(default=25, metadata={"check": "count", "help": "episodes per iteration"})
    seed: int = field(default=0, metadata={"check": "seed", "help": "seed"})
    profile: str = field(default="course", metadata={"check": "choice", "choices": tuple(PROFILES),
                                                     "help": "throw profile"})
    mu0: tuple[float, ...] = field(default=(0.0,) * 10)

    def __post_init__(self) -> None:
        check_fields(self)
        if self.episodes < 2:
            raise ParameterError("episodes", "the mean baseline needs at least 2 episodes")
        validate.array("mu0", self.mu0, shape=(10,))

    def validate(self) -> LearnConfig:
        """Return self (construction validated every field)."""
        return self


def _normalised(g: np.ndarray) -> np.ndarray:
    """``g / ||g||`` (0 where the norm is 0 or not finite): the step direction of every learner."""
    norm = np.linalg.norm(g[None, :], axis=1)[0]  # the row-wise norm, as for a batch of learners
    return g / norm if np.isfinite(norm) and norm > 0 else np.zeros_like(g)


class EpisodeLearner(SearchMethod):
    """Parameter-space exploration: the course's estimator with a normalised step (ask/tell).

    A :class:`~robolearn.policy_search.optimizers.SearchMethod` like the runner's:
    :meth:`ask` samples ``theta_i ~ N(mu, sigma^2 I)`` from the trial's generator,
    :meth:`tell` takes the returns, estimates the likelihood-ratio gradient with the mean
    baseline and moves ``mu <- mu + alpha g / ||g||``.
    """

    name = "episode"

    def __init__(self, mu0, sigma: float, episodes: int, *, alpha: float,
                 seed: int | np.random.Generator = 0, leave_one_out: bool = False) -> None:
        super().__init__(mu0, sigma, episodes, seed)
        self.alpha = float(alpha)
        self.noise = float(sigma)
        self.leave_one_out = bool(leave_one_out)

    def gradient(self, thetas: np.ndarray, returns: np.ndarray) -> np.ndarray:
        return episode_gradient(thetas, self.dist.mu, self.noise, returns,
                                leave_one_out=self.leave_one_out)

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        self.dist.mu = self.dist.mu + self.alpha * _normalised(self.gradient(thetas, returns))


class StepLearner:
    """Step-based exploration: Gaussian torque noise at every control step (ask/tell).

    :meth:`ask` draws the noise ``(episodes, T, 2)`` for throws of the current mean;
    :meth:`tell` takes the throws' per-step scores and rewards, estimates the gradient
    (REINFORCE or G(PO)MDP, mean baselines) and takes the normalised step. Not an
    episodic :class:`SearchMethod`: the estimators need the per-step rewards, which the
    episodic objective protocol ``(rewards, diverged)`` does not carry.
    """

    def __init__(self, method: str, mu0, sigma: float, episodes: int, n_steps: int, *,
                 alpha: float, seed: int | np.random.Generator = 0) -> None:
        self.name = method
        self.mean = np.array(mu0, dtype=float)
        self.noise, self.alpha = float(sigma), float(alpha)
        self.samples, self.n_steps = int(episodes), int(n_steps)
        self.rng = np.random.default_rng(seed)

    def ask(self) -> np.ndarray:
        return self.noise * self.rng.standard_normal((self.samples, self.n_steps, 2))

    def gradients(self, scores: np.ndarray, step_rewards: np.ndarray,
                  methods: tuple[str, ...], leave_one_out: bool = False) -> dict[str, np.ndarray]:
        validate.instance("methods", methods, (tuple, list), "tuple of estimator names")
        for m in methods:
            if not isinstance(m, str) or m not in ESTIMATORS:
                raise ParameterError("methods", f"each must be one of {ESTIMATORS}, got {m!r}")
        return {m: step_gradient(m, scores, step_rewards, "mean", leave_one_out=leave_one_out)
                for m in methods}

    def tell(self, scores: np.ndarray, step_rewards: np.ndarray) -> None:
        g = self.gradients(scores, step_rewards, (self.name,))[self.name]
        self.mean = self.mean + self.alpha * _normalised(g)


_SIMS: dict[str, tuple[ThrowEnv, StepBasedThrow]] = {}


class _Sims:
    """The two simulators of a profile, built once per process and shared."""

    @staticmethod
    def get(profile: str) -> tuple[ThrowEnv, StepBasedThrow]:
        if not isinstance(profile, str):
            raise ArgumentTypeError("profile", f"must be a profile name ({', '.join(PROFILES)}), got "
                                    f"{type(profile).__name__}")
        if profile not in _SIMS:
            _SIMS[profile] = (ThrowEnv(profile), StepBasedThrow(profile))
        return _SIMS[profile]


def _trial_rngs(seed: int, n: int, purpose: int) -> list[np.random.Generator]:
    root = np.random.SeedSequence([int(seed), int(purpose)])
    return [np.random.default_rng(s) for s in root.spawn(n)]


def _learners(kind: str, mus: np.ndarray, sigma: float, episodes: int,
              rngs: list[np.random.Generator], alpha: float, sb: StepBasedThrow) -> list:
    if kind == "episode":
        return [EpisodeLearner(mu, sigma, episodes, alpha=alpha, seed=r)
                for mu, r in zip(mus, rngs, strict=True)]
    return [StepLearner(kind, mu, sigma, episodes, sb.n_steps, alpha=alpha, seed=r)
            for mu, r in zip(mus, rngs, strict=True)]


def _episodes(learners: list, env: ThrowEnv, sb: StepBasedThrow):
    """One batched rollout of every learner's asked episodes.

    Returns ``(asked, returns (K, N), scores (K, N, T, P) or None, step rewards or None,
    diverged (K, N))``: the last, one flag per episode from the throw's divergence rule.
    """
    k, n = len(learners), learners[0].samples
    asked = [ln.ask() for ln in learners]
    if isinstance(learners[0], EpisodeLearner):
        batch = env.evaluate(np.vstack(asked))
        return (asked, batch.rewards.reshape(k, n), None, None, batch.diverged.reshape(k, n))
    t = sb.n_steps
    thetas = np.repeat(np.array([ln.mean for ln in learners]), n, axis=0)
    batch = sb.simulate(thetas, np.stack(asked).reshape(k * n, t, 2))
    p = thetas.shape[1]
    scores = sb.scores(batch.noise, learners[0].noise).reshape(k, n, t, p)
    return (asked, batch.rewards.reshape(k, n), scores, batch.step_rewards.reshape(k, n, t),
            batch.diverged.reshape(k, n))


def learn(cfg: LearnConfig, *, desc: str | None = None) -> dict:
    """Run all trials of one method, batched over trials (one rollout per iteration).

    Each trial is an ask/tell learner (:class:`EpisodeLearner`, :class:`StepLearner`)
    with its own generator; every iteration evaluates the noise-free return of each
    mean, then all trials' exploratory episodes in one batched call.

    Returns
    -------
    dict
        ``returns`` (trials, iterations): mean return of the iteration's
        exploratory episodes; ``mean_returns`` (trials, iterations + 1): the
        noise-free return of the mean parameters before each update and after
        the last (evaluation only, outside the budget); ``final_theta``
        (trials, 10); ``thetas`` (trials, iterations + 1, 10): the means;
        ``diverged`` (trials,) bool: a throw of the trial diverged, an exploratory
        episode or the noise-free throw of a mean (per-episode flags of the throw's
        divergence rule; an average return would hide one diverged episode among 25);
        ``diverged_episodes`` (trials,): how many exploratory episodes diverged;
        ``episodes`` (total budget used); ``wall_seconds``; ``config``.
    """
    cfg = validate.instance("cfg", cfg, LearnConfig).validate()
    env, sb = _Sims.get(cfg.profile)
    mus = np.tile(np.asarray(cfg.mu0, float), (cfg.trials, 1))
    learners = _learners(cfg.method, mus, cfg.sigma, cfg.episodes,
                         _trial_rngs(cfg.seed, cfg.trials, 1), cfg.alpha, sb)
    returns = np.empty((cfg.trials, cfg.iterations))
    mean_returns = np.empty((cfg.trials, cfg.iterations + 1))
    history = np.empty((cfg.trials, cfg.iterations + 1, mus.shape[1]))
    episode_diverged = np.zeros((cfg.trials, cfg.iterations, cfg.episodes), bool)
    mean_diverged = np.zeros((cfg.trials, cfg.iterations + 1), bool)
    t0 = time.perf_counter()
    for it in progress(range(cfg.iterations), desc=desc or cfg.method):
        mus = np.array([ln.mean for ln in learners])
        noise_free = env.evaluate(mus)
        mean_returns[:, it], mean_diverged[:, it] = noise_free.rewards, noise_free.diverged
        history[:, it] = mus
        asked, ret, scores, step_r, episode_diverged[:, it] = _episodes(learners, env, sb)
        for i, ln in enumerate(learners):
            if scores is None:
                ln.tell(asked[i], ret[i])
            else:
                ln.tell(scores[i], step_r[i])
        returns[:, it] = ret.mean(axis=1)
    mus = np.array([ln.mean for ln in learners])
    noise_free = env.evaluate(mus)
    mean_returns[:, -1], mean_diverged[:, -1] = noise_free.rewards, noise_free.diverged
    history[:, -1] = mus
    diverged = diverged_trials(episode_diverged) | diverged_trials(mean_diverged)
    return {
        "config": asdict(cfg),
        "returns": returns,
        "mean_returns": mean_returns,
        "final_theta": mus,
        "thetas": history,
        "diverged": diverged,
        "diverged_episodes": episode_diverged.sum(axis=(1, 2)),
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
    validate.positive("sigma_theta", sigma_theta)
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
    h = validate.positive("h", h)
    env, _ = _Sims.get(profile)
    theta = validate.array("theta", theta, shape=(env.profile.n_params,))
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
    if not isinstance(kind, str) or kind not in ("episode", "step"):
        raise ParameterError("kind", f"must be 'episode' or 'step', got {kind!r}")
    sigma = validate.positive("sigma", sigma)
    batches = validate.positive_int("batches", batches)
    if batches < 2:
        raise ParameterError("batches", "need at least 2 batches for a covariance")
    if validate.positive_int("episodes", episodes) < 2:
        raise ParameterError("episodes", "the mean baseline needs at least 2 episodes")
    seed = validate.seed("seed", seed)
    theta = validate.array("theta", theta, shape=(10,))
    if reference is not None:
        reference = validate.array("reference", reference, shape=(10,))
    env, sb = _Sims.get(profile)
    ref = true_gradient(theta, profile=profile) if reference is None else reference
    rngs = _trial_rngs(seed, batches, 2)
    methods = ("episode",) if kind == "episode" else ("reinforce", "gpomdp")
    grads: dict[str, list[np.ndarray]] = {m: [] for m in methods}
    returns = []
    chunk = max(1, 2000 // episodes)  # at most ~2000 episodes per native call
    for lo in range(0, batches, chunk):
        part = rngs[lo:lo + chunk]
        learners = _learners("episode" if kind == "episode" else "reinforce",
                             np.tile(theta, (len(part), 1)), sigma, episodes, part, 1.0, sb)
        asked, r, scores, step_r, _ = _episodes(learners, env, sb)
        for i, ln in enumerate(learners):
            if scores is None:
                grads["episode"].append(ln.gradient(asked[i], r[i])[None, :])
            else:
                for m, g in ln.gradients(scores[i], step_r[i], methods).items():
                    grads[m].append(g[None, :])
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
        (p_mean, p_se), (c_mean, c_se) = mean_se(proj), mean_se(cos)
        rows.append({
            "method": m, "sigma": sigma, "episodes": episodes, "batches": batches,
            "trace_cov": trace_cov, "reference_norm2": ref2,
            "relative_variance": trace_cov / ref2 if ref2 > 0 else float("inf"),
            "projection": p_mean, "projection_se": p_se,
            "cosine": c_mean, "cosine_se": c_se,
            "return_mean": ret_mean,
        })
    return rows


def curve_summary(values: np.ndarray) -> dict:
    """Mean over trials with the Student-t 95% interval of the last column."""
    values = validate.array("values", values, ndim=2, finite=False)
    if values.shape[1] == 0:
        raise ParameterError("values", "needs at least one column (iteration)")
    return mean_ci(values[:, -1])


#: The full and the quick comparison.
SETTINGS = Settings(
    full={"trials": 10, "iterations": 100, "episodes": 25, "tune_trials": 3,
          "alphas": (10.0, 30.0, 100.0, 300.0), "noise_factors": (0.25, 1.0, 4.0),
          "batches": 150},
    quick={"trials": 4, "iterations": 30, "episodes": 25, "tune_trials": 2,
           "alphas": (30.0, 100.0, 300.0), "noise_factors": (0.5, 2.0), "batches": 30})


def run_comparison(
    *, quick: bool = False, seed: int = 0, profile: str = "course", sigma_theta: float = 10.0,
    settings: dict | None = None,
) -> dict:
    """The whole experiment: noise matching, step-size tuning, learning curves, variance sweep.

    Parameters
    ----------
    quick : bool
        the quick instead of the full setting of :data:`SETTINGS`.
    seed : int
        Evaluation trials use ``seed``, tuning trials ``seed + 1000``, the
        variance batches ``seed + 2000``.
    settings : dict or None
        Overrides of the chosen settings (keys of :data:`SETTINGS`).

    Returns
    -------
    dict
        ``settings``, ``noise`` (:func:`match_noise`), ``tuning`` (per method:
        grid rows and the chosen alpha), ``runs`` (per method: the
        :func:`learn` result), ``variance`` (rows of :func:`gradient_variance`
        with ``point`` and ``factor``), ``points`` (the thetas of the variance
        study), ``wall_seconds``.
    """
    cfg = SETTINGS.pick(quick)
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
