"""Robot logs in: CSV files with a time column and named joint signals, as a :class:`TorqueDataset`.

Three layouts are read (one row per sample or message, comma separated, a header row):

``joint_states``
    What a ROS ``sensor_msgs/JointState`` topic exports as a table (PlotJuggler, rosbag
    converters): a time column and one column per joint and quantity, the name joining a
    joint name and ``position``, ``velocity`` or ``effort`` (and optionally
    ``acceleration``; ``torque`` for ``effort``) with ``/`` or ``.`` in either order, under
    any prefix: ``__time, /joint_states/panda_joint1/position, ..., /joint_states/panda_joint1/effort``
    or ``time, position.j1, velocity.j1, effort.j1``.
``plain``
    ``t, q_1..q_n, u_1..u_n`` with optional ``dq_1..dq_n`` and ``ddq_1..ddq_n`` (``q1``
    and ``q_<joint name>`` are read too).
``numbered``
    A quantity word and the joint's number: ``Time, Position1..7, Velocity1..7, Torque1..7``
    (a Kinova Gen3 recording); ``effort="TorqueSm"`` reads ``TorqueSm1..7`` as the efforts.

The time column is the one named ``t``, ``time``, ``__time``, ``stamp``, ``timestamp`` (any
prefix, e.g. ``header.stamp``) in seconds, or ``%time`` / ``field.header.stamp`` (rostopic's
epoch nanoseconds, recognised by name before any magnitude check); ``time [ms]``-style units
``s``, ``ms``, ``us``, ``ns`` are honoured, and ``time_unit`` states it for a bare column (a
sample counter at 1 kHz is ``time_unit="ms"``). Times are read exactly (decimal, relative to
the first row), so epoch stamps keep their sub-microsecond spacing.

Columns are mapped to the model's joints by name (:func:`load_log` with ``joint_names``): a
``joint_map`` (``{"panda_joint1": "joint1"}``) first, then equal names, then a suffix at a
name boundary (``panda_joint1`` is the model's ``joint1``; where two file joints end so, the
prefix most joints share wins: not ``panda_finger_joint1``), which is noted. Joints the
file has and the model lacks (a gripper) are ignored and listed. Ambiguity is an error: two
columns for one quantity of one joint (or two time columns) name both.

The stages, each a function of its own, every step recorded in ``metadata["log"]``:

1. :func:`robolearn.table.read_table` - the file as a table (file, line and column in errors).
2. :func:`map_columns` - the time column and each joint's columns.
3. :func:`read_times` and :func:`read_signals` - seconds and the raw signals, strictly parsed.
4. :func:`dead_channels` - a constant channel (or one whose spread is below
   :data:`DEAD_RTOL` of the same quantity's largest) is one error naming its columns.
5. :func:`stale_rows` - rows repeating the previous row in every channel are dropped, noted.
6. :func:`find_gaps` - the rate is the median interval's; an interval above
   :data:`GAP_FACTOR` medians is a gap and is reported; a gap above ``max_gap`` medians
   (default :data:`MAX_GAP`) is refused unless ``gaps="split"``, which uses the segments on
   either side, each resampled and filtered on its own.
7. :func:`resample` - uneven timestamps (spread of the intervals above :data:`JITTER_RTOL` of
   their median) go onto a uniform grid with a cubic spline per channel.
8. :func:`excitation_cutoff` - the default cutoff: :data:`CUTOFF_FACTOR` times the frequency
   below which :data:`BAND_POWER` of the positions' power lies (within :data:`MIN_CUTOFF` and
   :data:`MAX_CUTOFF_SHARE` of the rate).
9. :func:`smooth` - zero-phase filtering: a Butterworth filter of ``order`` applied forwards
   and backwards (:func:`scipy.signal.filtfilt`) at ``cutoff`` Hz, or Savitzky-Golay.
   Torques get the same filter as the states ("parallel filtering"). Missing velocities and
   accelerations are derivatives of the filtered positions (and measured velocities).
10. :func:`velocity_lag` - the delay of the measured velocity behind the derivative of the
    position, reported; ``compensate_lag=True`` shifts the velocity by it.
11. :func:`torque_noise` - the torque's noise level from the *unfiltered* torque (its part
    above the cutoff), so that :mod:`robolearn.identification.diagnosis` compares a fit with
    the sensor's noise, not with what the filter left of it.
12. ``trim`` samples at each end (default: three periods of the cutoff, or the Savitzky-Golay
    half window), where the filters' edge effects sit, are dropped.

Bad input is a :class:`~robolearn.errors.DataFormatError` naming the file, line and column:
no time column, a joint of the model missing from the file, a cell that is not a number,
timestamps that repeat or go backwards, a dead channel, a gap beyond the limit, a cutoff at
or above the Nyquist frequency.
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from decimal import Decimal
from pathlib import Path

import numpy as np

from robolearn import validate
from robolearn.dataset import MAX_ABS, MAX_FILE_BYTES, TorqueDataset
from robolearn.errors import DataFormatError, ParameterError
from robolearn.numparse import parse_float
from robolearn.table import NANOSECOND_NAMES, Table, name_tokens, read_table, split_unit, time_columns

__all__ = [
    "BAND_POWER",
    "CUTOFF_FACTOR",
    "DEAD_RTOL",
    "DEFAULT_CUTOFF",
    "DEFAULT_ORDER",
    "GAPS",
    "GAP_FACTOR",
    "JITTER_RTOL",
    "LAYOUTS",
    "MAX_CUTOFF_SHARE",
    "MAX_GAP",
    "MIN_CUTOFF",
    "SMOOTHERS",
    "FilterSpec",
    "LogColumns",
    "dead_channels",
    "excitation_cutoff",
    "find_gaps",
    "load_log",
    "log_text",
    "map_columns",
    "read_signals",
    "read_times",
    "resample",
    "smooth",
    "stale_rows",
    "torque_noise",
    "velocity_lag",
]

LAYOUTS = ("joint_states", "plain", "numbered")
SMOOTHERS = ("butterworth", "savgol")
GAPS = ("refuse", "split")
#: The former fixed Butterworth cutoff (Hz); the default is now :func:`excitation_cutoff`'s.
DEFAULT_CUTOFF = 20.0
#: Butterworth order (applied twice by filtfilt: the magnitude response is squared).
DEFAULT_ORDER = 4
#: Timestamps count as uneven when ``max |dt - median(dt)| > JITTER_RTOL * median(dt)``.
JITTER_RTOL = 1e-6
#: An interval above this many median intervals is a gap (reported): a dropped sample makes 2.
GAP_FACTOR = 1.5
#: Default limit (median intervals) above which a gap is refused or split, never interpolated:
#: the spline across 10 intervals stays within the filter's band at the default cutoffs.
MAX_GAP = 10.0
#: Share of the (detrended) positions' power that sets the excitation's band edge.
BAND_POWER = 0.99
#: The default cutoff is this many times the excitation's band edge.
CUTOFF_FACTOR = 10.0
#: Lowest default cutoff (Hz): below it the filter's edge trim eats short logs.
MIN_CUTOFF = 2.0
#: Highest default cutoff, as a share of the rate (the Nyquist frequency is half of it).
MAX_CUTOFF_SHARE = 0.4
#: A channel whose standard deviation is below this share of the same quantity's largest
#: (over the joints) is dead, as is one that never changes.
DEAD_RTOL = 1e-3
#: Largest velocity lag looked for (seconds).
MAX_LAG = 0.05

_QUANTITIES = {"position": "q", "velocity": "dq", "acceleration": "ddq", "effort": "u", "torque": "u"}
_WORDS = {"q": "position", "dq": "velocity", "ddq": "acceleration", "u": "effort"}
_TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9}
_PLAIN = re.compile(r"^(q|dq|ddq|u)_?(.+)$")
_NUMBERED = re.compile(r"^([A-Za-z]+)[_ ]?([0-9]+)$")
_BOUNDARY = re.compile(r"[^A-Za-z0-9]")
_WORD = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


@dataclass(frozen=True)
class LogColumns:
    """Which columns of a log hold what (the result of :func:`map_columns`).

    ``columns[joint][group]`` is a 0-based column, ``group`` one of ``q, dq, ddq, u``;
    ``joints`` are the output's joint names in output order; ``file_names[joint]`` the
    joint's name in the file.
    """

    layout: str
    time: int
    time_scale: float
    joints: tuple[str, ...]
    columns: Mapping[str, Mapping[str, int]]
    file_names: Mapping[str, str]
    ignored: tuple[str, ...] = ()
    notes: tuple[str, ...] = field(default=())

    @property
    def measured(self) -> dict[str, bool]:
        """Whether every joint has a ``dq`` / ``ddq`` column."""
        return {g: all(g in self.columns[j] for j in self.joints) for g in ("dq", "ddq")}

    def groups(self) -> list[str]:
        """The quantities read from the file, in ``q, dq, ddq, u`` order."""
        measured = self.measured
        return [g for g in ("q", "dq", "ddq", "u") if g in ("q", "u") or measured[g]]


# --- stage 2: columns ------------------------------------------------------------------------


def _time_column(table: Table, time_column: str | None, time_unit: str | None) -> tuple[int, float]:
    names = table.names
    if time_column is not None:
        if time_column not in names:
            raise table.error(f"no column {time_column!r} (time_column); the header has "
                              f"{', '.join(names[:12])}{' ...' if len(names) > 12 else ''}",
                              line=table.header_line)
        hits = [names.index(time_column)]
    else:
        hits = time_columns(names)
    if not hits:
        raise table.error("no time column (one named t, time, __time, stamp, timestamp, header.stamp or "
                          "%time; time_column names another)", line=table.header_line)
    if len(hits) > 1:
        listed = " and ".join(f"{names[c]!r} (column {c + 1})" for c in hits)
        raise table.error(f"columns {listed} are all time columns: choose one with time_column= "
                          "(--time-column)", line=table.header_line, column=hits[1])
    c = hits[0]
    name, unit = split_unit(names[c])
    scale = 1e-9 if name.lower() in NANOSECOND_NAMES else 1.0
    if unit:
        if unit not in _TIME_UNITS:
            raise table.error(f"column {names[c]!r}: unknown time unit {unit!r} ({', '.join(_TIME_UNITS)})",
                              line=table.header_line, column=c)
        scale = _TIME_UNITS[unit]
    if time_unit is not None:
        if time_unit not in _TIME_UNITS:
            raise ParameterError("time_unit", f"unknown {time_unit!r} (choose from {', '.join(_TIME_UNITS)})")
        scale = _TIME_UNITS[time_unit]
    return c, scale


def _add(found: dict, joint: str, group: str, c: int) -> None:
    found.setdefault(joint, {}).setdefault(group, []).append(c)


def _effort_words(effort: str | None) -> dict[str, str]:
    words = {k: v for k, v in _QUANTITIES.items() if v != "u" or effort is None}
    if effort is not None:
        words[effort.lower()] = "u"
    return words


def _joint_states_columns(names: list[str], time_col: int, known: set[str], words: dict[str, str]):
    """``{joint: {group: [columns]}}`` of the per-joint, per-quantity layout, in file order."""
    out: dict[str, dict[str, list[int]]] = {}
    for c, raw in enumerate(names):
        if c == time_col:
            continue
        toks = name_tokens(split_unit(raw)[0])
        quantity = [k for k, t in enumerate(toks) if t.lower() in words]
        if len(quantity) != 1 or len(toks) < 2:
            continue
        k = quantity[0]
        others = [t for i, t in enumerate(toks) if i != k]
        if any(t in known for t in others):
            joint = next(t for t in others if t in known)
        elif k == len(toks) - 1:
            joint = toks[k - 1]
        elif k == 0:
            joint = toks[1]
        else:
            continue
        _add(out, joint, words[toks[k].lower()], c)
    return out


def _plain_columns(names: list[str], time_col: int, effort: str | None):
    out: dict[str, dict[str, list[int]]] = {}
    for c, raw in enumerate(names):
        if c == time_col:
            continue
        name = split_unit(raw)[0]
        if effort is not None and name.lower().startswith(effort.lower()):
            rest = name[len(effort):]
            # torquesm_j1 or TorqueSm1
            if (rest[:1] == "_" and rest[1:]) or (rest.isascii() and rest.isdigit()):
                _add(out, rest.lstrip("_"), "u", c)
            continue
        m = _PLAIN.match(name)
        if m and not (effort is not None and m.group(1) == "u"):
            _add(out, m.group(2), m.group(1), c)
    return out


def _numbered_columns(names: list[str], time_col: int, words: dict[str, str]):
    out: dict[str, dict[str, list[int]]] = {}
    for c, raw in enumerate(names):
        m = _NUMBERED.match(split_unit(raw)[0])
        if c != time_col and m and m.group(1).lower() in words:
            _add(out, str(int(m.group(2))), words[m.group(1).lower()], c)
    return out


def _suffix_of(a: str, b: str) -> bool:
    """``b`` ends with ``a`` at a name boundary (``panda_joint1`` ends with ``joint1``)."""
    return len(b) > len(a) and b.endswith(a) and bool(_BOUNDARY.fullmatch(b[-len(a) - 1]))


def _match_joints(table: Table, file_joints: list[str], known: tuple[str, ...],
                  joint_map: Mapping[str, str]) -> tuple[dict[str, str], list[str]]:
    """``{model joint: file joint}`` and the notes on how they were matched."""
    line = table.header_line
    for src, dst in joint_map.items():
        if src not in file_joints:
            raise ParameterError("joint_map", f"{src!r} is no joint of {table.path} (its joints: "
                                 f"{', '.join(file_joints)})")
        if dst not in known:
            raise ParameterError("joint_map", f"{dst!r} is no joint of the model ({', '.join(known)})")
    targets = list(joint_map.values())
    if len(set(targets)) != len(targets):
        raise ParameterError("joint_map", f"maps two file joints onto one model joint: {dict(joint_map)}")
    found = {dst: src for src, dst in joint_map.items()}
    taken = set(joint_map)
    for j in known:
        if j not in found and j in file_joints and j not in taken:
            found[j] = j
            taken.add(j)
    by_suffix = []

    def prefix(j: str, f: str) -> tuple[str, str]:  # what one name adds to the other
        return ("file", f[:-len(j)]) if len(f) > len(j) else ("model", j[:-len(f)])

    candidates = {j: [f for f in file_joints if f not in taken and (_suffix_of(j, f) or _suffix_of(f, j))]
                  for j in known if j not in found}
    # a prefix shared by more joints wins: panda_joint1 over panda_finger_joint1 for joint1
    votes: dict[tuple[str, str], int] = {}
    for j, hits in candidates.items():
        for f in hits:
            votes[prefix(j, f)] = votes.get(prefix(j, f), 0) + 1
    for j, hits in candidates.items():
        hits = [f for f in hits if f not in taken]
        best = max((votes[prefix(j, f)] for f in hits), default=0)
        top = [f for f in hits if votes[prefix(j, f)] == best]
        if len(top) > 1:
            raise DataFormatError(table.path, f"the model's joint {j!r} matches the file's joints "
                                  f"{', '.join(top)} by suffix: map it with joint_map (--joint-map "
                                  f"{top[0]}={j})", line=line)
        if top:
            found[j] = top[0]
            taken.add(top[0])
            by_suffix.append(f"{top[0]}={j}")
    missing = [j for j in known if j not in found]
    if missing:
        raise DataFormatError(table.path, f"no columns for the model's joints {', '.join(missing)} (the file "
                              f"has joints {', '.join(file_joints)}); map names with joint_map "
                              f"(--joint-map FILE_JOINT=MODEL_JOINT)", line=line)
    notes = [f"log joints matched to the model's by a unique name suffix: {', '.join(by_suffix)}"] \
        if by_suffix else []
    return found, notes


def map_columns(table: Table, joint_names: Sequence[str] | None = None, *, layout: str | None = None,
                joint_map: Mapping[str, str] | None = None, time_column: str | None = None,
                time_unit: str | None = None, effort: str | None = None) -> LogColumns:
    """The time column and each joint's columns of ``table`` (see the module docstring).

    Raises :class:`DataFormatError` on the header line for a missing time column, missing
    joints or quantities, and two columns for one quantity (naming both).
    """
    if layout is not None and layout not in LAYOUTS:
        raise ParameterError("layout", f"unknown {layout!r} (choose from {', '.join(LAYOUTS)})")
    if effort is not None and not (isinstance(effort, str) and _WORD.fullmatch(effort)):
        raise ParameterError("effort", f"must be a column-name word such as TorqueSm, got {effort!r}")
    if joint_map is not None and not (isinstance(joint_map, Mapping) and all(
            isinstance(k, str) and isinstance(v, str) for k, v in joint_map.items())):
        raise ParameterError("joint_map", f"must map file joint names to model joint names (str: str), "
                             f"got {joint_map!r:.80}")
    for name, value in (("time_column", time_column), ("time_unit", time_unit)):
        if value is not None and not isinstance(value, str):
            raise ParameterError(name, f"must be a string, got {type(value).__name__}")
    joint_map = dict(joint_map or {})
    known = None if joint_names is None else tuple(str(j) for j in joint_names)
    names, line = table.names, table.header_line
    time_col, scale = _time_column(table, time_column, time_unit)
    words = _effort_words(effort)
    tokens = set(known or ()) | set(joint_map)
    finders = {"joint_states": lambda: _joint_states_columns(names, time_col, tokens, words),
               "numbered": lambda: _numbered_columns(names, time_col, words),
               "plain": lambda: _plain_columns(names, time_col, effort)}
    if layout is None:
        layout = next((k for k in ("joint_states", "numbered") if finders[k]()), "plain")
    found = finders[layout]()
    if not found:
        example = {"joint_states": "/joint_states/<joint>/position", "numbered": "Position1",
                   "plain": "q_1"}[layout]
        raise table.error(f"no joint columns of the {layout} layout (e.g. {example})", line=line)
    for joint, groups in found.items():
        for group, cols in groups.items():
            if len(cols) > 1:
                listed = " and ".join(f"{names[c]!r} (column {c + 1})" for c in cols)
                raise table.error(f"columns {listed} are both joint {joint}'s {_WORDS[group]}: keep one "
                                  "(or choose the effort channel with effort=, --effort)",
                                  line=line, column=cols[1])
    columns = {j: {g: cols[0] for g, cols in groups.items()} for j, groups in found.items()}
    file_joints = list(columns)
    notes: list[str] = []
    numbered = layout in ("plain", "numbered") and all(j.isdigit() for j in file_joints)
    if numbered:  # q_1..q_n: the model's joints in model order
        if joint_map:
            raise ParameterError("joint_map", f"{table.path} numbers its joints ({layout} layout): they "
                                 "are the model's in model order, no names to map")
        file_joints.sort(key=int)
        if known is not None and len(file_joints) != len(known):
            raise table.error(f"{len(file_joints)} joints (numbered {file_joints[0]}..{file_joints[-1]}) but "
                              f"the model has {len(known)} ({', '.join(known)})", line=line)
        out_names = known or tuple(f"q{j}" for j in file_joints)
        match = dict(zip(out_names, file_joints, strict=True))
        joints, ignored = list(out_names), []
    elif known is None:  # every joint with a position and an effort column
        match = {joint_map.get(j, j): j for j in file_joints}
        joints = [joint_map.get(j, j) for j in file_joints if {"q", "u"} <= set(columns[j])]
        ignored = [j for j in file_joints if joint_map.get(j, j) not in joints]
    else:
        match, notes = _match_joints(table, file_joints, known, joint_map)
        joints = list(known)
        ignored = [j for j in file_joints if j not in match.values()]
    out = {j: columns[match[j]] for j in joints}
    for group in ("q", "u"):
        lacking = [j for j in joints if group not in out[j]]
        if lacking:
            raise table.error(f"no {_WORDS[group]} column for joints {', '.join(lacking)}", line=line)
    return LogColumns(layout, time_col, scale, tuple(joints), out, {j: match[j] for j in joints},
                      tuple(ignored), tuple(notes))


# --- stage 3: values --------------------------------------------------------------------------


def read_times(table: Table, cols: LogColumns) -> np.ndarray:
    """Each row's time in seconds after the first row's, read exactly (decimal arithmetic).

    The magnitude check applies to the seconds, after the unit's scaling, so epoch
    nanoseconds (1.7e18) are read; a bare column with values beyond 1e15 (thirty million
    years in seconds) is refused as an unstated unit.
    """
    c = cols.time
    cells = table.cells(c)
    if not cells:
        return np.empty(0)
    values = []
    for (line, _), token in zip(table.rows, cells, strict=True):
        try:
            number = parse_float(token)
        except ValueError:
            raise table.error(f"not a number: {token!r}", line=line, column=c) from None
        if not math.isfinite(number):
            raise table.error(f"non-finite time {token!r}", line=line, column=c)
        if cols.time_scale == 1.0 and abs(number) > 1e15:
            raise table.error(f"time {token} is beyond 1e15 s: nanoseconds? state the unit in the "
                              f"header ({table.names[c]} [ns]) or with time_unit= (--time-unit)",
                              line=line, column=c)
        if abs(number * cols.time_scale) > MAX_ABS:
            raise table.error(f"absurd time {token!r} (beyond {MAX_ABS:g} s)", line=line, column=c)
        values.append(Decimal(token))
    scale = Decimal(repr(cols.time_scale))
    return np.array([float((v - values[0]) * scale) for v in values])


def read_signals(table: Table, cols: LogColumns) -> dict[str, np.ndarray]:
    """``{group: (rows, joints)}`` of the raw values, each cell strictly parsed."""
    groups, n = cols.groups(), len(cols.joints)
    values = table.numbers([cols.columns[j][g] for g in groups for j in cols.joints])  # one pass
    return {g: values[:, k * n:(k + 1) * n] for k, g in enumerate(groups)}


# --- stage 4, 5: dead channels and stale rows ----------------------------------------------------


def dead_channels(table: Table, cols: LogColumns, signals: Mapping[str, np.ndarray]) -> None:
    """Refuse constant channels: one error naming the file and every dead column.

    A channel is dead when it never changes, or when its standard deviation is below
    :data:`DEAD_RTOL` of the largest among the joints' channels of the same quantity (a
    torque channel left at its offset while the others carry the motion).
    """
    dead = []
    for g, x in signals.items():
        spread = np.std(x, axis=0)
        top = float(spread.max()) if spread.size else 0.0
        for j, joint in enumerate(cols.joints):
            if np.ptp(x[:, j]) == 0 or spread[j] < DEAD_RTOL * top:
                dead.append((cols.columns[joint][g], g, joint, float(spread[j]), top))
    if not dead:
        return
    dead.sort()
    names = table.names
    listed = ", ".join(f"{names[c]!r} (column {c + 1}, joint {joint}'s {_WORDS[g]}"
                       + (f", constant {float(signals[g][0, cols.joints.index(joint)]):g})" if s == 0 else
                          f", spread {s:.2g} against {top:.2g})")
                       for c, g, joint, s, top in dead)
    fixes = []
    if any(g == "u" for _, g, _, _, _ in dead):
        fixes.append("choose another effort channel with effort=, --effort")
    if any(g != "u" for _, g, _, _, _ in dead):
        fixes.append("a joint that does not move is not identified by this log")
    raise table.error(f"dead channel{'s' if len(dead) > 1 else ''}: {listed}; a log needs live channels "
                      f"({'; '.join(fixes)})", column=dead[0][0])


def stale_rows(signals: Mapping[str, np.ndarray]) -> np.ndarray:
    """Mask of the rows that repeat the previous row in every channel (a logger's stale sample)."""
    rows = np.hstack(list(signals.values()))
    stale = np.zeros(rows.shape[0], dtype=bool)
    stale[1:] = np.all(rows[1:] == rows[:-1], axis=1)
    return stale


# --- stage 6, 7: gaps and resampling -------------------------------------------------------------


def _check_increasing(table: Table, cols: LogColumns, t: np.ndarray, lines: Sequence[int]) -> None:
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        raise table.error(f"time {t[k]:.9g} s does not increase (previous {t[k - 1]:.9g} s)",
                          line=lines[k], column=cols.time)


def find_gaps(t: np.ndarray, factor: float = GAP_FACTOR) -> tuple[float, np.ndarray]:
    """The median interval and the indices ``k`` where ``t[k + 1] - t[k]`` exceeds ``factor`` of it."""
    step = np.diff(t)
    median = float(np.median(step))
    return median, np.flatnonzero(step > factor * median)


def resample(t: np.ndarray, signals: Mapping[str, np.ndarray], rate: float) -> tuple[np.ndarray, dict]:
    """The signals on the grid ``t[0] + k / rate`` (cubic spline per channel)."""
    from scipy.interpolate import CubicSpline

    n_out = math.floor((t[-1] - t[0]) * rate + 1e-9) + 1
    grid = t[0] + np.arange(n_out) / rate
    return grid, {g: CubicSpline(t, x, axis=0)(grid) for g, x in signals.items()}


# --- stage 8-11: filtering ----------------------------------------------------------------------


def excitation_cutoff(q: np.ndarray, rate: float) -> tuple[float, float]:
    """``(cutoff, band edge)`` in Hz from the positions' spectrum.

    The band edge is the lowest frequency below which :data:`BAND_POWER` of the detrended,
    Hann-windowed positions' power lies (joints weighted equally); the cutoff is
    :data:`CUTOFF_FACTOR` times it, within ``[MIN_CUTOFF, MAX_CUTOFF_SHARE * rate]``.
    """
    x = np.asarray(q, dtype=float)
    n = x.shape[0]
    k = np.arange(n)
    slope = np.polynomial.polynomial.polyfit(k, x, 1)  # the trend would leak over the band
    x = x - (slope[0] + np.outer(k, slope[1]))
    power = np.abs(np.fft.rfft(x * np.hanning(n)[:, None], axis=0)) ** 2
    total = power.sum(axis=0)
    live = total > 0
    if not live.any():
        return max(MIN_CUTOFF, min(DEFAULT_CUTOFF, MAX_CUTOFF_SHARE * rate)), 0.0
    share = (power[:, live] / total[live]).mean(axis=1)
    freqs = np.fft.rfftfreq(n, 1.0 / rate)
    edge = float(freqs[min(int(np.searchsorted(np.cumsum(share), BAND_POWER)), freqs.size - 1)])
    return float(np.clip(CUTOFF_FACTOR * edge, MIN_CUTOFF, MAX_CUTOFF_SHARE * rate)), edge


@dataclass(frozen=True)
class FilterSpec:
    """A zero-phase filter: Butterworth of ``order`` at ``cutoff`` Hz, or Savitzky-Golay of
    ``window`` samples and ``polyorder``, for signals at ``rate`` Hz."""

    smoother: str
    rate: float
    cutoff: float
    order: int
    window: int
    polyorder: int

    @property
    def padding(self) -> int:
        return 6 * math.ceil(self.rate / self.cutoff)

    def band(self) -> float:
        """The filter's pass band (Hz): the cutoff, or a Savitzky-Golay filter's -3 dB point."""
        if self.smoother == "butterworth":
            return self.cutoff
        return min(self.rate / 2, (self.polyorder + 1) / (3.2 * self.window - 4.6) * self.rate)


def smooth(x: np.ndarray, spec: FilterSpec, deriv: int = 0) -> np.ndarray:
    """Zero-phase filtering of ``x`` (rows are samples) and its ``deriv``-th derivative."""
    from scipy.signal import butter, filtfilt, savgol_filter

    if spec.smoother == "savgol":
        return savgol_filter(x, spec.window, spec.polyorder, deriv=deriv, delta=1.0 / spec.rate, axis=0)
    b, a = butter(spec.order, spec.cutoff / (spec.rate / 2.0))
    pad = min(x.shape[0] - 1, spec.padding)  # edge transients land in the padding
    y = filtfilt(b, a, x, axis=0, padlen=pad)
    for _ in range(deriv):
        y = np.gradient(y, 1.0 / spec.rate, axis=0)
    return y


def velocity_lag(q: np.ndarray, dq: np.ndarray, spec: FilterSpec, trim: int = 0) -> tuple[float, list[float]]:
    """Delay (seconds) of the measured velocity behind the derivative of the position.

    Both go through the same zero-phase filter; the lag ``L`` is the least-squares fit of
    ``dq(t) = d/dt q(t - L)`` (Gauss-Newton on the shifted derivative, joints pooled, each
    scaled by its spread), within :data:`MAX_LAG`. Positive: the velocity is late. A
    cross-correlation peak would not do: a sub-hertz motion's correlation is flat over
    milliseconds. Also per joint.
    """
    derived = smooth(q, spec, 1)
    accel = np.gradient(derived, 1.0 / spec.rate, axis=0)
    measured = smooth(dq, spec)
    n = q.shape[0]
    keep = np.arange(trim, n - trim) if n > 2 * trim + 8 else np.arange(n)
    k = np.arange(n, dtype=float)

    def lag_of(js: list[int]) -> float:
        scale = np.std(derived[keep][:, js], axis=0)
        live = [j for j, s in zip(js, scale, strict=True) if s > 0]
        if not live:
            return 0.0
        w = 1.0 / np.std(derived[keep][:, live], axis=0)
        lag = 0.0
        for _ in range(8):
            at = keep - lag * spec.rate
            d = np.column_stack([np.interp(at, k, derived[:, j]) for j in live]) * w
            a = np.column_stack([np.interp(at, k, accel[:, j]) for j in live]) * w
            r = measured[keep][:, live] * w - d
            step = float(np.sum(r * a) / max(np.sum(a * a), 1e-300))
            lag = float(np.clip(lag - step, -MAX_LAG, MAX_LAG))
            if abs(step) < 1e-9:
                break
        return lag

    joints = list(range(q.shape[1]))
    return lag_of(joints), [lag_of([j]) for j in joints]


def torque_noise(u_raw: np.ndarray, u_filtered: np.ndarray, spec: FilterSpec) -> np.ndarray:
    """Per-joint standard deviation of the torque noise, from the unfiltered torque.

    What the filter removed, ``u_raw - u_filtered``, holds the noise above the pass band;
    white noise spreads evenly up to the Nyquist frequency, so its variance is scaled by
    ``nyquist / (nyquist - band)``.
    """
    nyquist = spec.rate / 2.0
    removed = np.asarray(u_raw, dtype=float) - np.asarray(u_filtered, dtype=float)
    share = max(1.0 - spec.band() / nyquist, 1e-3)
    return np.sqrt(np.mean(removed ** 2, axis=0) / share)


# --- the whole reader ---------------------------------------------------------------------------


def _segment(signals: dict[str, np.ndarray], measured: dict[str, bool], spec: FilterSpec, trim: int,
             lag: float | None) -> tuple[dict[str, np.ndarray], dict[str, str], np.ndarray]:
    """One gap-free, uniform segment filtered and trimmed: ``(q, dq, ddq, u)``, what was
    estimated, and the torque noise per joint."""
    estimated = {}
    how = ("central differences of the filtered" if spec.smoother == "butterworth"
           else "Savitzky-Golay derivative of")
    q = smooth(signals["q"], spec)
    dq_raw = signals["dq"] if measured["dq"] else signals["q"]  # the latter never used as dq
    if measured["dq"] and lag:  # dq(t) is the velocity at t - lag: read it at t + lag
        n = dq_raw.shape[0]
        k = np.arange(n, dtype=float)
        dq_raw = np.column_stack([np.interp(k + lag * spec.rate, k, dq_raw[:, j])
                                  for j in range(dq_raw.shape[1])])
    if measured["dq"]:
        dq = smooth(dq_raw, spec)
    else:
        dq = smooth(signals["q"], spec, 1)
        estimated["dq"] = f"{how} positions"
    if measured["ddq"]:
        ddq = smooth(signals["ddq"], spec)
    elif measured["dq"]:
        ddq = smooth(dq_raw, spec, 1)
        estimated["ddq"] = f"{how} measured velocities"
    else:
        ddq = smooth(signals["q"], spec, 2)
        estimated["ddq"] = f"{how} positions (second derivative)"
    u = smooth(signals["u"], spec)
    keep = slice(trim, q.shape[0] - trim)
    noise = torque_noise(signals["u"][keep], u[keep], spec)
    return {"q": q[keep], "dq": dq[keep], "ddq": ddq[keep], "u": u[keep]}, estimated, noise


def load_log(
    path: str | Path,
    joint_names=None,
    *,
    layout: str | None = None,
    rate: float | None = None,
    smoother: str = "butterworth",
    cutoff: float | None = None,
    order: int = DEFAULT_ORDER,
    savgol_window: int = 21,
    savgol_order: int = 3,
    trim: int | None = None,
    units=(),
    joint_map: Mapping[str, str] | None = None,
    time_column: str | None = None,
    time_unit: str | None = None,
    effort: str | None = None,
    gaps: str = "refuse",
    max_gap: float = MAX_GAP,
    compensate_lag: bool = False,
    max_bytes: int = MAX_FILE_BYTES,
) -> TorqueDataset:
    """Read a CSV robot log into a :class:`TorqueDataset` (see the module docstring).

    Parameters
    ----------
    path
        The CSV file.
    joint_names
        The model's joints, in model order (e.g. ``robot.joint_names``): the data set's
        columns follow it. None: every joint of the file, in file order.
    layout
        ``"joint_states"``, ``"plain"`` or ``"numbered"``; None tells them apart by the header.
    rate
        Sample rate (Hz) of the output; None keeps the log's (median interval's) rate,
        resampling only uneven timestamps.
    smoother, cutoff, order, savgol_window, savgol_order
        The zero-phase filter: Butterworth of ``order`` at ``cutoff`` Hz (None: from the
        excitation's spectrum, :func:`excitation_cutoff`), or Savitzky-Golay with an odd
        ``savgol_window`` (samples) and polynomial ``savgol_order``.
    trim
        Samples dropped at each end (default: ``3 ceil(rate / cutoff)``; for Savitzky-Golay
        half its window).
    units
        Position unit per joint (``"rad"``/``"m"``), as :class:`TorqueDataset` takes them.
    joint_map
        ``{file joint: model joint}`` for names that differ.
    time_column, time_unit
        The time column's name (when several qualify) and its unit (``s, ms, us, ns``),
        overriding the header's.
    effort
        The word naming the effort columns (``"TorqueSm"`` for ``TorqueSm1..7``) instead of
        ``effort`` / ``torque``.
    gaps, max_gap
        A gap above ``max_gap`` median intervals is refused (``"refuse"``) or splits the log
        into segments processed on their own and stacked (``"split"``).
    compensate_lag
        Shift the measured velocity by its estimated lag (:func:`velocity_lag`).

    Returns
    -------
    TorqueDataset
        With ``metadata["log"]`` saying what was read, dropped, resampled, filtered and
        estimated, and ``notes`` worth a user's attention.
    """
    path = Path(path)
    if smoother not in SMOOTHERS:
        raise ParameterError("smoother", f"unknown {smoother!r} (choose from {', '.join(SMOOTHERS)})")
    if gaps not in GAPS:
        raise ParameterError("gaps", f"unknown {gaps!r} (choose from {', '.join(GAPS)})")
    if cutoff is not None:
        validate.positive("cutoff", cutoff)
    max_gap = validate.positive("max_gap", max_gap)
    if max_gap < GAP_FACTOR:
        raise ParameterError("max_gap", f"must be at least {GAP_FACTOR} median intervals, got {max_gap:g}")
    compensate_lag = validate.flag("compensate_lag", compensate_lag)
    validate.integer("order", order, minimum=1, maximum=8, strict=True)
    savgol_order = validate.integer("savgol_order", savgol_order, strict=True)
    savgol_window = validate.integer("savgol_window", savgol_window, strict=True)
    if savgol_window % 2 == 0 or savgol_window <= savgol_order or savgol_order < 2:
        raise ParameterError("savgol_window", f"must be odd and above savgol_order (>= 2), got "
                             f"{savgol_window} and {savgol_order}")
    if rate is not None:
        validate.positive("rate", rate)
    table = read_table(path, fmt="log", max_bytes=max_bytes)
    cols = map_columns(table, joint_names, layout=layout, joint_map=joint_map, time_column=time_column,
                       time_unit=time_unit, effort=effort)
    notes = list(cols.notes)
    if len(table.rows) < 4:
        raise DataFormatError(path, f"{len(table.rows)} data rows; a log needs at least 4")
    t = read_times(table, cols)
    signals = read_signals(table, cols)
    dead_channels(table, cols, signals)
    lines = [line for line, _ in table.rows]
    stale = stale_rows(signals)
    if stale.any():
        keep = ~stale
        t, signals = t[keep], {g: x[keep] for g, x in signals.items()}
        lines = [line for line, k in zip(lines, keep, strict=True) if k]
        notes.append(f"dropped {int(stale.sum())} stale rows ({stale.mean():.1%}) that repeat the previous "
                     f"row in every channel (first at line {table.rows[int(np.argmax(stale))][0]})")
    _check_increasing(table, cols, t, lines)
    step = np.diff(t)
    median, gap_at = find_gaps(t)
    info: dict = {"layout": cols.layout, "file_rows": len(table.rows), "time_column": table.names[cols.time],
                  "joint_columns": {j: {g: table.names[c] for g, c in cols.columns[j].items()}
                                    for j in cols.joints},
                  "ignored_joints": list(cols.ignored),
                  "interval_s": {"median": median, "min": float(step.min()), "max": float(step.max())},
                  "stale_rows_dropped": int(stale.sum())}
    if cols.layout == "joint_states" and any(cols.file_names[j] != j for j in cols.joints):
        info["file_joints"] = dict(cols.file_names)
    # the median interval, not the mean: a gap or dropped rows would lower a mean's rate
    out_rate = float(rate) if rate is not None else 1.0 / median
    big = gap_at[step[gap_at] > max_gap * median]
    if gap_at.size:
        k = int(gap_at[np.argmax(step[gap_at])])
        info["gaps"] = {"count": int(gap_at.size), "largest_s": float(step[k]), "at_line": lines[k + 1],
                        "factor": GAP_FACTOR, "limit_intervals": max_gap}
        notes.append(f"{gap_at.size} gaps above {GAP_FACTOR:g} median intervals ({median * 1e3:.4g} ms) "
                     f"in the timestamps, the largest {step[k]:.4g} s before line {lines[k + 1]}"
                     + ("" if big.size else "; interpolated by the spline"))
    if big.size and gaps == "refuse":
        k = int(big[0])
        raise table.error(f"a gap of {step[k]:.4g} s ({step[k] / median:.4g} median intervals of "
                          f"{median:.4g} s) after time {t[k]:.6g} s; gaps above {max_gap:g} intervals are "
                          "not interpolated: gaps='split' (--gaps split) uses the segments on either side, "
                          "max_gap= (--max-gap) raises the limit", line=lines[k + 1], column=cols.time)
    bounds = [0, *(int(k) + 1 for k in big), t.size]
    parts = [(bounds[i], bounds[i + 1]) for i in range(len(bounds) - 1)]
    inner = np.delete(step, big)  # a split gap is no jitter: the segments on its sides may be even
    uneven = inner.size > 0 and float(np.max(np.abs(inner - median))) > JITTER_RTOL * median
    segments = []
    for a, b in parts:
        ts = t[a:b]
        seg = {g: x[a:b] for g, x in signals.items()}
        if ts.size >= 2 and (uneven or rate is not None):
            _, seg = resample(ts, seg, out_rate)
        segments.append(seg)
    if uneven or rate is not None:
        info["resampled"] = {"reason": "uneven timestamps" if uneven else "a requested rate",
                             "method": "cubic spline", "rate_hz": out_rate,
                             "samples": int(sum(s["q"].shape[0] for s in segments))}
    else:
        info["resampled"] = False
    longest = max(segments, key=lambda s: s["q"].shape[0])
    nyquist = out_rate / 2.0
    if cutoff is None and smoother == "butterworth":
        cutoff, edge = excitation_cutoff(longest["q"], out_rate)
        cutoff_source = (f"excitation spectrum: {BAND_POWER:.0%} of the positions' power lies below "
                         f"{edge:.3g} Hz; the cutoff is {CUTOFF_FACTOR:g}x that")
        notes.append(f"low-pass cutoff {cutoff:.3g} Hz chosen from the excitation's spectrum "
                     f"({BAND_POWER:.0%} of the positions' power below {edge:.3g} Hz); --cutoff sets another")
    else:
        cutoff = DEFAULT_CUTOFF if cutoff is None else float(cutoff)
        cutoff_source = "given"
    if smoother == "butterworth" and cutoff >= nyquist:
        raise ParameterError("cutoff", f"{cutoff:g} Hz is at or above the Nyquist frequency "
                             f"{nyquist:g} Hz of the {out_rate:g} Hz log")
    spec = FilterSpec(smoother, out_rate, cutoff, order, savgol_window, savgol_order)
    if trim is None:
        trim = 3 * math.ceil(out_rate / cutoff) if smoother == "butterworth" else savgol_window // 2
    trim = validate.integer("trim", trim, minimum=0, strict=True)
    measured = cols.measured

    def too_short(n: int) -> bool:
        return n - 2 * trim < 2 or (smoother == "savgol" and n < savgol_window) or \
            (smoother == "butterworth" and n <= 3 * (order + 1))

    usable = [s for s in segments if not too_short(s["q"].shape[0])]
    if not usable:
        raise DataFormatError(path, f"{longest['q'].shape[0]} samples are too few for the {smoother} "
                              f"filter and trimming {trim} samples at each end")
    if len(parts) > 1:
        info["segments"] = {"count": len(parts), "used": len(usable),
                            "samples": [s["q"].shape[0] for s in segments]}
        notes.append(f"split at {len(parts) - 1} gaps above {max_gap:g} median intervals into {len(parts)} "
                     f"segments, each filtered on its own; {len(usable)} long enough are stacked")
    lag = None
    if measured["dq"]:
        main = max(usable, key=lambda s: s["q"].shape[0])
        # a quarter of the cutoff: the lag shows in the motion's band; above it the noise of the
        # differentiated positions biases the fit (ms on the Kinova logs at 20 Hz)
        band = spec.band()
        lag_spec = replace(spec, smoother="butterworth", cutoff=min(band, max(band / 4, MIN_CUTOFF)))
        lag, per_joint = velocity_lag(main["q"], main["dq"], lag_spec, trim)
        info["velocity_lag"] = {"seconds": lag, "samples": lag * out_rate, "per_joint_s": per_joint,
                                "compensated": compensate_lag}
        if abs(lag * out_rate) >= 0.5:
            fix = "; compensated" if compensate_lag else "; compensate_lag (--compensate-lag) shifts it"
            notes.append(f"the logged velocity lags the derivative of the position by {lag * 1e3:.3g} ms "
                         f"({lag * out_rate:.3g} samples){fix}")
    results = [_segment(s, measured, spec, trim, lag if compensate_lag else None) for s in usable]
    stacked = {g: np.vstack([r[0][g] for r in results]) for g in ("q", "dq", "ddq", "u")}
    noise = np.sqrt(np.average(np.vstack([r[2] ** 2 for r in results]), axis=0,
                               weights=[r[0]["q"].shape[0] for r in results]))
    if smoother == "butterworth":
        info["filter"] = {"kind": "butterworth", "order": order, "cutoff_hz": cutoff,
                          "cutoff_source": cutoff_source,
                          "zero_phase": "scipy.signal.filtfilt (forwards and backwards)",
                          "edge_padding_samples": min(longest["q"].shape[0] - 1, spec.padding)}
    else:
        info["filter"] = {"kind": "savitzky-golay", "window_samples": savgol_window,
                          "polyorder": savgol_order}
    info["filtered"] = cols.groups()
    info["estimated"] = results[0][1]
    info["trimmed_samples_each_end"] = trim
    info["torque_noise"] = {"sigma": noise.tolist(), "band_hz": [spec.band(), nyquist],
                            "method": "the unfiltered torque's part above the pass band, scaled to the "
                                      "whole band (white noise)"}
    info["notes"] = notes
    return TorqueDataset(stacked["q"], stacked["dq"], stacked["ddq"], stacked["u"], rate=out_rate,
                         joint_names=cols.joints, units=tuple(units), metadata={"source": "log", "log": info},
                         source=str(path))


def log_text(ds: TorqueDataset, *, layout: str = "joint_states", times=None,
             channels=("q", "dq", "u"), prefix: str = "/joint_states") -> str:
    """A data set written as a CSV log (the inverse of :func:`load_log` up to its filtering).

    ``times`` (default: ``k / rate``) gives each sample's timestamp in seconds; ``channels``
    picks the quantities written (positions and efforts are required by the reader).
    """
    if layout not in ("joint_states", "plain"):
        raise ParameterError("layout", f"unknown {layout!r} (choose from joint_states, plain)")
    bad = [c for c in channels if c not in ("q", "dq", "ddq", "u")]
    if bad or "q" not in channels or "u" not in channels:
        raise ParameterError("channels", f"need q and u among q, dq, ddq, u; got {list(channels)}")
    if times is None:
        if ds.rate is None:
            raise ParameterError("times", f"{ds.source} has no rate: give the timestamps")
        times = np.arange(ds.n_samples) / ds.rate
    times = np.asarray(times, dtype=float)
    if times.shape != (ds.n_samples,):
        raise ParameterError("times", f"expected {ds.n_samples} timestamps, got shape {times.shape}")
    names, blocks = ["__time" if layout == "joint_states" else "t"], [times[:, None]]
    for j, joint in enumerate(ds.joint_names):
        for g in channels:
            names.append(f"{prefix}/{joint}/{_WORDS[g]}" if layout == "joint_states" else f"{g}_{j + 1}")
            blocks.append(getattr(ds, g)[:, j:j + 1])
    buf = io.StringIO()
    buf.write(",".join(names) + "\n")
    np.savetxt(buf, np.hstack(blocks), fmt="%.16e", delimiter=",")
    return buf.getvalue()
