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

import os
import threading
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from robolearn import dmp
from robolearn.errors import ParameterError
from robolearn.mjwarn import captured_warnings
from robolearn.throw.env import build_model, release_ball
from robolearn.throw.profiles import DIVERGENCE_BOUND, DIVERGENCE_PENALTY, ThrowProfile, get_profile
from robolearn.throw.stepping import ThrowStepper

__all__ = ["NoisyBatch", "StepBasedThrow", "log_policy", "mean_torque", "score_jacobian"]

_FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
_CTRL = mujoco.mjtState.mjSTATE_CTRL.value
_EQ_ACTIVE = mujoco.mjtState.mjSTATE_EQ_ACTIVE.value


def score_jacobian(profile: ThrowProfile) -> np.ndarray:
    """``M[t] = d mean_torque_t / d theta`` for every control step, shape ``(T, 2, n_params)``.

    ``M_t = K_p dq^des_t/dtheta + K_d dqd^des_t/dtheta``; joint ``j`` depends on
    its own ``n_basis`` weights only (block structure).
    """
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


class StepBasedThrow:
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
        if nthread is None:
            nthread = min(os.cpu_count() or 1, 8)
        if not isinstance(nthread, int | np.integer) or nthread < 0:
            raise ParameterError("nthread", f"must be a non-negative integer, got {nthread!r}")
        self.nthread = int(nthread)
        p = self.profile
        self.model = build_model(p)
        m = self.model
        self.n_steps = p.n_control_steps
        self.n_params = p.n_params
        self.jacobian = score_jacobian(p)  # (T, 2, P)
        self.jacobian.setflags(write=False)
        # Addresses in the full-physics state vector [time, qpos, qvel, ...].
        self._nstate = mujoco.mj_stateSize(m, _FULLPHYSICS)
        arm = [m.joint(n) for n in ("j1", "j2")]
        self._arm_q = np.array([1 + j.qposadr[0] for j in arm])
        self._arm_v = np.array([1 + m.nq + j.dofadr[0] for j in arm])
        if p.exact_course:
            bx, bz = m.joint("bx"), m.joint("bz")
            self._ball_q = np.array([1 + bx.qposadr[0], 1 + bz.qposadr[0]])
            self._ball_v = np.array([1 + m.nq + bx.dofadr[0], 1 + m.nq + bz.dofadr[0]])
            self._spec = _CTRL
        else:
            adr = m.joint("ball").qposadr[0]
            self._ball_q = np.array([1 + adr, 1 + adr + 2])
            self._ball_v = None
            self._spec = _CTRL | _EQ_ACTIVE
        self._ncontrol = mujoco.mj_stateSize(m, self._spec)
        self._sens_u = np.array([m.sensor_adr[m.sensor(n).id] for n in ("u1", "u2")])
        # Initial state from the stepping engine's reset (arm at the DMP start, ball held).
        data = mujoco.MjData(m)
        ThrowStepper(p, m).reset(m, data)
        self._initial = np.empty(self._nstate)
        mujoco.mj_getState(m, data, self._initial, _FULLPHYSICS)
        if p.exact_course:
            self._eq = None
        else:
            n = p.n_control_steps * p.n_substeps
            t = np.arange(n) * m.opt.timestep
            self._eq = (t < p.release_time - 1e-9).astype(float)
        self._lock = threading.Lock()
        self._runners: dict[str, tuple[mj_rollout.Rollout, list[mujoco.MjData]]] = {}

    def __repr__(self) -> str:
        return f"StepBasedThrow(profile={self.profile.name!r}, nthread={self.nthread})"

    def close(self) -> None:
        """Shut the rollout pool down."""
        for runner, _ in self._runners.values():
            runner.close()
        self._runners = {}

    def __enter__(self) -> StepBasedThrow:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------- validation
    def _check(self, thetas, noise) -> tuple[np.ndarray, np.ndarray]:
        p = self.n_params
        th = np.asarray(thetas, dtype=float)
        if th.ndim == 1:
            th = th[None]
        if th.ndim != 2 or th.shape[1] != p or th.shape[0] == 0:
            raise ParameterError("thetas", f"expected shape (B, {p}) or ({p},), got {th.shape}")
        if not np.all(np.isfinite(th)):
            raise ParameterError("thetas", "contains NaN or inf")
        eps = np.asarray(noise, dtype=float)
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
    def _pool(self, batch: int) -> tuple[mj_rollout.Rollout, list[mujoco.MjData]]:
        # Small batches run on the calling thread: a pool costs more than it saves.
        key = "serial" if batch < 16 or self.nthread <= 1 else "pool"
        if key not in self._runners:
            n = 0 if key == "serial" else self.nthread
            self._runners[key] = (mj_rollout.Rollout(nthread=n),
                                  [mujoco.MjData(self.model) for _ in range(max(n, 1))])
        return self._runners[key]

    def _controls(self, thetas: np.ndarray, noise: np.ndarray) -> np.ndarray:
        p = self.profile
        t = self.n_steps
        traj = dmp.trajectories(thetas, p.dmp, validate=False)
        ctrl = np.empty((thetas.shape[0], t, 4))
        # A PD-target offset of eps / Kp is a torque eps added to the PD law.
        ctrl[:, :, 0:2] = traj.q[:, :t] + noise / p.kp
        ctrl[:, :, 2:4] = traj.qd[:, :t]
        if p.n_substeps > 1:
            ctrl = np.repeat(ctrl, p.n_substeps, axis=1)
        if self._eq is not None:
            full = np.empty((ctrl.shape[0], ctrl.shape[1], self._ncontrol))
            full[:, :, :4] = ctrl
            full[:, :, 4] = self._eq
            ctrl = full
        return ctrl

    def _rollout(self, runner, datas, init, ctrl) -> tuple[np.ndarray, np.ndarray]:
        b, n = ctrl.shape[0], ctrl.shape[1]
        states = np.empty((b, n, self._nstate))
        sens = np.empty((b, n, self.model.nsensordata))
        runner.rollout(
            [self.model] * b, datas, init, np.ascontiguousarray(ctrl), control_spec=self._spec,
            skip_checks=True, nstep=n, state=states, sensordata=sens,
        )  # fmt: skip
        return states, sens

    def _simulate(self, thetas: np.ndarray, noise: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_simulate_quietly` with MuJoCo's instability warnings collected, not printed.

        Diverging episodes are flagged from the states; MuJoCo's own stderr messages
        (and its ``MUJOCO_LOG.TXT``) would only repeat that.
        """
        with captured_warnings():
            return self._simulate_quietly(thetas, noise)

    def _simulate_quietly(self, thetas: np.ndarray, noise: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States after, and sensors during, every physics step: ``(B, n_phys, .)``."""
        p = self.profile
        ctrl = self._controls(thetas, noise)
        init = np.repeat(self._initial[None], thetas.shape[0], axis=0)
        with self._lock:
            runner, datas = self._pool(thetas.shape[0])
            if not p.exact_course:
                return self._rollout(runner, datas, init, ctrl)
            # Course: carry the ball up to the release, hand it over, let it fly.
            n1 = p.release_step + 1
            s1, e1 = self._rollout(runner, datas, init, ctrl[:, :n1])
            mid = release_ball(s1[:, -1], self._arm_q, self._arm_v, self._ball_q,
                               self._ball_v, p.gravity * self.model.opt.timestep)
            if n1 == ctrl.shape[1]:
                return s1, e1
            s2, e2 = self._rollout(runner, datas, mid, ctrl[:, n1:])
        return np.concatenate([s1, s2], axis=1), np.concatenate([e1, e2], axis=1)

    def simulate(self, thetas, noise, *, record: bool = False) -> NoisyBatch:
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
        p = self.profile
        thetas, noise = self._check(thetas, noise)
        states, sens = self._simulate(thetas, noise)
        b, k, t = thetas.shape[0], p.n_substeps, self.n_steps
        u_phys = sens[:, :, self._sens_u].reshape(b, t, k, 2)
        with np.errstate(over="ignore", invalid="ignore"):
            step_usq = np.einsum("btkj,btkj->bt", u_phys, u_phys) / k
            step_rewards = -p.torque_weight * step_usq
            torque_cost = -step_rewards.sum(axis=1)
            ball = states[:, -1, self._ball_q]
            diff = np.asarray(p.target) - ball
            distance_cost = p.distance_weight * np.einsum("bj,bj->b", diff, diff)
            step_rewards[:, -1] -= distance_cost
            rewards = -torque_cost - distance_cost
            expected = states.shape[1] * self.model.opt.timestep
            bad = ~(np.abs(states[:, -1, 0] - expected) <= 1e-6 * max(expected, 1.0))
            bad |= ~(np.abs(states[:, :, 1:]).max(axis=(1, 2)) < DIVERGENCE_BOUND)
            bad |= ~np.isfinite(sens).all(axis=(1, 2)) | ~np.isfinite(rewards)
        if bad.any():
            rewards = np.where(bad, DIVERGENCE_PENALTY, rewards)
            step_rewards[bad] = 0.0
            step_rewards[bad, -1] = DIVERGENCE_PENALTY
        u = q = qd = None
        if record:
            u = u_phys.mean(axis=2)
            pts = np.concatenate([np.repeat(self._initial[None, None], b, 0),
                                  states[:, k - 1 :: k]], axis=1)[:, :t]
            q, qd = pts[:, :, self._arm_q], pts[:, :, self._arm_v]
        return NoisyBatch(rewards, step_rewards, torque_cost, distance_cost, ball, bad, noise,
                          u, q, qd)

    def sample(
        self,
        thetas,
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
        th = np.asarray(thetas, dtype=float)
        if th.ndim == 1:
            if n is None:
                n = 1
            if not isinstance(n, int | np.integer) or n < 1:
                raise ParameterError("n", f"must be an integer >= 1, got {n!r}")
            th = np.broadcast_to(th, (int(n), th.shape[0]))
        rng = np.random.default_rng(rng)
        eps = sigma * rng.standard_normal((th.shape[0], self.n_steps, 2))
        return self.simulate(th, eps, record=record)

    def scores(self, noise: np.ndarray, sigma: float) -> np.ndarray:
        """Per-step scores ``d log pi(u_t | s_t) / d theta = M_t^T eps_t / sigma^2``, ``(B, T, P)``."""
        sigma = _sigma(sigma)
        eps = np.asarray(noise, float)
        if eps.ndim != 3 or eps.shape[1:] != (self.n_steps, 2):
            raise ParameterError("noise", f"expected shape (B, {self.n_steps}, 2), got {eps.shape}")
        return np.einsum("tjp,btj->btp", self.jacobian, eps) / sigma**2


def _sigma(sigma: float, *, allow_zero: bool = False, name: str = "sigma") -> float:
    try:
        s = float(sigma)
    except (TypeError, ValueError):
        raise ParameterError(name, f"must be a number, got {sigma!r}") from None
    if not np.isfinite(s) or s < 0 or (s == 0 and not allow_zero):
        raise ParameterError(name, f"must be a finite number {'>=' if allow_zero else '>'} 0, "
                                   f"got {sigma!r}")
    return s
