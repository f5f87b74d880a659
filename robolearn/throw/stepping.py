"""Step-based throws, one control step at a time: the one engine of every step-based env.

:class:`ThrowStepper` holds ``num_envs`` throws as full-physics states and advances all of
them by one control step (``n_substeps`` physics steps) in one native
:func:`mujoco.rollout` call. Its rules are the task's, each written once: the controls of
an action, the profile's hold and release, the divergence rule, the per-step reward and
the observation (with the course's ball convention). The Gymnasium single env
(``num_envs=1``), the Gymnasium vector env and the dm_control task all run on it; the
dm_control :class:`~robolearn.throw.dmc.Physics` advances its data through
:meth:`StepEngine.advance`, the same integration. With ``mode="offset"`` and zero
actions the step rewards sum to :meth:`robolearn.throw.ThrowEnv.reward` of
``base_theta`` (tested).

Action modes
------------
``"offset"``
    Offsets (rad) added to the desired joint angles of the DMP of
    ``base_theta`` at this step; the PD law tracks the shifted reference.
``"torque"``
    Joint torques (N m) applied directly; the PD actuators become plain
    motors (position actuators with gain 1, no bias, velocity actuators off).
    The physical profile still adds its native gravity compensation.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from robolearn import dmp, validate
from robolearn.errors import ArgumentTypeError, ParameterError
from robolearn.mjwarn import captured_warnings
from robolearn.throw import hold, scoring
from robolearn.throw.model import ThrowLayout, initial_state, set_torque_mode
from robolearn.throw.profiles import ThrowProfile
from robolearn.throw.strategy import strategy_of

__all__ = ["ACTION_BOUNDS", "MODES", "StepEngine", "StepOutcome", "ThrowStepper",
           "action_bound_for", "check_mode", "set_torque_mode"]

MODES = ("offset", "torque")

#: Default half-width of a step-based env's action box, per mode: joint-angle offsets of
#: 1 rad, joint torques of 2000 N m (the one definition; Gymnasium and dm_control use it).
ACTION_BOUNDS = {"offset": 1.0, "torque": 2000.0}

#: Commands beyond MuJoCo's control range are cut here: |u| > 1e8 diverges anyway.
_CTRL_LIMIT = 1e9


def check_mode(mode: str) -> str:
    """``mode`` if it is one of :data:`MODES`; else :class:`ParameterError`."""
    if mode not in MODES:
        raise ParameterError("mode", f"must be one of {', '.join(MODES)}, got {mode!r}")
    return mode


def action_bound_for(mode: str, value: float | None = None) -> float:
    """Half-width of the action box: ``value`` (a finite number > 0) or the mode's default."""
    if value is None:
        return ACTION_BOUNDS[check_mode(mode)]
    return validate.positive("action_bound", value)


