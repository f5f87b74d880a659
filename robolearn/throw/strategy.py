"""The two profile strategies: what the course and the physical profile do differently.

:func:`strategy_of` gives a profile's strategy, :class:`CourseStrategy` or
:class:`PhysicalStrategy`; every throw user asks it instead of branching on the profile.
A strategy owns

- **packing**: how many throws go into one MuJoCo model (:attr:`~ProfileStrategy.max_copies`,
  :attr:`~ProfileStrategy.copies_step`, :attr:`~ProfileStrategy.serial_below`) and the
  packed models themselves (:meth:`~ProfileStrategy.new_pack`);
- **segments** of a batched rollout and what happens between them
  (:meth:`~ProfileStrategy.simulate`): the course's hold segment on arms only, the
  hand-over (:func:`robolearn.throw.kinematics.release_ball`), the flight; the physical
  held steps on the held model, the release (:func:`robolearn.throw.hold.ball_states`), the
  flight on the arm and ball models;
- **hold and release of step-based throws** (:class:`robolearn.throw.stepping.
  ThrowStepper` and its :class:`~robolearn.throw.stepping.StepEngine`, on batches of
  states): which model a physics step runs on, when the ball counts as released and what
  happens to the states then, how the ball is reported
  (:meth:`~ProfileStrategy.held_model`, :meth:`~ProfileStrategy.released`,
  :meth:`~ProfileStrategy.release`, :meth:`~ProfileStrategy.ball`);
- the ball of a recorded rollout (:meth:`~ProfileStrategy.rollout_ball`).

The engine (:class:`robolearn.throw.RolloutEngine`) keeps the resources: thread pools,
``MjData``, buffers and the cache of packed models.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robolearn.throw import hold, scoring
from robolearn.throw.kinematics import course_ball, forward_kinematics, release_ball
from robolearn.throw.packed import PackedModel, PackedPhysical
from robolearn.throw.profiles import ThrowProfile
from robolearn.throw.simulation import Simulation, packed_diverged

__all__ = ["COURSE_STRATEGY", "PHYSICAL_STRATEGY", "CourseStrategy", "PhysicalStrategy",
           "ProfileStrategy", "strategy_of"]

_CTRL = mujoco.mjtState.mjSTATE_CTRL.value


class ProfileStrategy:
    """What a profile does its own way (see the module docstring); subclassed per profile.

    Attributes
    ----------
    name : str
    serial_below : int
        Batches smaller than this run on the calling thread (a pool does not pay).
    max_copies : int
        Most throws per packed MuJoCo model.
    copies_step : int
        Copies per packed model are rounded up to a multiple of this.
    """

    name: str
    serial_below: int
    max_copies: int
    copies_step: int

    # ------------------------------------------------------------- batched rollouts
    def new_pack(self, profile: ThrowProfile, model: mujoco.MjModel, copies: int, ball: bool,
                 part: str):
        """A packed model of ``copies`` throws (the engine caches it)."""
        raise NotImplementedError

    def simulate(self, engine, q_des, qd_des, copies: int | None = None,
                 tag: str = "") -> Simulation:
        """Roll a batch on ``engine`` (its resources), in the profile's segments."""
        raise NotImplementedError

    # ----------------------------------------------------------- step-based throws
    def held_model(self, profile: ThrowProfile, model: mujoco.MjModel) -> mujoco.MjModel | None:
        """The model the held physics steps of a step-based throw run on (None: ``model``)."""
        return None

    def released(self, profile: ThrowProfile, step_index, time):
        """Whether the ball counts as released after control step ``step_index`` (time
        ``time`` at its end); scalars or arrays."""
        raise NotImplementedError

    def release(self, profile: ThrowProfile, states: np.ndarray, columns,
                timestep: float) -> np.ndarray:
        """What the release does to the full-physics states (B, nstate) of step-based
        throws (once, when :meth:`released` first holds); returns the states."""
        return states

    def ball(self, profile: ThrowProfile, states: np.ndarray, columns,
             released) -> tuple[np.ndarray, np.ndarray]:
        """The step-based throws' ball position and velocity (B, 2), as reported, from
        full-physics states (B, nstate) and their ``released`` flags (B,)."""
        return states[:, columns.ball_q].copy(), states[:, columns.ball_v].copy()

    def rollout_ball(self, profile: ThrowProfile, q, qd, ball, ball_vel, timestep: float):
        """A recorded rollout's ball (100 control points) as reported and the index of its
        first control point in flight: ``(ball, ball_vel, release_index)``."""
        raise NotImplementedError


