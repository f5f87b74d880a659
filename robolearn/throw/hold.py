"""The physical profile's grasp: the ball is rigidly part of link 2 until the release.

This module is the one implementation of the hold and the release; the batched engine
(:mod:`robolearn.throw._engine`) and the step engine of the step-based envs
(:class:`robolearn.throw.stepping.StepEngine`) use it.

- **Held** (physics steps that start before ``release_time``): the ball is a body fixed in
  link 2 at the tip, without a joint (:func:`held_spec`): its mass and inertia are part of
  link 2 in MuJoCo's kinematic tree. This is the exact rigid-body model of a rigid grasp;
  there is no equality constraint (the profile once held the ball with a soft weld,
  :func:`robolearn.throw.reference.weld_model`). The held model's full-physics state is
  ``[time, q1, q2, qd1, qd2]``.
- **Released**: from the first physics step that starts at or after ``release_time`` on,
  the ball is the free body of ``models/pend2d.xml``, started with link 2's tip pose and
  its linear and angular velocity at that instant (:func:`ball_states`), and MuJoCo
  integrates the flight. Arm and ball no longer interact (the arm's geoms collide with
  nothing), so the batched engine rolls them as two models: the arm alone
  (:func:`arm_spec`) and the balls alone (:func:`ball_spec`). The ball feels no
  velocity-dependent force, so without ground contact its implicitfast step is Euler's,
  bit for bit (tested), and the ball model uses the cheaper Euler; with
  ``ground=True`` it keeps implicitfast.

Reported states (:class:`~robolearn.throw.Simulation`, rollouts, the step-based envs' data)
use the flight model's layout throughout; while held, the ball's entries are the tip's
pose and velocity, computed from the arm by :func:`flight_states`.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robolearn.assets import model_path
from robolearn.throw.kinematics import tip_pose, tip_twist
from robolearn.throw.model import configure_model
from robolearn.throw.profiles import DIVERGENCE_BOUND, ThrowProfile

__all__ = [
    "BALL_NSTATE",
    "HELD_IDLE",
    "HELD_NSTATE",
    "arm_spec",
    "ball_spec",
    "ball_states",
    "build_held_model",
    "calm_flights",
    "configure_ball",
    "configure_held",
    "flight_spec",
    "flight_states",
    "held_spec",
    "held_states",
    "held_steps",
    "holds",
    "inertial_only",
]

#: Size of the held (and the arm) model's full-physics state: time, two joint angles, two
#: rates.
HELD_NSTATE = 5
#: Size of the ball model's full-physics state: time, position, quaternion, linear and
#: angular velocity.
BALL_NSTATE = 14
#: Stages a held model has nothing for: no equality, limit or friction constraint, and no
#: contact (the held ball is at most 2.05 m below the shoulder, the ground at 2.5 m; the
#: arm's geoms never collide). Disabling them changes no bit and saves their checks. (Not
#: springs and dampers: with both off MuJoCo skips its passive stage, gravity compensation
#: included.)
HELD_IDLE = ("mjDSBL_CONSTRAINT", "mjDSBL_CONTACT", "mjDSBL_EQUALITY", "mjDSBL_FRICTIONLOSS",
             "mjDSBL_LIMIT", "mjDSBL_WARMSTART")
_FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
_RELEASE_EPS = 1e-9  # a step starting within this of the release time is a flight step


def flight_spec(profile: ThrowProfile) -> mujoco.MjSpec:
    """The profile's MJCF as a spec: arm and free ball (the model after the release)."""
    return mujoco.MjSpec.from_file(str(model_path(profile.model_file)))


def held_spec(profile: ThrowProfile) -> mujoco.MjSpec:
    """The held model: the MJCF with its free ball replaced by a body of the same class
    ("ball": geometry and mass defined once) fixed in link 2 at the tip (site "ee")."""
    spec = flight_spec(profile)
    spec.delete(spec.body("ball"))
    tip = spec.site("ee")
    body = spec.body("link2").add_body(name="ball", pos=tip.pos)
    body.add_geom(name="ball", default=spec.find_default("ball"))
    return spec


