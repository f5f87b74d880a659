"""The options of a simulation run, checked once: :class:`SimulationConfig`."""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Generic, ParamSpec, Protocol, TypeVar

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.simulate.noise import Noise

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "CONSTRAINT_MODES", "FRICTION_DROP_MAX", "FRICTION_MODES", "MIN_SEGMENT_SAMPLES",
    "ModelChecked", "SimulationConfig", "check_seed", "compiled_model", "joint_samples",
    "per_joint", "takes_model",
]

CONSTRAINT_MODES = ("drop", "keep")
FRICTION_MODES = ("auto", "drop", "keep")
#: Largest share of samples ``friction="auto"`` drops for dry friction below its Coulomb level.
FRICTION_DROP_MAX = 0.25
#: Fewest samples per movement segment: below it the reference jumps between samples
#: and no sampled controller can follow it.
MIN_SEGMENT_SAMPLES = 2


def compiled_model(model) -> mujoco.MjModel:
    """``model`` itself when it is a compiled :class:`mujoco.MjModel` (``ArgumentTypeError`` else)."""
    import mujoco

    return validate.instance("model", model, mujoco.MjModel)


_P = ParamSpec("_P")
_R = TypeVar("_R")


class ModelChecked(Protocol, Generic[_P, _R]):
    """What :func:`takes_model` returns: the checked function, and the function itself."""

    __wrapped__: Callable[_P, _R]

    def __call__(self, *args: _P.args, **kwargs: _P.kwargs) -> _R: ...


