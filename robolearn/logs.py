"""Robot logs in: CSV files with a time column and named joint signals, as a :class:`TorqueDataset`.

Two layouts are read (one row per sample or message, comma separated, a header row):

``joint_states``
    What a ROS ``sensor_msgs/JointState`` topic exports as a table (PlotJuggler, rosbag
    converters): a time column and one column per joint and quantity, the name joining a
    joint name and ``position``, ``velocity`` or ``effort`` (and optionally
    ``acceleration``) with ``/`` or ``.`` in either order, under any prefix:
    ``__time, /joint_states/panda_joint1/position, ..., /joint_states/panda_joint1/effort``
    or ``time, position.j1, velocity.j1, effort.j1``.
``plain``
    ``t, q_1..q_n, u_1..u_n`` with optional ``dq_1..dq_n`` and ``ddq_1..ddq_n`` (``q1``
    and ``q_<joint name>`` are read too).

The time column is the one named ``t``, ``time``, ``__time``, ``stamp``, ``timestamp`` (any
prefix, e.g. ``header.stamp``) in seconds, or ``%time`` / ``field.header.stamp`` (rostopic's
nanoseconds); ``time [ms]``-style units ``s``, ``ms``, ``us``, ``ns`` are honoured.

Columns are mapped to the model's joints by name (:func:`load_log` with ``joint_names``);
joints the file has and the model lacks (a gripper) are ignored and listed. Processing, every
step recorded in the data set's ``metadata["log"]``:

1. Uneven timestamps (spread of the intervals above :data:`JITTER_RTOL` of their median) are
   resampled onto a uniform grid at ``rate`` (default: the mean interval's rate) with a
   cubic spline per channel, and the metadata says so with the interval statistics.
2. Measured signals are low-pass filtered without phase lag: a Butterworth filter of
   ``order`` applied forwards and backwards (:func:`scipy.signal.filtfilt`) at ``cutoff`` Hz
   (default :data:`DEFAULT_CUTOFF`), or a Savitzky-Golay filter (``smoother="savgol"``).
   Torques get the same filter as the states ("parallel filtering"), so that the rigid-body
   model sees both through the same lag-free band.
3. Missing velocities and accelerations are derivatives of the filtered positions (and
   measured velocities): central differences (:func:`numpy.gradient`) after Butterworth,
   the Savitzky-Golay derivative after Savitzky-Golay.
4. ``trim`` samples at each end (default: three periods of the cutoff, or the Savitzky-Golay
   half window), where the filters' edge effects sit, are dropped; the Butterworth filter
   pads each end by six periods of the cutoff (odd extension) so that its start-up
   transients fall outside the data.

Bad input is a :class:`~robolearn.errors.DataFormatError` naming the file, line and column:
no time column, a joint of the model missing from the file, a cell that is not a number,
timestamps that repeat or go backwards, a cutoff at or above the Nyquist frequency.
"""

from __future__ import annotations

import csv
import io
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from robolearn import validate
from robolearn.dataset import MAX_ABS, MAX_FILE_BYTES, TorqueDataset
from robolearn.errors import DataFormatError, ParameterError

__all__ = [
    "DEFAULT_CUTOFF", "DEFAULT_ORDER", "JITTER_RTOL", "LAYOUTS", "SMOOTHERS", "load_log",
    "log_text",
]

LAYOUTS = ("joint_states", "plain")
SMOOTHERS = ("butterworth", "savgol")
#: Butterworth cutoff (Hz) when none is given: well above the few-hertz band of an
#: excitation trajectory, well below the sensor noise of a 500 Hz - 1 kHz log.
DEFAULT_CUTOFF = 20.0
#: Butterworth order (applied twice by filtfilt: the magnitude response is squared).
DEFAULT_ORDER = 4
#: Timestamps count as uneven when ``max |dt - median(dt)| > JITTER_RTOL * median(dt)``.
JITTER_RTOL = 1e-6