def inertial_only(spec: mujoco.MjSpec, name: str, like: mujoco.MjModel | None = None) -> None:
    """Replace the geoms of body ``name`` by the explicit inertial they compile to (the
    same mass, inertia and frame, bit for bit): for a body that touches nothing, so that
    the pipeline does not place a geom it never uses every step. ``like``: a compiled
    model of the spec to read them from (None: compile it)."""
    body = spec.body(name)
    compiled = (spec.compile() if like is None else like).body(name)
    for geom in body.geoms:
        spec.delete(geom)
    body.explicitinertial = True
    body.mass = compiled.mass[0]
    body.ipos = compiled.ipos
    body.iquat = compiled.iquat
    body.inertia = compiled.inertia


def arm_spec(profile: ThrowProfile) -> mujoco.MjSpec:
    """The arm after the release: the MJCF without its ball."""
    spec = flight_spec(profile)
    spec.delete(spec.body("ball"))
    return spec


def ball_spec(profile: ThrowProfile) -> mujoco.MjSpec:
    """The ball after the release: the MJCF without its arm (its world: ground, target)."""
    spec = flight_spec(profile)
    spec.delete(spec.body("link1"))
    for element in [*spec.actuators, *spec.sensors]:
        spec.delete(element)
    return spec


def configure_held(model: mujoco.MjModel) -> None:
    """Switch off the stages a held or arm model has nothing for (:data:`HELD_IDLE`)."""
    for name in HELD_IDLE:
        model.opt.disableflags |= getattr(mujoco.mjtDisableBit, name).value


def configure_ball(model: mujoco.MjModel, profile: ThrowProfile) -> None:
    """Gravity, time step, solver options and ground of a model of free balls (see the
    module docstring for its integrator)."""
    model.opt.gravity[:] = (0.0, 0.0, -profile.gravity)
    model.opt.timestep = profile.control_dt / profile.n_substeps
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_WARMSTART.value
    model.opt.jacobian = mujoco.mjtJacobian.mjJAC_SPARSE.value
    model.opt.solver = mujoco.mjtSolver.mjSOL_CG.value
    # Nothing to do for these stages (a ball has no spring, damper, gravity compensation,
    # actuator or limit): a bitwise no-op.
    for name in ("mjDSBL_FRICTIONLOSS", "mjDSBL_LIMIT", "mjDSBL_EQUALITY", "mjDSBL_ACTUATION",
                 "mjDSBL_SPRING", "mjDSBL_DAMPER"):
        model.opt.disableflags |= getattr(mujoco.mjtDisableBit, name).value
    g = model.geom("ground").id
    if profile.ground:
        model.geom_conaffinity[g] = 1
        model.body_conaffinity[model.geom_bodyid[g]] |= 1
    else:
        model.opt.disableflags |= (mujoco.mjtDisableBit.mjDSBL_CONTACT.value
                                   | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT.value)
        model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER.value


def build_held_model(profile: ThrowProfile, like: mujoco.MjModel | None = None) -> mujoco.MjModel:
    """Compile and configure the held model of ``profile``.

    ``like``: a flight model whose actuator and joint-torque-limit settings to take over
    (the step-based envs' torque mode, :func:`robolearn.throw.model.set_torque_mode`).
    """
    model = held_spec(profile).compile()
    configure_model(model, profile)
    configure_held(model)
    if like is not None:
        for name in ("p1", "p2", "v1", "v2"):
            a, b = model.actuator(name).id, like.actuator(name).id
            model.actuator_gainprm[a] = like.actuator_gainprm[b]
            model.actuator_biasprm[a] = like.actuator_biasprm[b]
        for name in ("j1", "j2"):
            j, k = model.joint(name).id, like.joint(name).id
            model.jnt_actfrclimited[j] = like.jnt_actfrclimited[k]
            model.jnt_actfrcrange[j] = like.jnt_actfrcrange[k]
    if (model.nq, model.nv, mujoco.mj_stateSize(model, _FULLPHYSICS)) != (2, 2, HELD_NSTATE):
        raise ValueError("unexpected layout of the held model")
    return model