class StepEngine:
    """Advances batches of throw states by physics steps under constant controls.

    The one integration of the step-based throws: :func:`mujoco.rollout` for the whole
    batch (no Python loop over the throws), the joint torques of every physics step
    recorded (sensors of its start, as :func:`mujoco.rollout` returns them). The profile's
    strategy gives the hold: in the physical profile the physics steps that start before
    the release time run on the held model (the ball rigidly part of link 2,
    :mod:`robolearn.throw.hold`) and come back in the flight model's layout with the ball
    on the tip; a release inside the steps switches models there. States keep the flight
    model's layout throughout.

    Parameters
    ----------
    profile : ThrowProfile
    model : MjModel
        The configured flight model (torque mode included).
    nthread : int
        Rollout threads (0: the calling thread).
    """

    def __init__(self, profile: ThrowProfile, model: mujoco.MjModel, nthread: int = 0) -> None:
        self.profile = profile
        self.model = model
        self.layout = ThrowLayout.of(model)
        self.initial = initial_state(model, profile, self.layout)
        self.initial.setflags(write=False)
        self._runner = mj_rollout.Rollout(nthread=nthread)
        nd = max(nthread, 1)
        self._datas = [mujoco.MjData(model) for _ in range(nd)]
        self._held = strategy_of(profile).held_model(profile, model)
        if self._held is not None:
            self._held_datas = [mujoco.MjData(self._held) for _ in range(nd)]
        self._buffers: dict[tuple, np.ndarray] = {}

    def _buf(self, key: tuple, shape: tuple[int, ...]) -> np.ndarray:
        if key not in self._buffers:
            self._buffers[key] = np.empty(shape)
        return self._buffers[key]

    def _roll(self, model, datas, x0, ctrl, states, sens) -> None:
        self._runner.rollout([model] * x0.shape[0], datas, x0, ctrl,
                             control_spec=self.layout.control_spec, skip_checks=True,
                             nstep=ctrl.shape[1], state=states, sensordata=sens)

    def advance(self, states: np.ndarray, ctrl: np.ndarray,
                nstep: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``nstep`` physics steps (default ``n_substeps``) of every state.

        Parameters
        ----------
        states : ndarray (B, nstate)
            Full-physics states (flight layout).
        ctrl : ndarray (B, nu)
            Actuator controls, held over the steps.

        Returns
        -------
        states : ndarray (B, nstep, nstate)
            The state after each physics step (a buffer reused by the next call).
        torques : ndarray (B, nstep, 2)
            The joint torques of each physics step.
        """
        lay, model = self.layout, self.model
        k = self.profile.n_substeps if nstep is None else validate.positive_int("nstep", nstep)
        # the rollout skips its own checks: shapes are checked here
        states = validate.array("states", states, shape=(None, lay.nstate), finite=False)
        batch = states.shape[0]
        ctrl = validate.array("ctrl", ctrl, shape=(batch, model.nu), finite=False)
        validate.check_memory("nstep", 8 * batch * k * (lay.nstate + model.nsensordata + model.nu),
                              f"{k} physics steps of {batch} throws")
        control = np.ascontiguousarray(np.broadcast_to(ctrl[:, None], (batch, k, model.nu)))
        out = self._buf(("s", batch, k), (batch, k, lay.nstate))
        sens = self._buf(("e", batch, k), (batch, k, model.nsensordata))
        with captured_warnings():
            if self._held is None:
                self._roll(model, self._datas, states, control, out, sens)
            else:
                self._advance_held(states, control, out, sens)
        return out, sens[:, :, lay.torque]

    def _advance_held(self, states, control, out, sens) -> None:
        """The physical profile: held steps first (held model), then the flight."""
        lay, k = self.layout, control.shape[1]
        times = states[:, 0][:, None] + self.model.opt.timestep * np.arange(k)
        held = np.count_nonzero(hold.holds(self.profile, times), axis=1)  # held steps first
        for h in np.unique(held):
            rows = np.flatnonzero(held == h)
            x0 = states[rows]
            st = np.empty((len(rows), k, lay.nstate))
            se = np.empty((len(rows), k, self.model.nsensordata))
            if h > 0:
                hst = np.empty((len(rows), h, hold.HELD_NSTATE))
                hse = np.empty((len(rows), h, self.model.nsensordata))
                self._roll(self._held, self._held_datas, hold.held_states(x0, lay.state),
                           np.ascontiguousarray(control[rows, :h]), hst, hse)
                st[:, :h], se[:, :h] = hold.flight_states(hst, lay.state, lay.nstate), hse
                x0 = st[:, h - 1]
            if h < k:
                fst = np.empty((len(rows), k - h, lay.nstate))
                fse = np.empty((len(rows), k - h, self.model.nsensordata))
                self._roll(self.model, self._datas, np.ascontiguousarray(x0),
                           np.ascontiguousarray(control[rows, h:]), fst, fse)
                st[:, h:], se[:, h:] = fst, fse
            out[rows], sens[rows] = st, se

    def close(self) -> None:
        """Shut the rollout threads down."""
        self._runner.close()


@dataclass(frozen=True)
class StepOutcome:
    """What one control step gave, per throw (arrays of length B).

    Attributes
    ----------
    reward : ndarray (B,)
        ``-torque_cost`` of the step, minus the distance cost on the last step; the
        divergence penalty where the physics blew up.
    done : ndarray (B,) of bool
        Last step, or diverged.
    diverged : ndarray (B,) of bool
    torque_cost : ndarray (B,)
        This step's torque cost (inf where diverged).
    distance_cost : ndarray (B,)
        On the last step the distance cost, else 0 (inf where diverged).
    u : ndarray (B, 2)
        Joint torques of the step (mean over its physics steps, N m).
    """

    reward: np.ndarray
    done: np.ndarray
    diverged: np.ndarray
    torque_cost: np.ndarray
    distance_cost: np.ndarray
    u: np.ndarray


class ThrowStepper:
    """``num_envs`` step-based throws and the task's rules on them.

    The rules (:meth:`controls`, :meth:`finish`, :meth:`reward`, :meth:`observation`)
    take the states they act on, so the dm_control task applies them to its physics; the
    stepper's own states (:attr:`states`, :meth:`reset`, :meth:`step`) serve the
    Gymnasium envs.

    Parameters
    ----------
    profile : ThrowProfile
    model : MjModel
        Built from the profile's MJCF and configured
        (:func:`robolearn.throw.model.configure_model`, plus :func:`set_torque_mode`
        for ``mode="torque"``).
    mode : {"offset", "torque"}
    base_theta : ndarray (10,) or None
        DMP parameters of the reference trajectory (``"offset"`` mode); None = zeros.
    num_envs : int
        Number of throws held and stepped together.
    nthread : int
        Rollout threads (0: the calling thread).
    engine : StepEngine or None
        The engine to step on (the dm_control physics' own); None builds one for ``model``.
    """

    def __init__(
        self,
        profile: ThrowProfile,
        model: mujoco.MjModel,
        mode: str = "offset",
        base_theta: np.ndarray | None = None,
        num_envs: int = 1,
        nthread: int = 0,
        engine: StepEngine | None = None,
    ) -> None:
        self.profile = profile
        self.mode = check_mode(mode)
        if base_theta is None:
            base_theta = np.zeros(profile.n_params)
        base_theta = np.asarray(base_theta, dtype=float)
        if base_theta.shape != (profile.n_params,) or not np.all(np.isfinite(base_theta)):
            raise ParameterError("base_theta", f"must be {profile.n_params} finite numbers")
        self.base_theta = base_theta
        traj = dmp.trajectories(base_theta, profile.dmp)
        self.q_des, self.qd_des = traj.q[0], traj.qd[0]
        self.n_steps = profile.n_control_steps
        self.num_envs = validate.positive_int("num_envs", num_envs)
        self.engine = StepEngine(profile, model, nthread) if engine is None else engine
        self.model, self.layout = model, self.engine.layout
        self.strategy = strategy_of(profile)
        n = self.num_envs
        self.states = np.tile(self.engine.initial, (n, 1))
        self.step_index = np.zeros(n, dtype=int)
        self.torque_cost = np.zeros(n)
        self.distance_cost = np.zeros(n)
        self.diverged = np.zeros(n, dtype=bool)

    # ------------------------------------------------------------- argument checks
    def _steps(self, name: str, value) -> np.ndarray:
        """Control-step counts: a 1-D array of integers >= 0."""
        if value is None or isinstance(value, str | bytes):
            raise ArgumentTypeError(name, f"must be an array of step counts, got "
                                    f"{type(value).__name__}")
        arr = np.asarray(value)
        if arr.ndim != 1 or not np.issubdtype(arr.dtype, np.integer) or (
                arr.size and arr.min() < 0):
            raise ParameterError(name, f"must be a 1-D array of integers >= 0, got "
                                 f"{arr.dtype} of shape {arr.shape}")
        return arr

    def _rows(self, name: str, value, rows: int, tail: tuple) -> np.ndarray:
        """An array of shape ``(rows, *tail)`` (``None`` in ``tail``: any size)."""
        return validate.array(name, value, shape=(rows, *tail), finite=False)

    def _states(self, name: str, value, rows: int, *middle) -> np.ndarray:
        return self._rows(name, value, rows, (*middle, self.layout.nstate))

    # ------------------------------------------------------------------ rules
    def controls(self, step_index: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Actuator controls (B, nu) of ``actions`` (B, 2) at control steps ``step_index``."""
        step_index = self._steps("step_index", step_index)
        actions = self._rows("actions", actions, len(step_index), (2,))
        a = np.clip(actions, -_CTRL_LIMIT, _CTRL_LIMIT)
        lay = self.layout
        ctrl = np.zeros((a.shape[0], self.model.nu))
        if self.mode == "offset":
            i = np.minimum(step_index, self.n_steps - 1)
            ctrl[:, lay.act_pos] = self.q_des[i] + a
            ctrl[:, lay.act_vel] = self.qd_des[i]
        else:
            ctrl[:, lay.act_pos] = a
        return ctrl

    def released(self, steps_done: np.ndarray, time: np.ndarray) -> np.ndarray:
        """Whether the ball flies after ``steps_done`` control steps (time ``time``), (B,)."""
        steps_done = self._steps("steps_done", steps_done)
        time = self._rows("time", time, len(steps_done), ())
        after = self.strategy.released(self.profile, steps_done - 1, time)
        return np.asarray(after, dtype=bool) & (steps_done > 0)

    def finish(self, step_index: np.ndarray, states: np.ndarray) -> np.ndarray:
        """States at the end of control step ``step_index``, with the release done.

        The strategy says when the ball is released and what that does: the course's
        hand-over at the end of step ``release_step``
        (:func:`~robolearn.throw.kinematics.release_ball`); the physical release is the
        engine's switch from the held to the flight model.
        """
        step_index = self._steps("step_index", step_index)
        states = self._states("states", states, len(step_index))
        t = states[:, 0]
        new = self.released(step_index + 1, t) & ~self.released(step_index,
                                                                t - self.profile.control_dt)
        if not new.any():
            return states
        states = states.copy()
        states[new] = self.strategy.release(self.profile, states[new], self.layout.state,
                                            self.model.opt.timestep)
        return states

    def reward(self, steps_done: np.ndarray, substates: np.ndarray,
               torques: np.ndarray, final: np.ndarray) -> StepOutcome:
        """Reward, termination and costs of one control step.

        Parameters
        ----------
        steps_done : ndarray (B,) of int
            Control steps completed with this one (1 .. 99).
        substates : ndarray (B, k, nstate)
            States after each physics step of the control step.
        torques : ndarray (B, k, 2)
            Joint torques of each physics step.
        final : ndarray (B, nstate)
            The state at the end of the step (after :meth:`finish`).
        """
        steps_done = self._steps("steps_done", steps_done)
        b = len(steps_done)
        substates = self._states("substates", substates, b, None)
        torques = self._rows("torques", torques, b, (substates.shape[1], 2))
        final = self._states("final", final, b)
        p = self.profile
        usq = 0.0
        for s in range(torques.shape[1]):  # per physics step ||u||^2, summed in step order
            u = torques[:, s]
            with np.errstate(over="ignore", invalid="ignore"):
                usq = usq + np.matmul(u[:, None, :], u[:, :, None])[:, 0, 0]
        step_torque = scoring.torque_cost(p, usq)
        # The divergence rule of every throw, on this control step's states and torques.
        shifted = substates.copy()
        shifted[:, :, 0] -= ((steps_done - 1) * p.control_dt)[:, None]
        bad = scoring.diverged([(shifted, torques)], p.control_dt)
        done = (steps_done >= self.n_steps) | bad
        last = done & ~bad
        dist = np.zeros(len(bad))
        if last.any():
            dist[last] = scoring.distance_cost(p, final[last][:, self.layout.state.ball_q])
        reward = -step_torque - dist
        reward[bad] = scoring.DIVERGENCE_PENALTY
        with np.errstate(invalid="ignore", over="ignore"):
            u_mean = torques.mean(axis=1)
        return StepOutcome(reward, done, bad, np.where(bad, np.inf, step_torque),
                           np.where(bad, np.inf, dist), u_mean)

    def ball(self, states: np.ndarray, step_index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ball position and velocity (B, 2) as reported (the strategy's convention)."""
        step_index = self._steps("step_index", step_index)
        states = self._states("states", states, len(step_index))
        released = self.released(step_index, states[:, 0])
        return self.strategy.ball(self.profile, states, self.layout.state, released)

    def observation(self, states: np.ndarray, step_index: np.ndarray) -> np.ndarray:
        """``[q1, q2, qd1, qd2, ball_x, ball_z, ball_vx, ball_vz, t]`` (B, 9)."""
        step_index = self._steps("step_index", step_index)
        states = self._states("states", states, len(step_index))
        cols = self.layout.state
        pos, vel = self.ball(states, step_index)
        t = (step_index * self.profile.control_dt)[:, None]
        return np.concatenate([states[:, cols.arm_q], states[:, cols.arm_v], pos, vel, t],
                              axis=1)

    # ---------------------------------------------------------- own episodes
    def reset(self, rows=slice(None)) -> None:
        """Put the throws ``rows`` at the DMP start, the ball on the end effector."""
        if not isinstance(rows, slice):
            if isinstance(rows, np.ndarray) and rows.dtype == bool:
                if rows.shape != (self.num_envs,):
                    raise ParameterError("rows", f"a mask needs {self.num_envs} values, got "
                                         f"shape {rows.shape}")
            else:
                ids = self._steps("rows", np.atleast_1d(rows) if isinstance(
                    rows, int | np.integer) and not isinstance(rows, bool) else rows)
                if ids.size and ids.max() >= self.num_envs:
                    raise ParameterError("rows", f"must lie in [0, {self.num_envs}), got "
                                         f"{ids.max()}")
        self.states[rows] = self.engine.initial
        self.step_index[rows] = 0
        self.torque_cost[rows] = 0.0
        self.distance_cost[rows] = 0.0
        self.diverged[rows] = False

    def step(self, actions: np.ndarray, live: np.ndarray | None = None) -> StepOutcome:
        """Advance every throw by one control step under ``actions`` (B, 2).

        ``live``: the throws whose step counts (default all); the others keep their state
        and get reward 0 (all rows are simulated, one native call).
        """
        n = self.num_envs
        actions = validate.array("actions", actions, finite=False)
        if actions.size != 2 * n:
            raise ParameterError("actions", f"must have shape ({n}, 2), got {actions.shape}")
        if live is None:
            live = np.ones(n, dtype=bool)
        elif not (isinstance(live, np.ndarray) and live.dtype == bool and live.shape == (n,)):
            raise ParameterError("live", f"must be a boolean array of shape ({n},)")
        ctrl = self.controls(self.step_index, actions.reshape(n, 2))
        sub, torques = self.engine.advance(self.states, ctrl)
        steps_done = self.step_index + 1
        final = self.finish(self.step_index, sub[:, -1])
        out = self.reward(steps_done, sub, torques, final)
        self.states[live] = final[live]
        self.step_index[live] = steps_done[live]
        self.torque_cost[live] += out.torque_cost[live]
        self.distance_cost[live] = out.distance_cost[live]
        self.diverged[live] = out.diverged[live]
        dead = ~live
        return StepOutcome(np.where(dead, 0.0, out.reward), out.done & live,
                           out.diverged & live, out.torque_cost, out.distance_cost, out.u)

    def own_observation(self) -> np.ndarray:
        """:meth:`observation` of the stepper's own throws (NaN and inf as 0)."""
        obs = self.observation(self.states, self.step_index)
        return np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)

    def close(self) -> None:
        """Shut the rollout threads down."""
        self.engine.close()