_QUANTITIES = {"position": "q", "velocity": "dq", "acceleration": "ddq", "effort": "u"}
_TIME_NAMES = {"t", "time", "__time", "stamp", "timestamp", "%time"}
_NANOSECOND_NAMES = {"%time", "field.header.stamp"}
_TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9}
_PLAIN = re.compile(r"^(q|dq|ddq|u)_?(.+)$")
_UNIT = re.compile(r"^(.*?)\s*\[([^\]]*)\]\s*$")


def _split_unit(name: str) -> tuple[str, str]:
    m = _UNIT.match(name.strip())
    return (m.group(1).strip(), m.group(2).strip()) if m else (name.strip(), "")


def _tokens(name: str) -> list[str]:
    return [t for t in re.split(r"[/.]", name) if t]


def _time_column(path: Path, names: list[str], line: int) -> tuple[int, float]:
    """Index of the time column and its scale to seconds."""
    hits = []
    for c, raw in enumerate(names):
        name, unit = _split_unit(raw)
        toks = _tokens(name)
        if name.lower() in _NANOSECOND_NAMES or (toks and toks[-1].lower() in _TIME_NAMES):
            scale = 1e-9 if name.lower() in _NANOSECOND_NAMES else 1.0
            if unit:
                if unit not in _TIME_UNITS:
                    raise DataFormatError(path, f"column {raw.strip()!r}: unknown time unit {unit!r} "
                                          f"({', '.join(_TIME_UNITS)})", line=line, column=c + 1)
                scale = _TIME_UNITS[unit]
            hits.append((c, scale))
    if not hits:
        raise DataFormatError(path, "no time column (one named t, time, __time, stamp, timestamp, "
                              "header.stamp or %time)", line=line)
    return hits[0]


def _joint_states_columns(names: list[str], time_col: int, known: tuple[str, ...] | None):
    """``{joint: {group: column}}`` of the per-joint, per-quantity layout, in file order."""
    out: dict[str, dict[str, int]] = {}
    for c, raw in enumerate(names):
        if c == time_col:
            continue
        toks = _tokens(_split_unit(raw)[0])
        quantity = [k for k, t in enumerate(toks) if t.lower() in _QUANTITIES]
        if len(quantity) != 1 or len(toks) < 2:
            continue
        k = quantity[0]
        group = _QUANTITIES[toks[k].lower()]
        others = [t for i, t in enumerate(toks) if i != k]
        if known is not None and any(t in known for t in others):
            joint = next(t for t in others if t in known)
        elif k == len(toks) - 1:
            joint = toks[k - 1]
        elif k == 0:
            joint = toks[1]
        else:
            continue
        out.setdefault(joint, {})[group] = c
    return out


def _plain_columns(names: list[str], time_col: int):
    out: dict[str, dict[str, int]] = {}
    for c, raw in enumerate(names):
        if c == time_col:
            continue
        m = _PLAIN.match(_split_unit(raw)[0])
        if m:
            out.setdefault(m.group(2), {})[m.group(1)] = c
    return out


def _read_rows(path: Path, max_bytes: int) -> tuple[list[tuple[int, list[str]]], int]:
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise FileNotFoundError(2, "No such file or directory", str(path)) from None
    if not path.is_file():
        raise DataFormatError(path, "not a regular file")
    if size > max_bytes:
        raise DataFormatError(path, f"{size} bytes is beyond the {max_bytes}-byte limit of a data file")
    raw = path.read_bytes()
    if b"\x00" in raw:
        raise DataFormatError(path, "not a text file: it contains NUL bytes")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataFormatError(path, f"not a UTF-8 text file: byte {exc.start}") from None
    reader = csv.reader(io.StringIO(text, newline=""))
    rows = []
    try:
        for row in reader:
            if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#"):
                rows.append((reader.line_num, row))
    except csv.Error as exc:
        raise DataFormatError(path, f"not valid CSV ({exc})", line=reader.line_num) from None
    if not rows:
        raise DataFormatError(path, "empty file: no header")
    return rows, len(rows)