def holds(profile: ThrowProfile, time):
    """Whether a physics step starting at ``time`` (s; scalar or array) is a held step."""
    return np.asarray(time) < profile.release_time - _RELEASE_EPS


def held_steps(profile: ThrowProfile) -> int:
    """Number of held physics steps of a throw (they come first)."""
    n = profile.n_control_steps * profile.n_substeps
    dt = profile.control_dt / profile.n_substeps
    return int(np.count_nonzero(holds(profile, np.arange(n) * dt)))


def held_states(states: np.ndarray, columns) -> np.ndarray:
    """Flight-layout full-physics states (..., nstate) -> held states (..., 5) (the arm's)."""
    out = np.empty((*states.shape[:-1], HELD_NSTATE))
    out[..., 0] = states[..., columns.time]
    out[..., 1:3] = states[..., columns.arm_q]
    out[..., 3:5] = states[..., columns.arm_v]
    return out


def ball_states(held: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """The release: held (or arm) states (..., 5) -> the ball's states (..., 14) at the tip.

    ``[time, position, quaternion, linear velocity, angular velocity]``: link 2's tip pose
    (:func:`~robolearn.throw.kinematics.tip_pose`), the tip's linear velocity (world
    frame) and link 2's angular velocity (MuJoCo's free-joint convention: the angular part
    in the body frame; the same here, the rotation is about y).
    """
    if out is None:
        out = np.empty((*held.shape[:-1], BALL_NSTATE))
    q, qd = held[..., 1:3], held[..., 3:5]
    pos, quat = tip_pose(q)
    vel, omega = tip_twist(q, qd)
    out[..., 0] = held[..., 0]
    out[..., 1:4], out[..., 4:8], out[..., 8:11], out[..., 11:14] = pos, quat, vel, omega
    return out


def calm_flights(profile: ThrowProfile, balls: np.ndarray, duration: float) -> np.ndarray:
    """Whether each free flight from the ball states ``balls`` (..., 14) stays far inside
    the divergence bound for ``duration`` s, whatever MuJoCo's rounding: True only without
    ground contact and when every entry is finite and at most 1e4 times below the bound
    ``b``, so that over ``T = duration`` no position (``|p0| + |v0| T + g T^2 / 2``),
    velocity (``|v0| + g T``) or angular velocity (constant) can reach ``b / 100``: such a
    flight neither diverges nor makes MuJoCo reset its model (the divergence rule needs no
    look at its states)."""
    balls = np.asarray(balls)
    if profile.ground:
        return np.zeros(balls.shape[:-1], dtype=bool)
    limit = 1e-4 * DIVERGENCE_BOUND
    t, g = abs(float(duration)), abs(float(profile.gravity))
    if limit * (1.0 + t) + g * t * (1.0 + t) >= 0.01 * DIVERGENCE_BOUND:
        return np.zeros(balls.shape[:-1], dtype=bool)
    with np.errstate(invalid="ignore"):
        return np.abs(balls).max(axis=-1) <= limit  # NaN: False


def flight_states(arm: np.ndarray, columns, nstate: int, ball: np.ndarray | None = None,
                  out: np.ndarray | None = None) -> np.ndarray:
    """Arm states (..., 5) and ball states (..., 14) -> flight-model full-physics states
    (..., nstate); ``ball=None``: the held ball, on the tip (:func:`ball_states`).

    Every entry the two do not set is 0 (the flight model has no activations or other
    state); the time is the arm's.
    """
    if ball is None:
        ball = ball_states(arm)
    if out is None:
        out = np.zeros((*arm.shape[:-1], nstate))
    else:
        out[...] = 0.0
    out[..., columns.time] = arm[..., 0]
    out[..., columns.arm_q] = arm[..., 1:3]
    out[..., columns.arm_v] = arm[..., 3:5]
    out[..., columns.ball_pose] = ball[..., 1:8]
    out[..., columns.ball_twist] = ball[..., 8:14]
    return out
