"""Batched, headless simulation of the ball throw: :class:`ThrowEnv`.

``ThrowEnv(profile)`` maps DMP parameter vectors ``theta`` (10 numbers: five
basis weights per joint, joint 1 first) to rewards. A batch is simulated in
one go: the DMP's desired trajectories come from one linear map
(:func:`robolearn.dmp.trajectories`), they become the open-loop controls of
the position and velocity actuators (the PD law runs inside MuJoCo), and the
rollout engine (:mod:`robolearn.throw._engine`) integrates all episodes in
native code. Scores and divergence follow :mod:`robolearn.throw.scoring`: a
diverged episode gets :data:`~robolearn.throw.scoring.DIVERGENCE_PENALTY`, below
every finite score, and its parts say so; rewards are never NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn import dmp, validate
from robolearn.errors import ParameterError
from robolearn.throw import scoring
from robolearn.throw._engine import EngineUser, RolloutEngine, check_nthread
from robolearn.throw.kinematics import forward_kinematics, jacobian
from robolearn.throw.model import build_model, configure_model
from robolearn.throw.profiles import ThrowProfile, get_profile

__all__ = [
    "ThrowBatch",
    "ThrowEnv",
    "ThrowRollout",
    "build_model",
    "configure_model",
    "forward_kinematics",
    "jacobian",
]


@dataclass(frozen=True)
class ThrowBatch:
    """Outcome of a batch of throws (each array has length B on its first axis).

    Attributes
    ----------
    rewards : ndarray (B,)
        ``-torque_cost - distance_cost``, or the divergence penalty.
    torque_cost : ndarray (B,)
        ``torque_weight * sum_i ||u_i||^2`` (inf where diverged).
    distance_cost : ndarray (B,)
        ``distance_weight * ||target - ball_final||^2`` (inf where diverged).
    ball_final : ndarray (B, 2)
        Ball position (x, z) at the last step (m; NaN where diverged).
    diverged : ndarray (B,) of bool
        The physics blew up; ``rewards`` holds the penalty there.

    Iterating gives ``(rewards, diverged)``, the objective protocol of policy search.
    """

    rewards: np.ndarray
    torque_cost: np.ndarray
    distance_cost: np.ndarray
    ball_final: np.ndarray
    diverged: np.ndarray

    def __iter__(self):
        return iter((self.rewards, self.diverged))


@dataclass(frozen=True)
class ThrowRollout:
    """One throw in full, sampled at the 100 control points (0, 0.01, ..., 0.99 s).

    Attributes
    ----------
    time : ndarray (100,)
    q, qd : ndarray (100, 2)
        Joint angles (rad) and velocities (rad/s).
    q_des, qd_des : ndarray (100, 2)
        DMP's desired angles and velocities.
    u : ndarray (99, 2)
        Joint torques applied on each control step (N m; for the physical
        profile, the mean over its physics steps).
    ball_pos, ball_vel : ndarray (100, 2)
        Ball position (x, z) and velocity.
    ee_pos : ndarray (100, 2)
        End-effector position.
    release_index : int
        First index at which the ball flies free.
    reward, torque_cost, distance_cost : float
    ball_final : ndarray (2,)
    diverged : bool
    target : ndarray (2,)
    profile : str
    diverged_index : int or None
        Diverged throw: the control step (1-based) in which the physics blew up, which is
        also the index of the first NaN sample; None otherwise.
    """

    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    u: np.ndarray
    ball_pos: np.ndarray
    ball_vel: np.ndarray
    ee_pos: np.ndarray
    release_index: int
    reward: float
    torque_cost: float
    distance_cost: float
    ball_final: np.ndarray
    diverged: bool
    target: np.ndarray
    profile: str
    diverged_index: int | None = None

    def summary(self) -> dict:
        """The scalar outcome as a JSON-friendly dict (the CLI's ``--json`` keys)."""
        return {
            "profile": self.profile,
            "reward": float(self.reward),
            "ball_final": [float(v) for v in self.ball_final],
            "torque_cost": float(self.torque_cost),
            "distance_cost": float(self.distance_cost),
            "diverged": bool(self.diverged),
            "diverged_at_step": self.diverged_index,
        }


class ThrowEnv(EngineUser):
    """The ball-throwing task, batched through :func:`mujoco.rollout`.

    Parameters
    ----------
    profile : str or ThrowProfile
        ``"course"`` (default; exactly the course's simulation) or ``"physical"``.
    nthread : int or None
        Threads of the persistent rollout pool; None uses ``os.cpu_count()``
        (at most 8). Batches smaller than 8 (course profile: 64) run on the calling
        thread.
    **overrides
        Fields of :class:`~robolearn.throw.profiles.ThrowProfile` to change,
        e.g. ``torque_limit=50.0`` or ``ground=True`` for ``physical``.

    Examples
    --------
    >>> env = ThrowEnv("course")
    >>> round(env.reward(np.zeros(10)), 2)
    -210403.84
    >>> rewards, diverged = env.evaluate(np.zeros((3, 10)))
    """

    def __init__(
        self, profile: str | ThrowProfile = "course", *, nthread: int | None = None, **overrides
    ) -> None:
        self.profile = get_profile(profile, **overrides)
        self.nthread = check_nthread(nthread)
        self._engine = RolloutEngine(self.profile, self.nthread)
        self.model = self._engine.model
        self.layout = self._engine.layout

    @property
    def engine(self) -> RolloutEngine:
        """The rollout engine (runners, buffers, packed models) this env runs on."""
        return self._engine

    @property
    def initial_state(self) -> np.ndarray:
        """Full-physics state at t = 0 (read-only)."""
        return self._engine.initial

    def __repr__(self) -> str:
        return f"ThrowEnv(profile={self.profile.name!r}, nthread={self.nthread})"

    # ------------------------------------------------------------- validation
    def _thetas(self, thetas, name: str = "thetas") -> np.ndarray:
        n = self.profile.n_params
        arr = validate.array(name, thetas, finite=False)
        if arr.ndim != 2 or arr.shape[1] != n or arr.shape[0] == 0:
            raise ParameterError(name, f"expected shape (B, {n}) with B >= 1, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr))[0]
            raise ParameterError(name, f"contains NaN or inf (first at index {tuple(bad)})")
        return arr

    def _theta(self, theta) -> np.ndarray:
        n = self.profile.n_params
        arr = validate.array("theta", theta, finite=False)
        if arr.shape != (n,):
            raise ParameterError("theta", f"expected {n} numbers, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ParameterError("theta", "contains NaN or inf")
        return arr[None]

    # -------------------------------------------------------------- simulation
    def controls(self, thetas: np.ndarray) -> tuple[dmp.DMPTrajectories, np.ndarray]:
        """DMP trajectories of ``thetas`` and the one-throw-per-model rollout controls they give."""
        traj = dmp.trajectories(self._thetas(thetas), self.profile.dmp, validate=False)
        return traj, self._engine.controls(traj.q, traj.qd)

    def _score(self, sim) -> ThrowBatch:
        reward, parts = scoring.score(self.profile, sim.torque_sq, sim.ball, sim.diverged)
        return ThrowBatch(reward, parts["torque_cost"], parts["distance_cost"],
                          parts["ball_final"], parts["diverged"])

    # ---------------------------------------------------------------- public API
    def evaluate(self, thetas: np.ndarray) -> ThrowBatch:
        """Simulate a batch of throws and return rewards, costs, final ball and flags.

        The result unpacks as ``rewards, diverged = env.evaluate(thetas)``.

        Parameters
        ----------
        thetas : array_like, shape (B, 10)
            DMP weights, one row per episode (``[:, 0:5]`` joint 1, ``[:, 5:10]`` joint 2).

        Raises
        ------
        ParameterError
            Wrong shape, or a NaN/inf entry.
        """
        thetas = self._thetas(thetas)
        traj = dmp.trajectories(thetas, self.profile.dmp, validate=False)
        with self._engine.lock:
            return self._score(self._engine.simulate(traj.q, traj.qd))

    def rewards(self, thetas: np.ndarray) -> np.ndarray:
        """Rewards of a batch of throws, shape (B,) (see :meth:`evaluate`)."""
        return self.evaluate(thetas).rewards

    def reward(self, theta: np.ndarray) -> float:
        """Reward of one throw, ``theta`` of shape (10,)."""
        return float(self.evaluate(self._theta(theta)).rewards[0])

    def getReward(self, theta: np.ndarray) -> float:  # the course's name
        """Alias of :meth:`reward` so the course's scripts run unchanged."""
        return self.reward(theta)

    def rollout(self, theta: np.ndarray) -> ThrowRollout:
        """Simulate one throw and return its whole trajectory (see :class:`ThrowRollout`).

        A diverged throw keeps its samples up to the divergence (``diverged_index``);
        later samples are NaN.
        """
        theta = self._theta(theta)
        p, lay = self.profile, self.layout
        traj = dmp.trajectories(theta, self.profile.dmp, validate=False)
        with self._engine.lock:
            sim = self._engine.simulate(traj.q, traj.qd)
            score = self._score(sim)
            states, sens = sim.concatenated()
        k = p.n_substeps
        n = p.dmp.n_steps
        cols = lay.state
        # Control-point samples: the initial state, then every k-th physics state.
        pts = np.concatenate([self.initial_state[None], states[0, k - 1 :: k]], axis=0)[:n]
        u = sens[0][:, lay.torque].reshape(p.n_control_steps, k, 2).mean(axis=1)
        diverged_index = None
        if score.diverged[0]:
            bad = scoring.diverged_steps(states, sens[:, :, lay.torque], self.model.opt.timestep)[0]
            first = int(np.argmax(bad)) if bad.any() else len(bad) - 1
            diverged_index = first // k + 1  # first control point after the bad physics step
            pts = pts.copy()
            pts[diverged_index:] = np.nan
            u[first // k :] = np.nan
        q, qd = pts[:, cols.arm_q], pts[:, cols.arm_v]
        ee = forward_kinematics(q)
        ball, ball_vel, release = self._engine.strategy.rollout_ball(
            p, q, qd, pts[:, cols.ball_q].copy(), pts[:, cols.ball_v].copy(),
            self.model.opt.timestep)
        return ThrowRollout(
            time=p.dmp.time.copy(),
            q=q,
            qd=qd,
            q_des=traj.q[0].copy(),
            qd_des=traj.qd[0].copy(),
            u=u,
            ball_pos=ball,
            ball_vel=ball_vel,
            ee_pos=ee,
            release_index=release,
            reward=float(score.rewards[0]),
            torque_cost=float(score.torque_cost[0]),
            distance_cost=float(score.distance_cost[0]),
            ball_final=score.ball_final[0].copy(),
            diverged=bool(score.diverged[0]),
            target=np.asarray(p.target, dtype=float),
            profile=p.name,
            diverged_index=diverged_index,
        )
