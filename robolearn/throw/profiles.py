"""Constants of the ball-throwing task, per profile.

Two profiles share the task (a planar 2-link arm driven by two DMPs with five
basis functions each throws a ball, released at a fixed time, at a target)
and the reward form

    reward = -torque_weight * sum_i ||u_i||^2 - distance_weight * ||target - b_final||^2

``course``
    Exactly the course's numpy simulation (unit-inertia double-integrator
    joints without gravity or coupling, PD tracking, ball carried up to step
    50 then explicit-Euler flight under g = 10), computed by MuJoCo with
    ``models/pend2d_course.xml``. ``theta = 0`` gives -210403.84.
``physical``
    1 m / 1 kg rods, gravity 9.81 on arm and ball, a 0.1 kg ball rigidly part of
    link 2 until 0.5 s and then free (:mod:`robolearn.throw.hold`), native gravity
    compensation, 5 physics
    steps of 2 ms per 10 ms control step (``models/pend2d.xml``; constraint
    solver CG, sparse Jacobians, no warm start: see
    :func:`robolearn.throw.model.configure_model`). The torque
    cost is the same sum over control steps, approximated by the mean of
    ``||u||^2`` over the physics steps of each control step.

Every number is a field of :class:`ThrowProfile`; :func:`get_profile` returns
a profile by name with optional overrides.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from robolearn import validate
from robolearn.dmp import COURSE_DMP, DMPParams
from robolearn.errors import ParameterError

__all__ = ["COURSE", "DIVERGENCE_BOUND", "DIVERGENCE_PENALTY", "PHYSICAL", "PROFILES", "ThrowProfile",
           "get_profile", "worst_finite_cost"]


@dataclass(frozen=True)
class ThrowProfile:
    """All constants of one throwing profile.

    Attributes
    ----------
    name : str
        ``"course"`` or ``"physical"`` (or a custom name).
    model_file : str
        Shipped MJCF file (see :func:`robolearn.assets.model_path`).
    dmp : DMPParams
        The DMP generating the desired joint trajectories (100 points, 0.01 s).
    kp, kd : float
        PD gains (N m/rad, N m s/rad); ``kd = 2 sqrt(kp)``.
    release_step : int
        Course: the ball sits on the end effector for control steps
        ``i <= release_step`` and flies from step ``release_step + 1`` on.
        Physical: the ball is released at ``release_time``.
    release_time : float
        Physical profile: time (s) of the release (the first physics step starting at
        or after it is a flight step).
    target : tuple of float
        Target (x, z) of the ball at the final step (m).
    torque_weight, distance_weight : float
        Reward weights.
    gravity : float
        Gravitational acceleration (m/s^2).
    n_substeps : int
        Physics steps per control step.
    exact_course : bool
        True for the course profile (ball hand-over at the release with the
        explicit-Euler velocity offset, see ``models/pend2d_course.xml``).
    torque_limit : float or None
        Physical profile: symmetric bound on each joint's actuator torque (N m),
        None for none.
    ground : bool
        Physical profile: enable ball-ground contact (plane at z = -2.5 m).
    """

    name: str
    model_file: str
    dmp: DMPParams = COURSE_DMP
    kp: float = 1400.0
    kd: float = 2.0 * math.sqrt(1400.0)
    release_step: int = 50
    release_time: float = 0.5
    target: tuple[float, float] = (2.0, 1.0)
    torque_weight: float = 1e-4
    distance_weight: float = 1e4
    gravity: float = 10.0
    n_substeps: int = 1
    exact_course: bool = True
    torque_limit: float | None = None
    ground: bool = False

    @property
    def n_control_steps(self) -> int:
        """Number of controlled steps, ``n_points - 1`` (99)."""
        return self.dmp.n_steps - 1

    @property
    def control_dt(self) -> float:
        """Control period (s), the DMP's ``dt``."""
        return self.dmp.dt

    @property
    def n_params(self) -> int:
        """Length of theta (10)."""
        return self.dmp.n_weights


COURSE = ThrowProfile(name="course", model_file="pend2d_course.xml")

PHYSICAL = ThrowProfile(
    name="physical",
    model_file="pend2d.xml",
    gravity=9.81,
    n_substeps=5,
    exact_course=False,
)

PROFILES: dict[str, ThrowProfile] = {"course": COURSE, "physical": PHYSICAL}

#: A state coordinate (m, rad, m/s, rad/s) or joint torque (N m) of this magnitude counts
#: as divergence.
DIVERGENCE_BOUND = 1.0e8

#: Reward of a diverged episode. Finite, so that optimisers can rank it, and below the
#: reward of every non-diverged episode (see :func:`worst_finite_cost`).
DIVERGENCE_PENALTY = -1.0e30


def worst_finite_cost(profile: ThrowProfile) -> float:
    """Upper bound of ``torque_cost + distance_cost`` over all non-diverged episodes.

    With ``|u| < B`` per joint and physics step, ``||u||^2 < 2 B^2`` on every control step
    (the physical profile averages over its substeps), and with the ball inside the bound
    ``||target - b||^2 < (B + |x_t|)^2 + (B + |z_t|)^2``.
    """
    b = DIVERGENCE_BOUND
    tx, tz = (abs(float(v)) for v in profile.target)
    return (abs(profile.torque_weight) * profile.n_control_steps * 2.0 * b * b
            + abs(profile.distance_weight) * ((b + tx) ** 2 + (b + tz) ** 2))


def get_profile(profile: str | ThrowProfile = "course", **overrides) -> ThrowProfile:
    """Return a profile by name (or pass one through), with field overrides.

    Raises
    ------
    ParameterError
        Unknown profile name, unknown field, or an override that does not fit.
    """
    if isinstance(profile, ThrowProfile):
        base = profile
    elif isinstance(profile, str) and profile in PROFILES:
        base = PROFILES[profile]
    else:
        raise ParameterError(
            "profile", f"unknown throw profile {profile!r} (choose from {', '.join(PROFILES)})"
        )
    overrides = {k: v for k, v in overrides.items() if v is not None}
    fields = {f.name for f in dataclasses.fields(ThrowProfile)}
    for key in overrides:
        if key not in fields:
            raise ParameterError(key, "not a field of ThrowProfile")
    prof = dataclasses.replace(base, **overrides) if overrides else base
    if prof.exact_course and (prof.torque_limit is not None or prof.ground):
        raise ParameterError(
            "profile", "torque_limit and ground are options of the physical profile only"
        )
    if prof.torque_limit is not None:
        validate.positive("torque_limit", prof.torque_limit)
    validate.integer("n_substeps", prof.n_substeps, minimum=1, strict=True)
    if not 0 <= prof.release_step < prof.n_control_steps:
        raise ParameterError("release_step", f"must lie in [0, {prof.n_control_steps})")
    if len(prof.target) != 2 or not all(math.isfinite(v) for v in prof.target):
        raise ParameterError("target", f"must be two finite numbers, got {prof.target!r}")
    for name in ("torque_weight", "distance_weight"):
        validate.non_negative(name, getattr(prof, name))
    if worst_finite_cost(prof) >= 1e-3 * abs(DIVERGENCE_PENALTY):
        raise ParameterError(
            "distance_weight", "the weights are so large that a finite throw could score below "
            f"the divergence penalty {DIVERGENCE_PENALTY:g}"
        )
    if prof.dmp.n_joints != 2:
        raise ParameterError("dmp", "the throwing arm has 2 joints")
    return prof
