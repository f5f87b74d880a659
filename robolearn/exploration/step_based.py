"""Step-based exploration on the throwing task: noisy-torque rollouts and per-step scores.

The lower-level policy is a Gaussian around the DMP's PD law. At control step
``t`` (``t = 0 .. T-1``, ``T = 99``) in state ``s_t = (q_t, qd_t)`` it draws the
joint torque

.. math::

    u_t \\sim \\mathcal N\\big(\\bar u_t(\\theta, s_t),\\ \\sigma_u^2 I\\big),\\qquad
    \\bar u_t = K_p (q^{des}_t(\\theta) - q_t) + K_d (\\dot q^{des}_t(\\theta) - \\dot q_t).

The DMP's desired trajectory is linear in the weights
(:func:`robolearn.dmp.response`), ``q^des_t = A_t theta + a_t`` and
``qd^des_t = B_t theta + b_t``, so the mean torque is linear in ``theta`` given
the state and its Jacobian does not depend on the state at all:

.. math::

    \\partial \\bar u_t / \\partial\\theta = M_t = K_p A_t + K_d B_t \\quad (2\\times 10),
    \\qquad
    \\nabla_\\theta \\log\\pi(u_t\\mid s_t) = M_t^\\top (u_t - \\bar u_t) / \\sigma_u^2
    = M_t^\\top \\varepsilon_t / \\sigma_u^2 .

Why noise on the torque (and how it is injected)
------------------------------------------------
The noise is a torque (N m), not an offset of the desired angle alone. The PD
mean depends on ``theta`` through the desired angle *and* the desired
velocity; a Gaussian on the angle target only would leave the velocity target
a deterministic function of ``theta`` inside the "environment", and the
likelihood-ratio estimator would be biased. With torque noise every
``theta``-dependence passes through the Gaussian, the transition model does not
depend on ``theta``, and ``sigma_u`` is in the same unit as the torque cost.

Because the noise does not depend on the state, a noisy episode is still an
open-loop control sequence for MuJoCo's native PD actuators: the position
actuator's control becomes ``q^des_t + eps_t / K_p`` (a PD-target offset of
``eps_t / K_p`` rad is exactly a torque ``eps_t``), so a whole batch of noisy
episodes runs in :func:`mujoco.rollout` with no Python loop over steps or
episodes. The physical profile holds ``eps_t`` over the five physics steps of
a control step (the policy acts at 100 Hz; the PD feedback runs at 500 Hz):
there the action is the torque reference ``K_p q^des_t + K_d qd^des_t + eps_t``,
with the same score.

Per-step rewards ``r_t = -w_u ||u_t||^2`` (the applied, noisy torque), and the
last step also carries ``-w_d ||target - b_T||^2``; they sum to the episode's
return, which for zero noise equals :meth:`robolearn.throw.ThrowEnv.rewards`
(tested to rounding).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn import dmp, validate
from robolearn.dataset import MAX_ABS
from robolearn.errors import ParameterError
from robolearn.throw import EngineUser, RolloutEngine, check_nthread, scoring
from robolearn.throw.profiles import ThrowProfile, get_profile

__all__ = ["NoisyBatch", "StepBasedThrow", "log_policy", "mean_torque", "score_jacobian"]


def score_jacobian(profile: ThrowProfile) -> np.ndarray:
    """``M[t] = d mean_torque_t / d theta`` for every control step, shape ``(T, 2, n_params)``.

    ``M_t = K_p dq^des_t/dtheta + K_d dqd^des_t/dtheta``; joint ``j`` depends on
    its own ``n_basis`` weights only (block structure).
    """
    validate.instance("profile", profile, ThrowProfile)
    r, _ = dmp.response(profile.dmp)  # (3, n_steps, 3 + K): coefficients of (q0, qd0, g, w)
    t = profile.n_control_steps
    k = profile.dmp.n_basis
    per_joint = profile.kp * r[0, :t, 3:] + profile.kd * r[1, :t, 3:]  # (T, K)
    m = np.zeros((t, 2, 2 * k))
    m[:, 0, :k] = per_joint
    m[:, 1, k:] = per_joint
    return m


def mean_torque(
    profile: ThrowProfile, theta: np.ndarray, q: np.ndarray, qd: np.ndarray
) -> np.ndarray:
    """The PD law's torque ``u_bar_t(theta, s_t)`` at every control step.

    Parameters
    ----------
    theta : ndarray (10,)
    q, qd : ndarray (T, 2)
        Joint angles and velocities at the start of each control step.

    Returns
    -------
    ndarray (T, 2)
    """
    traj = dmp.trajectories(np.asarray(theta, float), profile.dmp)
    t = profile.n_control_steps
    return profile.kp * (traj.q[0, :t] - q) + profile.kd * (traj.qd[0, :t] - qd)


def log_policy(
    profile: ThrowProfile,
    theta: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    u: np.ndarray,
    sigma: float,
) -> float:
    """``sum_t log N(u_t | u_bar_t(theta, s_t), sigma^2 I)`` of one episode's torques."""
    diff = np.asarray(u, float) - mean_torque(profile, theta, q, qd)
    return float(-0.5 * np.sum(diff * diff) / sigma**2
                 - diff.size * (np.log(sigma) + 0.5 * np.log(2 * np.pi)))