def _values(path: Path, rows, columns: list[int], width: int) -> np.ndarray:
    out = np.empty((len(rows), len(columns)))
    for k, (line, row) in enumerate(rows):
        if len(row) != width:
            raise DataFormatError(path, f"{len(row)} fields, the header has {width}", line=line)
        for i, c in enumerate(columns):
            token = row[c].strip()
            try:
                value = float(token)
            except ValueError:
                raise DataFormatError(path, f"not a number: {token!r}", line=line, column=c + 1) from None
            if not math.isfinite(value) or abs(value) > MAX_ABS:
                raise DataFormatError(path, f"non-finite or absurd value {token!r}", line=line,
                                      column=c + 1)
            out[k, i] = value
    return out


def _filtered(x: np.ndarray, smoother: str, rate: float, cutoff: float, order: int,
              window: int, polyorder: int, deriv: int = 0) -> np.ndarray:
    from scipy.signal import butter, filtfilt, savgol_filter

    if smoother == "savgol":
        return savgol_filter(x, window, polyorder, deriv=deriv, delta=1.0 / rate, axis=0)
    b, a = butter(order, cutoff / (rate / 2.0))
    pad = min(x.shape[0] - 1, 6 * math.ceil(rate / cutoff))  # edge transients land in the padding
    y = filtfilt(b, a, x, axis=0, padlen=pad)
    for _ in range(deriv):
        y = np.gradient(y, 1.0 / rate, axis=0)
    return y