def takes_model(fn: Callable[_P, _R]) -> ModelChecked[_P, _R]:
    """Decorator of a public function whose first argument is a compiled model: the call
    refuses anything else (:func:`compiled_model`), at the boundary only. The package's own
    calls, which hold a model they compiled or checked, call ``fn.__wrapped__`` (the
    function itself) and do not check it again."""

    @functools.wraps(fn)
    def checked(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        compiled_model(args[0] if args else kwargs.get("model"))
        return fn(*args, **kwargs)

    return checked


def joint_samples(name: str, value, width: int, *, finite: bool = True) -> np.ndarray:
    """``value`` as a float array (N, ``width``) of per-sample joint values (N >= 1)."""
    return validate.array(name, value, shape=(None, width), finite=finite, min_size=1)


def per_joint(name: str, value: float | np.ndarray, n: int, *, minimum: float = 0.0,
              strict: bool = False) -> np.ndarray:
    """``value`` (one number, or one per joint) as an array of ``n`` finite values ``>= minimum``
    (``> minimum`` with ``strict``)."""
    validate.instance("name", name, str)
    n = validate.integer("n", n, minimum=0)
    validate.check_memory("n", 8.0 * n, f"{n} per-joint values")
    minimum = validate.finite("minimum", minimum)
    arr = validate.array(name, value, finite=False)
    if arr.ndim > 1 or arr.size not in (1, n):
        raise ParameterError(name, f"needs one value or one per joint ({n}), got {arr.tolist()}")
    arr = np.broadcast_to(arr.reshape(-1), (n,)).copy()
    bad = ~np.isfinite(arr) | (arr <= minimum if strict else arr < minimum)
    if bad.any():
        op = ">" if strict else ">="
        raise ParameterError(name, f"must be finite and {op} {minimum}, got {arr.tolist()}")
    return arr


def check_seed(seed: object) -> int | np.random.Generator:
    """A seed must be a :func:`robolearn.validate.seed` (an integer in ``[0, SEED_MAX]``) or a
    :class:`numpy.random.Generator`."""
    if isinstance(seed, np.random.Generator):
        return seed
    try:
        return validate.seed("seed", seed)
    except ParameterError as exc:
        raise ParameterError("seed", exc.message.replace(", got", " or a numpy Generator, got")) from None


@dataclass(frozen=True)
class SimulationConfig:
    """Everything :func:`robolearn.simulate.simulate` needs besides the model.

    The options that do not depend on the model are checked here, once, when the
    config is made (a :class:`~robolearn.errors.ParameterError` naming the option);
    per-joint values and the workspace are checked against the model by ``simulate``.
    Derive a variant with :func:`dataclasses.replace`.

    Attributes
    ----------
    samples
        Number of samples simulated (one per control period, an integer >= 2);
        samples dropped for constraints (see ``constraints``) are not replaced.
    rate
        Control and sample rate in Hz, independent of the physics time step (the
        file's, or the largest step below it that divides ``1 / rate``).
    seed
        Seed (an integer >= 0) or generator for the targets, segment durations and noise.
    workspace
        Per-joint ``[low, high]`` target bounds, shape (n, 2); default
        :func:`~robolearn.simulate.default_workspace`. It must keep a
        :data:`~robolearn.simulate.RANGE_MARGIN` from the ends of every limited
        joint's range.
    kp, kd
        PD gains per joint (scalars broadcast); default
        :func:`~robolearn.simulate.default_gains` (lowered, where needed, to stay
        stable at ``rate``).
    noise
        Measurement noise added to the recorded channels (not to the physics).
    viscous, coulomb
        Joint friction *added* to the file's ``damping`` and ``frictionloss``
        (viscous coefficient and Coulomb force), per joint or scalar.
    gravity
        Magnitude of gravity along -z; default: the model's own.
    estimate_derivatives
        Replace ``dq`` and ``ddq`` by Savitzky-Golay derivatives of the (noisy)
        recorded ``q``, as one would on a real robot with only encoders.
    savgol_window, savgol_order
        Window length (odd, samples) and polynomial order of that filter.
    segment_duration
        Range of movement durations in seconds.
    integrator
        ``"model"`` (default: the file's own integrator and time step, see
        :mod:`~robolearn.simulate.rig`), or ``"Euler"``, ``"RK4"``, ``"implicit"``,
        ``"implicitfast"`` in its place.
    contact
        Keep the model's contacts (default: disabled, as identification data
        should be free of them).
    constraints
        What to do with samples in which a joint limit, an equality constraint
        or a contact acts, whose torques the rigid-body model cannot explain:
        ``"drop"`` them (default) or ``"keep"`` them (opt-in; the data set is
        then flagged ``constraint_contaminated`` in its metadata). Both count them.
        An equality coupling that acts in *every* sample (a gripper's finger
        equality) is part of the mechanism: its force is recorded as the
        ``constraint_force`` channel and no sample is dropped for it.
    friction
        What to do with samples in which some joint's dry friction (``frictionloss``)
        is not saturated against its velocity (sticking or reversing: not
        ``Fc sign(dq)``): ``"drop"`` them (counted in the metadata), ``"keep"`` them
        with the friction's departure from ``-Fc sign(dq)`` added to the
        ``constraint_force`` channel, or ``"auto"`` (default): drop them while they are
        at most :data:`FRICTION_DROP_MAX` of the samples, else keep them so (a light
        joint with much friction - the xArm7's wrist - never slides cleanly in
        MuJoCo's soft friction model: there the friction is part of every sample).
    """

    samples: int
    rate: float = 500.0
    seed: int | np.random.Generator = 0
    workspace: Sequence[Sequence[float]] | np.ndarray | None = None
    kp: float | Sequence[float] | np.ndarray | None = None
    kd: float | Sequence[float] | np.ndarray | None = None
    noise: Noise = field(default_factory=Noise)
    viscous: float | Sequence[float] | np.ndarray = 0.0
    coulomb: float | Sequence[float] | np.ndarray = 0.0
    gravity: float | None = None
    estimate_derivatives: bool = False
    savgol_window: int = 21
    savgol_order: int = 3
    segment_duration: tuple[float, float] = (0.4, 1.2)
    integrator: str = "model"
    contact: bool = False
    constraints: str = "drop"
    friction: str = "auto"

    def __post_init__(self) -> None:
        samples = validate.integer("samples", self.samples, minimum=2)
        object.__setattr__(self, "samples", samples)
        object.__setattr__(self, "seed", check_seed(self.seed))
        if self.noise is None:
            object.__setattr__(self, "noise", Noise())
        validate.instance("noise", self.noise, Noise)
        for name in ("estimate_derivatives", "contact"):
            validate.flag(name, getattr(self, name))
        if not isinstance(self.integrator, str):
            raise ParameterError("integrator", f"must be an integrator name, got {self.integrator!r}")
        if not isinstance(self.friction, str) or self.friction not in FRICTION_MODES:
            raise ParameterError("friction", f"must be one of {FRICTION_MODES}, got {self.friction!r}")
        if not isinstance(self.constraints, str) or self.constraints not in CONSTRAINT_MODES:
            raise ParameterError("constraints",
                                 f"must be one of {CONSTRAINT_MODES}, got {self.constraints!r}")
        window = self.savgol_window
        order = validate.integer("savgol_order", self.savgol_order, minimum=0, strict=True)
        # Checked even when no derivatives are estimated: a bad window is a mistake either way.
        validate.integer("savgol_window", window, strict=True)
        if (window % 2 == 0 or window <= order
                or (self.estimate_derivatives and window > samples)):
            raise ParameterError(
                "savgol_window",
                f"must be an odd integer > order {order}"
                + (f" and <= samples ({samples})" if self.estimate_derivatives else "")
                + f"; got {window!r}",
            )
        lo, hi = validate.array("segment_duration", self.segment_duration, shape=(2,), finite=False)
        if not (0 < lo <= hi) or not np.isfinite(hi):
            raise ParameterError("segment_duration",
                                 f"need 0 < shortest <= longest, got {self.segment_duration}")
        rate = validate.positive("rate", self.rate)
        if rate * lo < MIN_SEGMENT_SAMPLES:
            raise ParameterError(
                "rate", f"{rate:g} Hz samples the shortest movement ({lo:g} s) {rate * lo:.2g} times; "
                f"tracking needs at least {MIN_SEGMENT_SAMPLES} (a rate >= {MIN_SEGMENT_SAMPLES / lo:g} Hz, "
                "or longer movements)"
            )