class CourseStrategy(ProfileStrategy):
    """The course profile: packed joint-space throws (:class:`~robolearn.throw.packed.
    PackedModel`), the hold segment on arms only, the hand-over at ``release_step``."""

    name = "course"
    serial_below = 64  # measured: up to ~60 throws a pool does not pay
    max_copies = 128  # the cost per throw-step falls up to ~100-150 copies
    copies_step = 8  # few packed models get compiled

    def new_pack(self, profile, model, copies, ball, part):
        return PackedModel(profile, model, copies, ball=ball)

    def simulate(self, engine, q_des, qd_des, copies: int | None = None, tag: str = "") -> Simulation:
        """Course throws, packed: hold segment (steps 0..r), hand-over, flight segment.

        Scores and divergence are read from the packed outputs directly; rows holding a
        diverged throw are run again one throw per model (MuJoCo resets a whole packed
        model when one of its copies blows up).
        """
        p = engine.profile
        batch = q_des.shape[0]
        copies = engine.copies(batch) if copies is None else copies
        pack = engine.pack(copies)
        rows = pack.rows(batch)
        n1 = p.release_step + 1
        if n1 < p.n_control_steps:  # the hold segment needs no ball body (it sits on the tip)
            bounds = [(0, n1), (n1, p.n_control_steps)]
            packs = [engine.pack(copies, ball=False), pack]
        else:
            bounds, packs = [(0, n1)], [pack]
        outs = []
        state = np.broadcast_to(engine.initial, (batch, engine.layout.nstate))
        for i, ((a, b), pk) in enumerate(zip(bounds, packs, strict=True)):
            tag = f"{pk.copies}_{pk.has_ball}_{rows}_{i}"
            x0 = pk.pack_state(state, out=engine.buf("x" + tag, (rows, pk.nstate)))
            u = pk.pack_references(q_des[:, a:b], qd_des[:, a:b],
                                   out=engine.buf("u" + tag, (rows, b - a, pk.model.nu)))
            st = engine.buf("s" + tag, (rows, b - a, pk.nstate))
            se = engine.buf("e" + tag, (rows, b - a, pk.model.nsensordata))
            engine._roll(pk.model, batch, x0, u, st, se, _CTRL)  # the engine's own buffers
            outs.append((st, se))
            if i + 1 < len(bounds):
                state = release_ball(pk.last_states(st, batch), engine.layout.state,
                                     p.gravity * engine.model.opt.timestep)
        bad = packed_diverged(outs, packs, batch, engine.n_phys * engine.model.opt.timestep)
        usq = 0.0
        for (_, se), pk in zip(outs, packs, strict=True):
            usq = usq + pk.torque_sq(se, batch)
        ball = pack.ball(outs[-1][0], batch)

        def segments():  # call before the buffers are reused (under the engine's lock)
            return [pk.unpack(st, se, batch) for (st, se), pk in zip(outs, packs, strict=True)]

        sim = Simulation(usq, ball, bad, segments)
        if bad.any() and pack.copies > 1:
            sim = engine.redo(sim, q_des, qd_des, bad, pack.copies)
        return sim


    def released(self, profile, step_index, time):
        return np.asarray(step_index) >= profile.release_step

    def release(self, profile, states, columns, timestep):
        return release_ball(states, columns, profile.gravity * timestep)

    def ball(self, profile, states, columns, released):
        return course_ball(states[:, columns.arm_q], states[:, columns.arm_v],
                           states[:, columns.ball_q], states[:, columns.ball_v], released,
                           profile.gravity * profile.control_dt)

    def rollout_ball(self, profile, q, qd, ball, ball_vel, timestep):
        r = profile.release_step + 1  # b_i = p(q_i) for i <= r, flight afterwards
        ball, ball_vel = course_ball(q, qd, ball, ball_vel, np.arange(len(q)) > r,
                                     profile.gravity * timestep)
        return ball, ball_vel, r