@dataclass(frozen=True)
class NoisyBatch:
    """Outcome of a batch of noisy-torque throws (first axis: episode, length B).

    Attributes
    ----------
    rewards : ndarray (B,)
        Returns (``step_rewards.sum(1)``), or the divergence penalty.
    step_rewards : ndarray (B, T)
        ``-w_u ||u_t||^2``; the last step also carries the distance cost. A
        diverged episode has zeros and the penalty on its last step.
    torque_cost, distance_cost : ndarray (B,)
    ball_final : ndarray (B, 2)
    diverged : ndarray (B,) of bool
    noise : ndarray (B, T, 2)
        The torque noise ``eps_t`` (N m).
    u : ndarray (B, T, 2) or None
        Applied torques per control step (mean over physics steps); kept when
        ``record=True``.
    q, qd : ndarray (B, T, 2) or None
        Arm state at the start of each control step; kept when ``record=True``.
    """

    rewards: np.ndarray
    step_rewards: np.ndarray
    torque_cost: np.ndarray
    distance_cost: np.ndarray
    ball_final: np.ndarray
    diverged: np.ndarray
    noise: np.ndarray
    u: np.ndarray | None = None
    q: np.ndarray | None = None
    qd: np.ndarray | None = None


class StepBasedThrow(EngineUser):
    """Batched throws with Gaussian torque noise at every control step.

    Parameters
    ----------
    profile : str or ThrowProfile
        ``"course"`` (default) or ``"physical"``.
    nthread : int or None
        Threads of the rollout pool (None: ``os.cpu_count()``, at most 8).
    **overrides
        Fields of :class:`~robolearn.throw.profiles.ThrowProfile` to change.
    """

    def __init__(
        self, profile: str | ThrowProfile = "course", *, nthread: int | None = None, **overrides
    ) -> None:
        self.profile = get_profile(profile, **overrides)
        self.nthread = check_nthread(nthread)
        p = self.profile
        self._engine = RolloutEngine(p, self.nthread)  # the rollout engine of every batched throw
        self.model = self._engine.model
        self.layout = self._engine.layout
        self.n_steps = p.n_control_steps
        self.n_params = p.n_params
        self.jacobian = score_jacobian(p)  # (T, 2, P)
        self.jacobian.setflags(write=False)

    def __repr__(self) -> str:
        return f"StepBasedThrow(profile={self.profile.name!r}, nthread={self.nthread})"

    # ------------------------------------------------------------- validation
    def _check(self, thetas, noise) -> tuple[np.ndarray, np.ndarray]:
        p = self.n_params
        th = validate.array("thetas", thetas, finite=False)
        if th.ndim == 1:
            th = th[None]
        if th.ndim != 2 or th.shape[1] != p or th.shape[0] == 0:
            raise ParameterError("thetas", f"expected shape (B, {p}) or ({p},), got {th.shape}")
        if not np.all(np.isfinite(th)):
            raise ParameterError("thetas", "contains NaN or inf")
        eps = validate.array("noise", noise, finite=False)
        want = (th.shape[0], self.n_steps, 2)
        if eps.shape != want:
            if th.shape[0] == 1 and eps.ndim == 3 and eps.shape[1:] == want[1:]:
                th = np.repeat(th, eps.shape[0], axis=0)
            else:
                raise ParameterError("noise", f"expected shape {want}, got {eps.shape}")
        if not np.all(np.isfinite(eps)):
            raise ParameterError("noise", "contains NaN or inf")
        return th, eps

    # -------------------------------------------------------------- simulation
    def _references(self, thetas: np.ndarray, noise: np.ndarray):
        p = self.profile
        t = self.n_steps
        traj = dmp.trajectories(thetas, p.dmp, validate=False)
        # A PD-target offset of eps / Kp is a torque eps added to the PD law.
        return traj.q[:, :t] + noise / p.kp, traj.qd[:, :t]

    def simulate(self, thetas: np.ndarray, noise: np.ndarray, *, record: bool = False) -> NoisyBatch:
        """Run throws with given torque noise.

        Parameters
        ----------
        thetas : array_like, shape (B, 10) or (10,)
            DMP weights per episode (one row is broadcast over the noise batch).
        noise : array_like, shape (B, T, 2)
            Torque noise ``eps_t`` (N m) per episode, control step and joint.
        record : bool
            Keep the per-step torques and arm states (for tests and plots).

        Raises
        ------
        ParameterError
            Wrong shapes or non-finite entries.
        """
        p, lay = self.profile, self.layout
        record = validate.flag("record", record)
        thetas, noise = self._check(thetas, noise)
        q_des, qd_des = self._references(thetas, noise)
        with self._engine.lock:
            sim = self._engine.simulate(q_des, qd_des)
            states, sens = sim.concatenated()
        b, k, t = thetas.shape[0], p.n_substeps, self.n_steps
        u_phys = sens[:, :, lay.torque].reshape(b, t, k, 2)
        with np.errstate(over="ignore", invalid="ignore"):
            step_usq = (u_phys * u_phys).reshape(b, t, 2 * k).sum(axis=2)
        rewards, parts = scoring.score(p, step_usq.sum(axis=1),
                                       states[:, -1, lay.state.ball_q], sim.diverged)
        bad = parts["diverged"]
        step_rewards = -scoring.torque_cost(p, step_usq)
        step_rewards[:, -1] -= parts["distance_cost"]
        if bad.any():
            step_rewards[bad] = 0.0
            step_rewards[bad, -1] = scoring.DIVERGENCE_PENALTY
        torque_cost, distance_cost, ball = (parts["torque_cost"], parts["distance_cost"],
                                            parts["ball_final"])
        u = q = qd = None
        if record:
            u = u_phys.mean(axis=2)
            init = np.broadcast_to(self._engine.initial, (b, 1, lay.nstate))
            pts = np.concatenate([init, states[:, k - 1 :: k]], axis=1)[:, :t]
            q, qd = pts[:, :, lay.state.arm_q], pts[:, :, lay.state.arm_v]
        return NoisyBatch(rewards, step_rewards, torque_cost, distance_cost, ball, bad, noise,
                          u, q, qd)

    def sample(
        self,
        thetas: np.ndarray,
        sigma: float,
        rng: int | np.random.Generator,
        n: int | None = None,
        *,
        record: bool = False,
    ) -> NoisyBatch:
        """Draw ``eps_t ~ N(0, sigma^2 I)`` per step and run the throws.

        Parameters
        ----------
        thetas : array_like (B, 10) or (10,)
            Mean-policy parameters per episode; a single row with ``n`` repeats it.
        sigma : float
            Torque noise standard deviation (N m), >= 0 (0 reproduces the noise-free throw).
        rng : int or numpy.random.Generator
        n : int or None
            Number of episodes when ``thetas`` is a single row.
        """
        sigma = _sigma(sigma, allow_zero=True)
        validate.flag("record", record)
        th = validate.array("thetas", thetas, ndim=(1, 2), finite=False)
        if th.ndim == 1:
            n = 1 if n is None else validate.positive_int("n", n)
            th = np.broadcast_to(th, (n, th.shape[0]))
        elif n is not None:
            raise ParameterError("n", "only with a single row of thetas")
        validate.check_memory("n" if n is not None else "thetas",
                              th.shape[0] * self.n_steps * 2 * 8, "the noise of the episodes")
        rng = np.random.default_rng(
            rng if isinstance(rng, np.random.Generator) else validate.seed("rng", rng))
        eps = sigma * rng.standard_normal((th.shape[0], self.n_steps, 2))
        return self.simulate(th, eps, record=record)

    def scores(self, noise: np.ndarray, sigma: float) -> np.ndarray:
        """Per-step scores ``d log pi(u_t | s_t) / d theta = M_t^T eps_t / sigma^2``, ``(B, T, P)``."""
        sigma = _sigma(sigma)
        eps = validate.array("noise", noise, finite=False)
        if eps.ndim != 3 or eps.shape[1:] != (self.n_steps, 2):
            raise ParameterError("noise", f"expected shape (B, {self.n_steps}, 2), got {eps.shape}")
        return np.einsum("tjp,btj->btp", self.jacobian, eps) / sigma**2


def _sigma(sigma: float, *, allow_zero: bool = False, name: str = "sigma") -> float:
    """A torque-noise spread (N m), at most the data readers' magnitude bound."""
    check = validate.non_negative if allow_zero else validate.positive
    return check(name, sigma, maximum=MAX_ABS)
