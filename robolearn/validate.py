"""Argument validators shared by the library: one definition of each rule.

Each validator takes the argument's user-facing ``name`` (a keyword such as ``"eps"`` or a
CLI flag such as ``"--eps"``) and the value, returns the value converted to a plain Python
number, and raises :class:`robolearn.errors.ParameterError` naming the argument otherwise.

:func:`check_memory` refuses a request whose arrays would not fit the memory budget before
anything is allocated.
"""

from __future__ import annotations

import math
import numbers
import os
from typing import TYPE_CHECKING, Any

from robolearn.errors import ArgumentTypeError, ParameterError

if TYPE_CHECKING:  # numpy is imported where an array is checked (a light import)
    import numpy as np

#: Environment variable that overrides the memory budget of :func:`memory_budget`
#: (bytes, or a number with a K/M/G/T suffix, e.g. ``"4G"``).
MEMORY_BUDGET_ENV = "ROBOLEARN_MEMORY_BUDGET"
#: Largest seed: every generator the project seeds (numpy, MuJoCo, pycma, scikit-learn)
#: takes at least a signed 64-bit integer.
SEED_MAX = 2**63 - 1
_SUFFIX = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


def _number(name: str, value: object) -> float:
    if isinstance(value, bool):
        raise ParameterError(name, f"must be a number, got {value!r}")
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(name, f"must be a number, got {value!r}") from None


def _at_most(name: str, v: float, value: object, maximum: float | None,
             magnitude: bool = False) -> float:
    if maximum is not None and abs(v) > maximum:
        bound = f"{maximum:g}" if isinstance(maximum, float) else str(maximum)
        what = " in magnitude" if magnitude else ""
        raise ParameterError(name, f"must be at most {bound}{what}, got {value!r}")
    return v


def finite(name: str, value: object, *, maximum: float | None = None) -> float:
    """A finite real number (of magnitude at most ``maximum``)."""
    v = _number(name, value)
    if not math.isfinite(v):
        raise ParameterError(name, f"must be a finite number, got {value!r}")
    return _at_most(name, v, value, maximum, magnitude=True)


def positive(name: str, value: object, *, maximum: float | None = None) -> float:
    """A finite number ``> 0`` (and at most ``maximum``)."""
    v = _number(name, value)
    if not (math.isfinite(v) and v > 0):
        raise ParameterError(name, f"must be a finite number > 0, got {value!r}")
    return _at_most(name, v, value, maximum)


def non_negative(name: str, value: object, *, maximum: float | None = None) -> float:
    """A finite number ``>= 0`` (and at most ``maximum``); ``-0.0`` is 0."""
    v = _number(name, value)
    if not (math.isfinite(v) and v >= 0):
        raise ParameterError(name, f"must be a finite number >= 0, got {value!r}")
    return _at_most(name, v + 0.0, value, maximum)


def probability(name: str, value: object) -> float:
    """A probability in ``[0, 1]``."""
    v = _number(name, value)
    if not (math.isfinite(v) and 0.0 <= v <= 1.0):
        raise ParameterError(name, f"must be a probability in [0, 1], got {value!r}")
    return v


def discount(name: str, value: object) -> float:
    """A discount factor in ``[0, 1)``."""
    v = _number(name, value)
    if not (math.isfinite(v) and 0.0 <= v < 1.0):
        raise ParameterError(name, f"must lie in [0, 1), got {value!r}")
    return v


def flag(name: str, value: object) -> bool:
    """A boolean (``True``/``False`` or a numpy bool)."""
    import numpy as np

    if not isinstance(value, bool | np.bool_):
        raise ParameterError(name, f"must be true or false, got {value!r}")
    return bool(value)


def integer(name: str, value: object, *, minimum: int | None = None,
            maximum: int | None = None, strict: bool = False) -> int:
    """An integer (an ``int``, a numpy integer or an integral float) in ``[minimum, maximum]``.

    ``strict`` refuses integral floats too (``2.0`` in a configuration file is a typo, not a
    count).
    """
    what = "an integer" if minimum is None else f"an integer >= {minimum}"
    if maximum is not None:
        what = (f"an integer <= {maximum}" if minimum is None
                else f"an integer in [{minimum}, {maximum}]")
    if isinstance(value, bool):
        raise ParameterError(name, f"must be {what}, got {value!r}")
    if isinstance(value, numbers.Integral):
        v = int(value)
    elif (not strict and isinstance(value, numbers.Real) and math.isfinite(float(value))
          and float(value).is_integer()):
        v = int(float(value))
    else:
        raise ParameterError(name, f"must be {what}, got {value!r}")
    if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
        raise ParameterError(name, f"must be {what}, got {value!r}")
    return v


def positive_int(name: str, value: object, *, maximum: int | None = None) -> int:
    """An integer ``>= 1`` (and at most ``maximum``)."""
    return integer(name, value, minimum=1, maximum=maximum)


def seed(name: str, value: object, *, strict: bool = False) -> int:
    """A seed: an integer in ``[0, SEED_MAX]`` (``strict``: see :func:`integer`)."""
    return integer(name, value, minimum=0, maximum=SEED_MAX, strict=strict)


def instance(name: str, value: object, cls: type | tuple[type, ...] | Any, what: str | None = None):
    """``value`` itself when it is an instance of ``cls``; :class:`ArgumentTypeError` otherwise.

    ``what`` names the expected kind in the message (default: the class names).
    """
    if isinstance(value, cls):
        return value
    if what is None:
        classes = cls if isinstance(cls, tuple) else (cls,)
        what = " or ".join(c.__name__ for c in classes)
    raise ArgumentTypeError(name, f"must be a {what}, got {type(value).__name__}")