def load_log(
    path: str | Path,
    joint_names=None,
    *,
    layout: str | None = None,
    rate: float | None = None,
    smoother: str = "butterworth",
    cutoff: float = DEFAULT_CUTOFF,
    order: int = DEFAULT_ORDER,
    savgol_window: int = 21,
    savgol_order: int = 3,
    trim: int | None = None,
    units=(),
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
        ``"joint_states"`` or ``"plain"``; None tells them apart by the header.
    rate
        Sample rate (Hz) of the output; None keeps the log's (mean) rate, resampling only
        uneven timestamps.
    smoother, cutoff, order, savgol_window, savgol_order
        The zero-phase filter: Butterworth of ``order`` at ``cutoff`` Hz, or Savitzky-Golay
        with an odd ``savgol_window`` (samples) and polynomial ``savgol_order``.
    trim
        Samples dropped at each end (default: ``3 ceil(rate / cutoff)``; for Savitzky-Golay
        half its window).
    units
        Position unit per joint (``"rad"``/``"m"``), as :class:`TorqueDataset` takes them.

    Returns
    -------
    TorqueDataset
        With ``metadata["log"]`` saying what was resampled, filtered and estimated.
    """
    path = Path(path)
    if layout is not None and layout not in LAYOUTS:
        raise ParameterError("layout", f"unknown {layout!r} (choose from {', '.join(LAYOUTS)})")
    if smoother not in SMOOTHERS:
        raise ParameterError("smoother", f"unknown {smoother!r} (choose from {', '.join(SMOOTHERS)})")
    validate.positive("cutoff", cutoff)
    validate.integer("order", order, minimum=1, maximum=8, strict=True)
    savgol_order = validate.integer("savgol_order", savgol_order, strict=True)
    savgol_window = validate.integer("savgol_window", savgol_window, strict=True)
    if savgol_window % 2 == 0 or savgol_window <= savgol_order or savgol_order < 2:
        raise ParameterError("savgol_window", f"must be odd and above savgol_order (>= 2), got "
                             f"{savgol_window} and {savgol_order}")
    if rate is not None:
        validate.positive("rate", rate)
    known = None if joint_names is None else tuple(str(j) for j in joint_names)
    rows, _ = _read_rows(path, max_bytes)
    (header_line, header), data = rows[0], rows[1:]
    names = [h.strip() for h in header]
    time_col, time_scale = _time_column(path, names, header_line)
    if layout is None:
        named = _joint_states_columns(names, time_col, known)
        layout = "joint_states" if named else "plain"
    columns = (_joint_states_columns(names, time_col, known) if layout == "joint_states"
               else _plain_columns(names, time_col))
    if not columns:
        raise DataFormatError(path, f"no joint columns of the {layout} layout (e.g. "
                              + ("/joint_states/<joint>/position" if layout == "joint_states" else "q_1")
                              + ")", line=header_line)
    file_joints = list(columns)
    numbered = layout == "plain" and all(j.isdigit() for j in file_joints)
    if numbered:  # q_1..q_n: the model's joints in model order
        file_joints.sort(key=int)
        if known is not None and len(file_joints) != len(known):
            raise DataFormatError(path, f"{len(file_joints)} joints (q_1..q_{len(file_joints)}) but the "
                                  f"model has {len(known)} ({', '.join(known)})", line=header_line)
        names_out = known or tuple(f"q{j}" for j in file_joints)
        columns = {name: columns[j] for name, j in zip(names_out, file_joints, strict=True)}
        joints, ignored = list(names_out), []
    elif known is None:  # every joint with a position and an effort column
        joints = [j for j in file_joints if {"q", "u"} <= set(columns[j])]
        ignored = [j for j in file_joints if j not in joints]
    else:
        missing = [j for j in known if j not in columns]
        if missing:
            raise DataFormatError(path, f"no columns for the model's joints {', '.join(missing)} (the file "
                                  f"has joints {', '.join(file_joints)})", line=header_line)
        joints, ignored = list(known), [j for j in file_joints if j not in known]
    for group in ("q", "u"):
        lacking = [j for j in joints if group not in columns[j]]
        if lacking:
            what = {"q": "position", "u": "effort"}[group]
            raise DataFormatError(path, f"no {what} column for joints {', '.join(lacking)}", line=header_line)
    measured = {g: all(g in columns[j] for j in joints) for g in ("dq", "ddq")}
    if len(data) < 4:
        raise DataFormatError(path, f"{len(data)} data rows; a log needs at least 4")
    t = _values(path, data, [time_col], len(header))[:, 0] * time_scale
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        raise DataFormatError(path, f"time {t[k]:.9g} s does not increase (previous {t[k - 1]:.9g} s)",
                              line=data[k][0], column=time_col + 1)
    signals = {}
    for g in ("q", "dq", "ddq", "u"):
        if g == "q" or g == "u" or measured[g]:
            signals[g] = _values(path, data, [columns[j][g] for j in joints], len(header))
    median = float(np.median(step))
    spread = float(np.max(np.abs(step - median)))
    uneven = spread > JITTER_RTOL * median
    # the mean interval, not the median: under jitter the sample median drifts (0.6 % at +-25 %)
    out_rate = float(rate) if rate is not None else (t.size - 1) / (t[-1] - t[0])
    info: dict = {"layout": layout, "file_rows": len(data), "time_column": names[time_col],
                  "joint_columns": {j: {g: names[c] for g, c in columns[j].items()} for j in joints},
                  "ignored_joints": ignored,
                  "interval_s": {"median": median, "min": float(step.min()), "max": float(step.max())}}
    if uneven or rate is not None:
        from scipy.interpolate import CubicSpline

        n_out = math.floor((t[-1] - t[0]) * out_rate + 1e-9) + 1
        grid = t[0] + np.arange(n_out) / out_rate
        signals = {g: CubicSpline(t, x, axis=0)(grid) for g, x in signals.items()}
        reason = "uneven timestamps" if uneven else "a requested rate"
        info["resampled"] = {"reason": reason, "method": "cubic spline", "rate_hz": out_rate,
                             "samples": n_out}
    else:
        info["resampled"] = False
    nyquist = out_rate / 2.0
    if smoother == "butterworth" and cutoff >= nyquist:
        raise ParameterError("cutoff", f"{cutoff:g} Hz is at or above the Nyquist frequency "
                             f"{nyquist:g} Hz of the {out_rate:g} Hz log")
    n_samples = signals["q"].shape[0]
    half = savgol_window // 2
    if trim is None:
        trim = 3 * math.ceil(out_rate / cutoff) if smoother == "butterworth" else half
    trim = validate.integer("trim", trim, minimum=0, strict=True)
    if n_samples - 2 * trim < 2 or (smoother == "savgol" and n_samples < savgol_window) or \
            (smoother == "butterworth" and n_samples <= 3 * (order + 1)):
        raise DataFormatError(path, f"{n_samples} samples are too few for the {smoother} filter and "
                              f"trimming {trim} samples at each end")
    f: dict[str, Any] = {"smoother": smoother, "rate": out_rate, "cutoff": cutoff, "order": order,
         "window": savgol_window, "polyorder": savgol_order}

    def smooth(x, deriv=0):
        return _filtered(x, f["smoother"], f["rate"], f["cutoff"], f["order"], f["window"],
                         f["polyorder"], deriv)

    estimated = {}
    q = smooth(signals["q"])
    how = ("central differences of the filtered" if smoother == "butterworth"
           else "Savitzky-Golay derivative of")
    if measured["dq"]:
        dq = smooth(signals["dq"])
    else:
        dq = smooth(signals["q"], 1)
        estimated["dq"] = f"{how} positions"
    if measured["ddq"]:
        ddq = smooth(signals["ddq"])
    elif measured["dq"]:
        ddq = smooth(signals["dq"], 1)
        estimated["ddq"] = f"{how} measured velocities"
    else:
        ddq = smooth(signals["q"], 2)
        estimated["ddq"] = f"{how} positions (second derivative)"
    u = smooth(signals["u"])
    if smoother == "butterworth":
        info["filter"] = {"kind": "butterworth", "order": order, "cutoff_hz": cutoff,
                          "zero_phase": "scipy.signal.filtfilt (forwards and backwards)",
                          "edge_padding_samples": min(n_samples - 1, 6 * math.ceil(out_rate / cutoff))}
    else:
        info["filter"] = {"kind": "savitzky-golay", "window_samples": savgol_window,
                          "polyorder": savgol_order}
    info["filtered"] = ["q", *(g for g in ("dq", "ddq") if measured[g]), "u"]
    info["estimated"] = estimated
    info["trimmed_samples_each_end"] = trim
    keep = slice(trim, n_samples - trim)
    return TorqueDataset(q[keep], dq[keep], ddq[keep], u[keep], rate=out_rate, joint_names=tuple(joints),
                         units=tuple(units), metadata={"source": "log", "log": info}, source=str(path))


def log_text(ds: TorqueDataset, *, layout: str = "joint_states", times=None,
             channels=("q", "dq", "u"), prefix: str = "/joint_states") -> str:
    """A data set written as a CSV log (the inverse of :func:`load_log` up to its filtering).

    ``times`` (default: ``k / rate``) gives each sample's timestamp in seconds; ``channels``
    picks the quantities written (positions and efforts are required by the reader).
    """
    if layout not in LAYOUTS:
        raise ParameterError("layout", f"unknown {layout!r} (choose from {', '.join(LAYOUTS)})")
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
    word = {v: k for k, v in _QUANTITIES.items()}
    names, blocks = ["__time" if layout == "joint_states" else "t"], [times[:, None]]
    for j, joint in enumerate(ds.joint_names):
        for g in channels:
            names.append(f"{prefix}/{joint}/{word[g]}" if layout == "joint_states" else f"{g}_{j + 1}")
            blocks.append(getattr(ds, g)[:, j:j + 1])
    buf = io.StringIO()
    buf.write(",".join(names) + "\n")
    np.savetxt(buf, np.hstack(blocks), fmt="%.16e", delimiter=",")
    return buf.getvalue()