class PhysicalStrategy(ProfileStrategy):
    """The physical profile: the ball rigidly part of link 2 until ``release_time``, then
    free (:mod:`robolearn.throw.hold`); packed held, arm and ball models
    (:class:`~robolearn.throw.packed.PackedPhysical`)."""

    name = "physical"
    serial_below = 8  # handing a few episodes to a pool costs more than it saves
    # measured (one thread): 63-64 copies step ~5% cheaper per throw than 32, more copies
    # little more, while compiling the three packed models takes ~2 s at 64, ~6 s at 128
    max_copies = 64
    copies_step = 1  # a physical throw costs ~20x a course one: padding is dear

    def new_pack(self, profile, model, copies, ball, part):
        return PackedPhysical(profile, copies, part=part)

    def simulate(self, engine, q_des, qd_des, copies: int | None = None, tag: str = "") -> Simulation:
        """Physical throws, packed (:mod:`robolearn.throw.hold`): the held steps on the held
        model (the ball rigidly part of link 2), the release, then the flight of the arm on
        the arm model and of the ball on the ball model, each started from the held
        segment's last states.

        ``copies=1`` is one throw per model, the single-model reference. Scores and
        divergence are read from the packed outputs (the same bits as from the unpacked
        ones); the per-throw states (flight layout, the held ball on the tip) and sensors
        are unpacked only when asked for. ``tag`` names the buffers (a re-run of diverged
        rows gets its own).
        """
        batch, n = q_des.shape[0], engine.profile.n_control_steps
        q_des, qd_des = q_des[:, :n], qd_des[:, :n]
        copies = engine.copies(batch) if copies is None else copies
        nstep, cols, nstate = engine.n_phys, engine.layout.state, engine.layout.nstate
        dt = engine.model.opt.timestep  # segment ends at b * dt
        arm = hold.held_states(np.broadcast_to(engine.initial, (batch, nstate)), cols)
        runs = []  # (first step, end, pack, outputs, rows not to read)
        for i, (a, b, part) in enumerate(self.segments(engine)):
            pk = engine.pack(copies, part=part)
            rows = pk.rows(batch)
            key = f"p{tag}{copies}_{batch}_{i}"
            if part == "ball":  # the release: the free ball leaves the tip with its velocity
                start = hold.ball_states(arm)
            else:
                start = arm
            x0 = pk.pack_state(start, out=engine.buf("x" + key, (rows, pk.nstate)))
            u = pk.pack_references(q_des, qd_des, engine.profile.n_substeps, steps=slice(a, b),
                                   out=engine.buf("u" + key, (rows, b - a, pk.ncontrol)))
            st = engine.buf("s" + key, (rows, b - a, pk.nstate))
            se = engine.buf("e" + key, (rows, b - a, pk.model.nsensordata))
            engine._roll(pk.model, batch, x0, u, st, se, pk.control_spec)  # the engine's own buffers
            skip = None
            if part == "ball":  # flights that cannot diverge: their states need no look
                skip = pk.grouped_all(hold.calm_flights(engine.profile, start, (b - a) * dt),
                                      batch)
            runs.append((a, b, pk, st, se, skip))
            if part == "held":
                arm = pk.last_states(st, batch)
        bad = np.zeros(batch, dtype=bool)
        peak = upeak = np.zeros(batch)
        for _, b, pk, st, se, skip in runs:
            sp, up, final = pk.peaks(st, se, batch, skip)
            peak, upeak = np.maximum(peak, sp), np.maximum(upeak, up)
            # MuJoCo's reset after a bad acceleration shows as a time off at a segment's end
            bad |= scoring.diverged_from_peaks(final, peak, upeak, b * dt)
        torques = [(pk, se) for _, _, pk, _, se, _ in runs if pk.nsensor]
        usq = torques[0][0].torque_sq([se for _, se in torques], engine.layout.torque, batch)
        last = runs[-1]
        if last[2].part == "ball":
            ball = last[2].last_q(last[3], np.array([0, 2]), batch)
        else:  # never released: the ball is on the tip
            ball = forward_kinematics(arm[:, 1:3])
        shapes = ((batch, nstep, nstate), (batch, nstep, engine.model.nsensordata))

        def segments():  # call before the buffers are reused (under the engine's lock)
            out = (engine.buf(f"st{tag}{batch}_{nstep}", shapes[0]),
                   engine.buf(f"se{tag}{batch}_{nstep}", shapes[1]))
            flight = None
            for a, b, pk, st, se, _ in runs:
                states, sens = pk.unpack(st, se, batch)
                if pk.part == "held":
                    out[0][:, a:b] = hold.flight_states(states, cols, nstate)
                    out[1][:, a:b] = sens
                elif pk.part == "arm":
                    flight, out[1][:, a:b] = (a, b, states), sens
                else:
                    arm_states = flight[2] if flight is not None else hold.held_states(
                        out[0][:, a - 1 : a], cols)  # (only a ball: never the case)
                    out[0][:, a:b] = hold.flight_states(arm_states, cols, nstate, ball=states)
            return [out]

        sim = Simulation(usq, ball, bad, segments)
        if bad.any() and copies > 1:
            sim = engine.redo(sim, q_des, qd_des, bad, copies)
        return sim

    def segments(self, engine) -> list[tuple[int, int, str]]:
        """(first step, end, part) of the packed physical rollouts, in order: the held
        steps on the held model, then the flight on the arm and the ball models."""
        n, held = engine.n_phys, hold.held_steps(engine.profile)
        segs = [(0, held, "held")] if held > 0 else []
        if held < n:
            segs += [(held, n, "arm"), (held, n, "ball")]
        return segs


    def held_model(self, profile, model):
        return hold.build_held_model(profile, like=model)

    def released(self, profile, step_index, time):
        return ~hold.holds(profile, time)

    def rollout_ball(self, profile, q, qd, ball, ball_vel, timestep):
        return ball, ball_vel, int(np.ceil(profile.release_time / profile.control_dt - 1e-9))


COURSE_STRATEGY = CourseStrategy()
PHYSICAL_STRATEGY = PhysicalStrategy()


def strategy_of(profile: ThrowProfile) -> ProfileStrategy:
    """The strategy of a profile (the course's exact dynamics, or rigid-body physics)."""
    return COURSE_STRATEGY if profile.exact_course else PHYSICAL_STRATEGY