def _shape_text(shape: tuple) -> str:
    dims = ["..." if d is Ellipsis else ("n" if d is None else str(d)) for d in shape]
    return "(" + ", ".join(dims) + ("," if len(dims) == 1 else "") + ")"


def array(name: str, value: object, *, shape: tuple | None = None, ndim: int | tuple[int, ...] | None = None,
          finite: bool = True, min_size: int = 0) -> np.ndarray:
    """``value`` as a float64 numpy array of real numbers.

    ``shape`` is a tuple of sizes where ``None`` is any size and a leading ``...`` any
    number of leading axes (``(..., 2)``); ``ndim`` an allowed number (or numbers) of axes;
    ``finite`` refuses NaN and infinity; ``min_size`` the fewest elements.
    :class:`ArgumentTypeError` for a value that is not numeric (``None``, a string, an
    object), :class:`ParameterError` for a wrong shape or a non-finite element.
    """
    import numpy as np

    if value is None or isinstance(value, (str, bytes)):
        raise ArgumentTypeError(name, f"must be an array of numbers, got {type(value).__name__}")
    try:
        complex_ = np.iscomplexobj(value)  # type: ignore[arg-type]  # any object: checked here
    except Exception:  # ragged or exotic input: np.asarray below names it
        complex_ = False
    if complex_:  # float() would drop the imaginary part with only a warning
        raise ArgumentTypeError(name, "must be real numbers, got a complex array")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ArgumentTypeError(name, f"must be an array of numbers, got {type(value).__name__} "
                                f"({str(exc).splitlines()[0][:80]})") from None
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
        if arr.ndim not in allowed:
            want = " or ".join(str(d) for d in allowed)
            raise ParameterError(name, f"must have {want} dimensions, got shape {arr.shape}")
    if shape is not None:
        fixed = shape[1:] if shape[:1] == (Ellipsis,) else shape
        ok = arr.ndim >= len(fixed) if shape[:1] == (Ellipsis,) else arr.ndim == len(fixed)
        tail = arr.shape[arr.ndim - len(fixed):] if ok else ()
        if not ok or any(d is not None and d != t for d, t in zip(fixed, tail, strict=True)):
            raise ParameterError(name, f"must have shape {_shape_text(shape)}, got {arr.shape}")
    if arr.size < min_size:
        raise ParameterError(name, f"needs at least {min_size} values, got {arr.size}")
    if finite and not np.all(np.isfinite(arr)):
        raise ParameterError(name, "must be finite (no NaN or infinity)")
    return arr


def parse_bytes(text: str) -> int:
    """``"4G"`` -> 4 GiB, ``"512M"``, ``"1e9"`` (bytes); :class:`ParameterError` otherwise."""
    s = str(text).strip().upper().removesuffix("IB").removesuffix("B")
    unit = s[-1:] if s[-1:] in _SUFFIX and s[-1:] else ""
    try:
        v = float(s[: len(s) - len(unit)]) * _SUFFIX[unit]
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise ParameterError(MEMORY_BUDGET_ENV, f"expected a size such as 4G or 1e9, got {text!r}")
    return int(v)


def _virtual_memory():
    """psutil's ``virtual_memory()`` (``None`` where the platform does not say), the one probe
    of this machine's memory; psutil is imported here so that importing this module stays light."""
    import psutil

    try:
        return psutil.virtual_memory()
    except (OSError, RuntimeError, NotImplementedError):
        return None


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux ``MemAvailable``), if known."""
    vm = _virtual_memory()
    return None if vm is None else int(vm.available)


def physical_memory() -> int | None:
    """Bytes of physical memory of this machine, if known."""
    vm = _virtual_memory()
    return None if vm is None else int(vm.total)


def memory_budget() -> int | None:
    """The most bytes one request may allocate.

    ``$ROBOLEARN_MEMORY_BUDGET`` when set, otherwise half of :func:`available_memory`
    (``None`` when the platform does not say).
    """
    env = os.environ.get(MEMORY_BUDGET_ENV)
    if env:
        return parse_bytes(env)
    avail = available_memory()
    return None if avail is None else avail // 2


def format_bytes(n: float) -> str:
    """``1.5 GiB``-style size."""
    n = float(n) if n < 1e300 else math.inf  # an integer beyond a float's range
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} B"


def check_memory(name: str, nbytes: float, what: str) -> None:
    """Refuse (naming ``name``) a request that needs ``nbytes`` for ``what`` beyond the budget."""
    budget = memory_budget()
    if budget is not None and nbytes > budget:
        source = (f"${MEMORY_BUDGET_ENV}" if os.environ.get(MEMORY_BUDGET_ENV)
                  else f"half the available memory; set ${MEMORY_BUDGET_ENV} to change it")
        raise ParameterError(
            name, f"needs {format_bytes(nbytes)} for {what}, more than the memory budget of "
            f"{format_bytes(budget)} ({source})"
        )


__all__ = [
    "MEMORY_BUDGET_ENV",
    "SEED_MAX",
    "array",
    "available_memory",
    "check_memory",
    "discount",
    "finite",
    "flag",
    "format_bytes",
    "instance",
    "integer",
    "memory_budget",
    "non_negative",
    "parse_bytes",
    "physical_memory",
    "positive",
    "positive_int",
    "probability",
    "seed",
]
