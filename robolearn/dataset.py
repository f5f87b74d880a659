"""Joint-torque data sets: samples of (q, dq, ddq, u) and their file formats.

Three formats are read and written:

``course``
    The course file layout: ``4 n`` whitespace-separated rows (``q``, ``dq``,
    ``ddq``, ``u``, each with one row per joint) and one column per sample.
    For the 3-DoF Spinbot that is 12 rows (``robolearn/data/README.md``).
    robolearn writes one leading comment line ``# robolearn-dataset {json}``
    with the joint names, units, rate and metadata (``numpy.loadtxt`` skips
    it). A file without that line follows the course's conventions, applied
    here once: 3 joints are the Spinbot's (units m, rad, m) recorded at
    :data:`COURSE_RATE`; other joint counts get no units and no rate.
``csv``
    One row per sample, a header naming each channel with its unit, e.g.
    ``q1 [m]``; comma separated. Columns are read by name, in any order
    (``q1, dq1, ddq1, u1`` for a joint ``q1``; ``j, dq_j, ddq_j, u_j`` for a
    joint ``j``); an optional ``# robolearn-dataset {json}`` first line
    carries the rate and metadata.
``npz``
    numpy archive with arrays ``q``, ``dq``, ``ddq``, ``u`` of shape (N, n), plus
    ``rate`` (omitted when unknown), ``joint_names``, ``units`` and ``metadata``
    (a JSON string).

Writing is byte-for-byte deterministic (fixed float formatting, no time stamps
inside the files), so the same seed produces the same bytes. Reading refuses
anything that is not a plain file of sane size, values that are not finite or
beyond :data:`MAX_ABS` (no SI-unit robot signal is that large), fewer than 2
samples, and unknown channel names, each with a :class:`DataFormatError` that
names the file and the line, column or key.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from robolearn.errors import ArgumentTypeError, DataFormatError, ParameterError
from robolearn.io import atomic_write_bytes, input_path, parse_json, to_jsonable
from robolearn.table import (
    MAX_ABS,
    MAX_FILE_BYTES,
    check_file,
    parse_cell,
    read_table,
    read_text,
    time_columns,
)

__all__ = [
    "COURSE_RATE", "COURSE_UNITS", "FORMATS", "GROUPS", "JOINT_UNITS", "MAX_ABS", "MAX_FILE_BYTES",
    "MAX_RATE", "SUFFIXES", "TRAIN_FRACTION", "TorqueDataset", "check_readable", "dataset_bytes",
    "load_dataset", "output_format", "save_dataset",
]

FORMATS = ("course", "csv", "npz")
GROUPS = ("q", "dq", "ddq", "u")
SUFFIXES = {".txt": "course", ".dat": "course", ".csv": "csv", ".npz": "npz"}
_FLOAT_FMT = "%.16e"  # round-trips float64 exactly

#: Sample rate of the course recording (Hz), stated by the course material.
COURSE_RATE = 500.0
#: Units of the Spinbot's joints, the course file's convention for 3 joints.
COURSE_UNITS = ("m", "rad", "m")
#: Highest sample rate accepted (Hz): a MuJoCo step of a microsecond; data recorded
#: faster has no robot behind it.
MAX_RATE = 1e6
#: Default fraction of samples in the training part of :meth:`TorqueDataset.split`.
TRAIN_FRACTION = 0.7
#: Units a joint position may have ("" when unknown).
JOINT_UNITS = ("", "m", "rad")

_META_TAG = "# robolearn-dataset "
_ALT_UNITS = {
    ("dq", "rad"): {"rad/s"},
    ("ddq", "rad"): {"rad/s^2", "rad/s2", "rad/s²"},
    ("u", "rad"): {"Nm", "N m", "N*m", "N.m", "N·m"},
    ("dq", "m"): {"m/s"},
    ("ddq", "m"): {"m/s^2", "m/s2", "m/s²"},
    ("u", "m"): {"N"},
    ("uc", "rad"): {"Nm", "N m", "N*m", "N.m", "N·m"},
    ("uc", "m"): {"N"},
}


@dataclass(frozen=True, eq=False)
class TorqueDataset:
    """Joint-space samples of an inverse-dynamics data set.

    Attributes
    ----------
    q, dq, ddq, u : ndarray, shape (N, n)
        Positions, velocities, accelerations and applied joint forces/torques.
    rate : float or None
        Sample rate in Hz, when known.
    joint_names : tuple of str
        One name per joint (defaults to ``q1 .. qn``).
    units : tuple of str
        Unit of each joint's position (``"m"`` for slides, ``"rad"`` for hinges,
        ``""`` when unknown).
    metadata : mapping
        JSON-able facts about how the data were made, kept through every file
        format. The simulator sets ``source`` (``"simulation"``), ``model``,
        ``contact`` (``"disabled"`` or ``"enabled"``), ``constraints``
        (``"dropped"`` or ``"kept"``), ``constraint_samples`` (how many samples
        had an active contact, joint-limit or equality constraint),
        ``dropped_samples``, ``constraint_contaminated`` (bool), ``viscous_added``
        and ``coulomb_added`` (per joint, on top of the file's damping and
        frictionloss), ``integrator``, ``seed``. A course file without a header
        gets ``{"conventions": "course"}``.
    source : str
        Where the data came from (the file path after :func:`load_dataset`);
        error messages name it.
    constraint_force : ndarray, shape (N, n), or None
        Generalised force of the joint-limit, equality and contact constraints
        in each sample (zero where none acts), recorded only when constrained
        samples are kept (:func:`robolearn.simulate.simulate` with
        ``constraints="keep"``): ``u + constraint_force`` is then what the
        rigid-body model explains. Stored in csv (``uc1``/``uc_j`` columns) and
        npz (``constraint_force``); the course layout has no place for it.
    """

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    u: np.ndarray
    rate: float | None = None
    joint_names: tuple[str, ...] = field(default=())
    units: tuple[str, ...] = field(default=())
    metadata: Mapping[str, object] = field(default_factory=dict)
    source: str = "<dataset>"
    constraint_force: np.ndarray | None = None

    def __post_init__(self) -> None:
        src = self.source
        arrays = {}
        for name in GROUPS:
            raw = np.asarray(getattr(self, name))
            if raw.dtype.kind not in "fiub":
                raise DataFormatError(src, f"{name} must be real numbers, got dtype {raw.dtype}")
            arr = np.asarray(raw, dtype=float)
            if arr.ndim == 1:
                arr = arr[:, None]
            if arr.ndim != 2:
                raise DataFormatError(src, f"{name} must be 2-D (N, n), got {arr.shape}")
            arrays[name] = arr
        shapes = {name: a.shape for name, a in arrays.items()}
        if len(set(shapes.values())) != 1:
            raise DataFormatError(src, f"q, dq, ddq and u differ in shape: {shapes}")
        if self.constraint_force is not None:
            fc = np.array(self.constraint_force, dtype=float)
            if fc.ndim == 1:
                fc = fc[:, None]
            if fc.shape != arrays["q"].shape:
                raise DataFormatError(
                    src, f"constraint_force has shape {fc.shape}, q has {arrays['q'].shape}"
                )
            fc.setflags(write=False)
            object.__setattr__(self, "constraint_force", fc)
        for name, arr in arrays.items():
            if arr is getattr(self, name):
                arr = arr.copy()  # never freeze the caller's array
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        n = arrays["q"].shape[1]
        names = tuple(str(s) for s in self.joint_names) or tuple(f"q{i + 1}" for i in range(n))
        units = tuple(str(s) for s in self.units) or ("",) * n
        if len(names) != n or len(units) != n:
            raise DataFormatError(src, f"{n} joints but {len(names)} names/{len(units)} units")
        if len(set(names)) != n:
            raise DataFormatError(src, f"joint names repeat: {list(names)}")
        bad = [u for u in units if u not in JOINT_UNITS]
        if bad:
            raise DataFormatError(src, f"unknown joint units {bad} (use m, rad or '')")
        if self.rate is not None:
            rate = float(self.rate)
            if not math.isfinite(rate) or rate <= 0 or rate > MAX_RATE:
                raise DataFormatError(src, f"rate must be a positive finite number of Hz, at most "
                                      f"{MAX_RATE:g}, got {rate}")
            object.__setattr__(self, "rate", rate)
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "units", units)
        object.__setattr__(self, "metadata", dict(self.metadata))  # a copy: JSON-able as it is

    @property
    def n_samples(self) -> int:
        return self.q.shape[0]

    @property
    def n_joints(self) -> int:
        return self.q.shape[1]

    @property
    def X(self) -> np.ndarray:
        """Inputs of an inverse-dynamics regression: ``[q, dq, ddq]``, shape (N, 3n)."""
        return np.hstack([self.q, self.dq, self.ddq])

    def rows(self) -> np.ndarray:
        """The course layout: array (4n, N) with rows q, dq, ddq, u."""
        return np.vstack([self.q.T, self.dq.T, self.ddq.T, self.u.T])

    def replace(self, **changes) -> TorqueDataset:
        """A copy with some fields changed (``rate=``, ``units=``, ``metadata=`` ...)."""
        fields: dict[str, Any] = {"q": self.q, "dq": self.dq, "ddq": self.ddq, "u": self.u, "rate": self.rate,
                  "joint_names": self.joint_names, "units": self.units,
                  "metadata": dict(self.metadata), "source": self.source,
                  "constraint_force": self.constraint_force}
        unknown = sorted(set(changes) - set(fields))
        if unknown:
            raise ArgumentTypeError(unknown[0], f"is not a TorqueDataset field (unknown: {unknown})")
        fields.update(changes)
        return TorqueDataset(**fields)

    def subset(self, index: slice | np.ndarray) -> TorqueDataset:
        """Samples selected by a slice, mask or index array."""
        self._check_index(index)
        fc = None if self.constraint_force is None else self.constraint_force[index]
        return self.replace(q=self.q[index], dq=self.dq[index], ddq=self.ddq[index],
                            u=self.u[index], constraint_force=fc)

    def _check_index(self, index) -> None:
        """:class:`ParameterError` naming ``index`` unless it is a slice, a mask of
        :attr:`n_samples` booleans or a 1-D array of sample indices in range."""
        if isinstance(index, slice):
            return
        n = self.n_samples
        if index is None or isinstance(index, (str, bytes, bool, np.bool_)):
            raise ArgumentTypeError("index", f"must be a slice, a mask or an index array, "
                                    f"got {type(index).__name__}")
        try:
            idx = np.asarray(index)
        except (TypeError, ValueError):
            raise ArgumentTypeError("index", "must be a slice, a mask or an index array, got "
                                    f"{type(index).__name__}") from None
        if idx.ndim != 1:
            raise ParameterError("index", f"must be one-dimensional, got shape {idx.shape}")
        if idx.dtype == bool:
            if idx.shape != (n,):
                raise ParameterError("index", f"a mask needs {n} values, got {idx.size}")
        elif not np.issubdtype(idx.dtype, np.integer):
            raise ParameterError("index", f"must hold integers or booleans, got {idx.dtype}")
        elif idx.size and not (-n <= idx.min() and idx.max() < n):
            raise ParameterError("index", f"sample indices must lie in [-{n}, {n}), got "
                                 f"{idx.min()} .. {idx.max()}")

    def split(self, fraction: float = TRAIN_FRACTION) -> tuple[TorqueDataset, TorqueDataset]:
        """The first ``fraction`` of the samples and the rest: ``(train, test)``.

        The split is in time (no shuffling), as the course does with its 70/30
        split; the training part has ``floor(fraction * N)`` samples.

        Raises
        ------
        ParameterError
            If ``fraction`` is not in (0, 1) or a part would have fewer than 2 samples.
        """
        try:
            fraction = float(fraction)
        except (TypeError, ValueError):
            raise ParameterError("fraction", f"must be a number in (0, 1), got {fraction!r}") from None
        if not 0 < fraction < 1:
            raise ParameterError("fraction", f"must be in (0, 1), got {fraction}")
        n = self.n_samples
        cut = math.floor(fraction * n + 1e-9)
        if cut < 2 or n - cut < 2:
            raise ParameterError(
                "fraction", f"{fraction} of {n} samples ({self.source}) leaves {cut} for training "
                f"and {n - cut} for testing; each part needs at least 2"
            )
        return self.subset(slice(0, cut)), self.subset(slice(cut, None))

    def channel_names(self) -> list[str]:
        """Column names with units, e.g. ``['q1 [m]', ..., 'u3 [N]']``."""
        out = []
        groups = GROUPS + (("uc",) if self.constraint_force is not None else ())
        for group in groups:
            for name, unit in zip(self.joint_names, self.units, strict=True):
                out.append(f"{_channel(group, name)} [{_unit(group, unit)}]")
        return out


def _q_index(joint: str) -> str | None:
    """``"3"`` for a joint named ``q3``, else None."""
    m = re.fullmatch(r"q([0-9]{1,9})", joint)  # ASCII digits, bounded: int() never overflows
    return m.group(1) if m else None


def _channel(group: str, joint: str) -> str:
    """Column name of ``group`` for ``joint``: q1/dq1/ddq1/u1, or j/dq_j/ddq_j/u_j."""
    if group == "q":
        return joint
    k = _q_index(joint)
    return f"{group}{k}" if k is not None else f"{group}_{joint}"


def _unit(group: str, unit: str) -> str:
    if not unit:
        return {"q": "-", "dq": "1/s", "ddq": "1/s^2", "u": "-", "uc": "-"}[group]
    force = {"m": "N", "rad": "Nm"}[unit]
    return {"q": unit, "dq": f"{unit}/s", "ddq": f"{unit}/s^2", "u": force, "uc": force}[group]


def _resolve_format(path: Path, fmt: str | None) -> str:
    if fmt is not None:
        if fmt not in FORMATS:
            raise DataFormatError(path, f"unknown format {fmt!r} (choose from {', '.join(FORMATS)})")
        return fmt
    try:
        return SUFFIXES[path.suffix.lower()]
    except KeyError:
        raise DataFormatError(
            path, f"cannot tell the format from suffix {path.suffix!r}; use "
            f"{', '.join(sorted(SUFFIXES))} or pass a format ({', '.join(FORMATS)})"
        ) from None


def output_format(path: str | Path, fmt: str | None = None) -> str:
    """The format a data set written to ``path`` gets; an unknown suffix is an error.

    Used before anything is computed, so that ``--out d.json`` is refused at once
    instead of writing a file that no reader accepts.
    """
    path = Path(path)
    if str(path) in ("", "."):
        raise DataFormatError(path, "not a file name")
    suffix_fmt = SUFFIXES.get(path.suffix.lower())
    if fmt is not None and suffix_fmt is not None and fmt != suffix_fmt:
        raise DataFormatError(path, f"format {fmt!r} does not match the suffix {path.suffix!r} "
                              f"({suffix_fmt}); readers go by the suffix")
    return _resolve_format(path, fmt)


# --- reading ----------------------------------------------------------------------------------


def _meta_from_comment(path: Path, line: str, lineno: int) -> dict:
    try:  # bounded: depth 64, integers of at most 40 digits (a 5000-digit one was internal)
        meta = parse_json(line[len(_META_TAG):], path)
    except DataFormatError as exc:
        why = str(exc).split(": ", 1)[-1].removeprefix("invalid JSON: ")
        raise DataFormatError(path, f"bad robolearn-dataset header ({why})", line=lineno) from None
    if not isinstance(meta, dict):
        raise DataFormatError(path, "bad robolearn-dataset header (not a JSON object)", line=lineno)
    known = {"joint_names", "units", "rate", "metadata"}
    if set(meta) - known:
        raise DataFormatError(path, f"unknown header keys {sorted(set(meta) - known)}", line=lineno)
    return meta


def _check_values(path: Path, values: np.ndarray, where) -> None:
    """Refuse non-finite and absurd values; ``where(i, j)`` describes position (i, j)."""
    bad = ~np.isfinite(values) | (np.abs(np.nan_to_num(values, nan=0.0)) > MAX_ABS)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        value = values[i, j]
        why = "non-finite value" if not np.isfinite(value) else f"absurd magnitude (beyond {MAX_ABS:g})"
        loc, kwargs = where(int(i), int(j))
        raise DataFormatError(path, f"{why}{loc}: {float(value)}", **kwargs)


def _course_channel(n: int, row: int) -> str:
    return f"{GROUPS[row // n]}{row % n + 1}"


def _load_course(path: Path, n_joints: int | None) -> TorqueDataset:
    text = read_text(path, "course")
    rows: list[list[float]] = []
    first_len = None
    meta = None
    for lineno, line in enumerate(text.splitlines(), start=1):
        tokens = line.split()
        if not tokens:
            continue
        if tokens[0].startswith("#"):
            if line.startswith(_META_TAG) and meta is None and not rows:
                meta = _meta_from_comment(path, line, lineno)
            continue
        values = [parse_cell(path, t, lineno, c) for c, t in enumerate(tokens, start=1)]
        if first_len is None:
            first_len = len(values)
        elif len(values) != first_len:
            raise DataFormatError(
                path, f"ragged rows: {len(values)} samples, the first row has {first_len}",
                line=lineno,
            )
        rows.append(values)
    if not rows:
        raise DataFormatError(path, "empty file: no data rows")
    arr = np.asarray(rows)
    n_rows = arr.shape[0]
    if n_joints is not None and n_rows != 4 * n_joints:
        raise DataFormatError(
            path, f"expected {4 * n_joints} channels (q, dq, ddq, u for {n_joints} joints), "
            f"found {n_rows} rows"
        )
    if n_rows % 4:
        raise DataFormatError(path, f"{n_rows} rows is not 4 x joints (q, dq, ddq, u)")
    n = n_rows // 4
    if meta is None:  # the course's own conventions, applied here once
        kwargs: dict[str, Any] = {"metadata": {"conventions": "course"}}
        if n == len(COURSE_UNITS):
            kwargs.update(units=COURSE_UNITS, rate=COURSE_RATE)
    else:
        kwargs = _meta_kwargs(path, meta, n)
    return _make(path, *(arr[k * n:(k + 1) * n].T for k in range(4)), **kwargs)


def _meta_kwargs(path: Path, meta: dict, n: int) -> dict:
    kwargs: dict = {}
    for key in ("joint_names", "units"):
        if key in meta:
            value = meta[key]
            if not isinstance(value, list) or not all(isinstance(s, str) for s in value) \
                    or len(value) != n:
                raise DataFormatError(path, f"header {key}: need {n} strings, got {value!r}")
            kwargs[key] = tuple(value)
    if meta.get("rate") is not None:
        rate = meta["rate"]
        if isinstance(rate, bool) or not isinstance(rate, int | float):
            raise DataFormatError(path, f"header rate: not a number: {rate!r}")
        kwargs["rate"] = float(rate)
    if "metadata" in meta:
        if not isinstance(meta["metadata"], dict):
            raise DataFormatError(path, "header metadata: not a JSON object")
        kwargs["metadata"] = meta["metadata"]
    return kwargs


def _make(path: Path, q, dq, ddq, u, **kwargs) -> TorqueDataset:
    """The data set, with the dataset-level checks reported against ``path``."""
    if len(q) < 2:
        raise DataFormatError(path, f"need at least 2 samples, found {len(q)}")
    return TorqueDataset(q, dq, ddq, u, source=str(path), **kwargs)


_HEADER = re.compile(r"^\s*(\S(?:.*?\S)??)\s*(?:\[([^\[\]]*)\])?\s*$", re.DOTALL)
#: Header cells a spreadsheet would run as a formula; the writer prefixes ``'`` (which
#: spreadsheets hide) and the reader drops it again.
_FORMULA_LEAD = ("=", "+", "-", "@", "\t", "\r")


def _neutralised(cell: str) -> str:
    return "'" + cell if cell.startswith(_FORMULA_LEAD) else cell


def _unneutralised(cell: str) -> str:
    return cell[1:] if cell.startswith("'") and cell[1:].startswith(_FORMULA_LEAD) else cell
_DERIVED = re.compile(r"^(ddq|dq|uc|u)(?:([0-9]{1,9})|_(.+))$", re.DOTALL)


def _csv_layout(path: Path, header: list[str], line: int):
    """Joint names, units and, per group, the column of each joint, from the header."""
    cells = []
    for c, cell in enumerate(header, start=1):
        match = _HEADER.match(_unneutralised(cell.strip(" ")))
        if match is None:
            raise DataFormatError(path, f"bad header cell {cell!r}", line=line, column=c)
        cells.append((match.group(1), (match.group(2) or "").strip()))
    names = [name for name, _ in cells]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise DataFormatError(path, f"repeated column names {dup}", line=line)
    joints, derived = [], []
    for c, (name, unit) in enumerate(cells):
        m = _DERIVED.match(name)
        if m is None:
            joints.append((name, unit, c))
        else:
            derived.append((m.group(1), m.group(2), m.group(3), unit, c))
    if all(_q_index(j) is not None for j, _, _ in joints):
        joints.sort(key=lambda item: int(_q_index(item[0]) or 0))  # q1..qn in their numeric order
    joint_names = [j for j, _, _ in joints]
    columns: dict[str, list[int | None]] = {"q": [c for _, _, c in joints]}
    units = []
    for _name, unit, c in joints:
        unit = "" if unit == "-" else unit
        if unit not in JOINT_UNITS:
            raise DataFormatError(path, f"column {header[c].strip()!r}: unknown position unit {unit!r} "
                                  "(m, rad or -)", line=line, column=c + 1)
        units.append(unit)
    for group in (*GROUPS[1:], "uc"):
        columns[group] = [None] * len(joints)
    for group, index, joint, unit, c in derived:
        if joint is not None:
            where = joint_names.index(joint) if joint in joint_names else None
        elif f"q{index}" in joint_names:
            where = joint_names.index(f"q{index}")
        elif group in ("u", "uc") and 1 <= int(index) <= len(joints) and joint_names and \
                not any(_q_index(j) for j in joint_names):
            where = int(index) - 1  # u1..un of named joints: the joints in column order
        else:
            where = None
        if where is None:
            raise DataFormatError(
                path, f"column {header[c].strip()!r} names no joint of this file (joints: "
                f"{', '.join(joint_names) or 'none'})", line=line, column=c + 1)
        expected = _unit(group, units[where])
        if unit and unit != "-" and unit != expected and unit not in _ALT_UNITS.get(
                (group, units[where]), ()):
            raise DataFormatError(
                path, f"column {header[c].strip()!r}: unit {unit!r} does not fit joint "
                f"{joint_names[where]!r} in {units[where] or '-'} (expected {expected})",
                line=line, column=c + 1)
        first = columns[group][where]
        if first is not None:  # u1 and u_q1: one quantity twice is ambiguous
            raise DataFormatError(
                path, f"columns {header[first].strip()!r} (column {first + 1}) and {header[c].strip()!r} "
                f"(column {c + 1}) are both {group} of joint {joint_names[where]!r}; keep one",
                line=line, column=c + 1)
        columns[group][where] = c
    if not joints:
        raise DataFormatError(path, "the header names no joint position column", line=line)
    for group in GROUPS[1:]:
        missing = [joint_names[k] for k, c in enumerate(columns[group]) if c is None]
        if missing:
            raise DataFormatError(
                path, f"no {group} column for joints {', '.join(missing)}: each joint needs q, dq, "
                f"ddq and u columns (e.g. q1, dq1, ddq1, u1)", line=line)
    present = [c is not None for c in columns["uc"]]
    if any(present) and not all(present):
        missing = [joint_names[k] for k, ok in enumerate(present) if not ok]
        raise DataFormatError(path, f"no uc (constraint force) column for joints {', '.join(missing)}",
                              line=line)
    if not any(present):
        del columns["uc"]
    return joint_names, units, columns


def _load_csv(path: Path, n_joints: int | None, max_bytes: int = MAX_FILE_BYTES) -> TorqueDataset:
    table = read_table(path, fmt="csv", max_bytes=max_bytes)
    meta = next((_meta_from_comment(path, text, i) for i, text in table.comments
                 if text.startswith(_META_TAG)), None)
    header_line, header = table.header_line, list(table.header)
    try:
        joint_names, units, columns = _csv_layout(path, header, header_line)
    except DataFormatError as exc:
        time = time_columns(table.names)
        if not time:
            raise
        # a robot log read as a data set: name the fix, not the first column it trips on
        raise DataFormatError(path, f"{str(exc).split(': ', 1)[-1]}; the header has a time column "
                              f"{table.names[time[0]]!r}, so this looks like a robot log: read it "
                              "with --format log (fmt='log')", line=header_line) from None
    n = len(joint_names)
    if n_joints is not None and n != n_joints:
        raise DataFormatError(path, f"expected {n_joints} joints ({4 * n_joints} channels), found {n}")
    if not table.rows:
        raise DataFormatError(path, "no data rows after the header")
    values = table.numbers()
    kwargs = _meta_kwargs(path, meta, n) if meta is not None else {}
    if "joint_names" in kwargs and list(kwargs["joint_names"]) != joint_names:
        raise DataFormatError(path, f"header joint_names {list(kwargs['joint_names'])} differ from the "
                              f"columns' {joint_names}", line=1)
    kwargs.update(joint_names=tuple(joint_names), units=tuple(units))
    groups = [values[:, columns[g]] for g in GROUPS]
    if "uc" in columns:
        kwargs["constraint_force"] = values[:, columns["uc"]]
    return _make(path, *groups, **kwargs)


_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")


def _npz_member(path: Path, archive, key: str) -> np.ndarray:
    try:
        return archive[key]
    except ValueError as exc:
        if "allow_pickle" in str(exc) or "object" in str(exc).lower():
            raise DataFormatError(path, f"array {key!r} holds Python objects (pickled); only "
                                  "numeric and string arrays are read") from None
        raise DataFormatError(path, f"array {key!r} is unreadable ({exc})") from None
    except Exception as exc:  # a damaged member: zlib, zipfile, format errors of every kind
        raise DataFormatError(path, f"array {key!r} is unreadable ({type(exc).__name__}: {exc})") from None


def _load_npz(path: Path, n_joints: int | None, max_bytes: int) -> TorqueDataset:
    with path.open("rb") as fh:
        magic = fh.read(6)
    if magic.startswith(b"\x93NUMPY"):
        raise DataFormatError(path, "a single .npy array, not an .npz archive of q, dq, ddq, u")
    if magic[:4] not in _ZIP_MAGIC:
        raise DataFormatError(path, "not a readable npz archive (not a zip file)")
    try:
        with zipfile.ZipFile(path) as zf:
            unpacked = sum(info.file_size for info in zf.infolist())
    except (OSError, zipfile.BadZipFile, NotImplementedError, ValueError, EOFError) as exc:
        raise DataFormatError(path, f"not a readable npz archive ({exc})") from None
    if unpacked > 4 * max_bytes:
        raise DataFormatError(path, f"unpacks to {unpacked} bytes, beyond the limit of a data file")
    try:
        archive = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, NotImplementedError) as exc:
        raise DataFormatError(path, f"not a readable npz archive ({exc})") from None
    with archive:
        files = set(archive.files)
        missing = [g for g in GROUPS if g not in files]
        if missing:
            raise DataFormatError(path, f"missing arrays {missing} (need {list(GROUPS)})")
        optional = {"rate", "joint_names", "units", "metadata", "constraint_force"}
        unknown = sorted(files - set(GROUPS) - optional)
        if unknown:
            raise DataFormatError(path, f"unknown arrays {unknown}")
        raw = {g: _npz_member(path, archive, g) for g in GROUPS}
        extra = {k: _npz_member(path, archive, k) for k in sorted(optional) if k in files}
    arrays = []
    for g in GROUPS:
        a = raw[g]
        if a.dtype.kind not in "fiu":
            raise DataFormatError(path, f"array {g!r} has dtype {a.dtype}; need real numbers")
        arrays.append(np.asarray(a, dtype=float))
    shapes = [a.shape for a in arrays]
    if len(set(shapes)) != 1 or arrays[0].ndim != 2:
        raise DataFormatError(path, f"arrays q, dq, ddq, u must share one (N, n) shape, got {shapes}")
    n = arrays[0].shape[1]
    if n_joints is not None and n != n_joints:
        raise DataFormatError(
            path, f"expected {n_joints} joints ({4 * n_joints} channels), found {n} ({4 * n} channels)"
        )
    if n == 0:
        raise DataFormatError(path, "arrays have no joints (shape (N, 0))")
    for g, a in zip(GROUPS, arrays, strict=True):
        _check_values(path, a, lambda i, j, g=g: (f" in {g}[{i}, {j}]", {}))
    kwargs: dict = {}
    if "constraint_force" in extra:
        fc = extra["constraint_force"]
        if fc.dtype.kind not in "fiu" or fc.shape != arrays[0].shape:
            raise DataFormatError(path, f"array 'constraint_force' must be real numbers of shape "
                                  f"{arrays[0].shape}, got {fc.dtype} {fc.shape}")
        fc = np.asarray(fc, dtype=float)
        _check_values(path, fc, lambda i, j: (f" in constraint_force[{i}, {j}]", {}))
        kwargs["constraint_force"] = fc
    if "rate" in extra:
        r = extra["rate"]
        if r.shape != () or r.dtype.kind not in "fiu":
            raise DataFormatError(path, f"array 'rate' must be one real number, got {r.dtype} {r.shape}")
        rate = float(r)
        if not math.isfinite(rate) or rate <= 0:
            raise DataFormatError(path, f"array 'rate' must be a positive finite number of Hz, got {rate} "
                                  "(leave it out when the rate is unknown)")
        kwargs["rate"] = rate
    for key in ("joint_names", "units"):
        if key in extra:
            a = extra[key]
            if a.dtype.kind != "U" or a.shape != (n,):
                raise DataFormatError(path, f"array {key!r} must hold {n} strings, got {a.dtype} {a.shape}")
            kwargs[key] = tuple(str(s) for s in a)
    if "metadata" in extra:
        a = extra["metadata"]
        try:
            meta = parse_json(str(a[()]), path) if a.dtype.kind == "U" and a.shape == () else None
        except DataFormatError:
            meta = None
        if not isinstance(meta, dict):
            raise DataFormatError(path, "array 'metadata' must be one JSON object string")
        kwargs["metadata"] = meta
    return _make(path, *arrays, **kwargs)


def load_dataset(
    path: str | Path,
    fmt: str | None = None,
    *,
    n_joints: int | None = None,
    max_bytes: int = MAX_FILE_BYTES,
) -> TorqueDataset:
    """Read a torque data set in any of the :data:`FORMATS`.

    Parameters
    ----------
    path
        File to read. The format follows the suffix (``.txt``/``.dat`` course,
        ``.csv``, ``.npz``) unless ``fmt`` overrides it.
    fmt
        ``"course"``, ``"csv"`` or ``"npz"``.
    n_joints
        Expected number of joints (3 for the Spinbot); a file with a different
        channel count is an error.
    max_bytes
        Largest file accepted (default :data:`MAX_FILE_BYTES`).

    Returns
    -------
    TorqueDataset
        With ``source`` the path. A course file without a robolearn header
        gets the course's conventions (see the module docstring).

    Raises
    ------
    DataFormatError
        Naming the file and, where it applies, the line and column (or the npz
        key) of the first problem: not a regular file, too large, empty,
        ragged rows, non-numeric, non-finite or absurd values, unknown CSV
        column names, fewer than 2 samples, a channel count that is not
        ``4 n`` (or not ``4 n_joints``), object or complex arrays, a bad rate.
    FileNotFoundError
        When ``path`` does not exist.
    """
    path = input_path(path, "path", must_exist=False)  # a wrong type is also a TypeError
    fmt = _resolve_format(path, fmt)
    if n_joints is not None and n_joints < 1:
        raise DataFormatError(path, f"n_joints must be >= 1, got {n_joints}")
    check_file(path, max_bytes)
    if fmt == "npz":
        return _load_npz(path, n_joints, max_bytes)
    if fmt == "csv":
        return _load_csv(path, n_joints, max_bytes)
    return _load_course(path, n_joints)


# --- writing ----------------------------------------------------------------------------------


def _header_line(ds: TorqueDataset, *, names: bool) -> str:
    meta: dict = {}
    if names:
        meta.update(joint_names=list(ds.joint_names), units=list(ds.units))
    meta["rate"] = ds.rate
    meta["metadata"] = to_jsonable(dict(ds.metadata))
    return _META_TAG + json.dumps(meta, sort_keys=True) + "\n"


def _csv_header(ds: TorqueDataset) -> str:
    """The CSV header row: quoted by the csv module (a joint named ``el,bow`` stays one
    column), formula-leading cells neutralised; refused unless :func:`load_dataset` reads
    back the same joint names (a name ending in ``[...]`` would read as a unit)."""
    import unicodedata

    bad = [n for n in ds.joint_names if any(unicodedata.category(ch) in ("Cc", "Cs") for ch in n)]
    if bad:
        raise DataFormatError(ds.source, f"joint names {bad} hold control characters, which a CSV "
                              "header cannot carry; write .npz")
    names = ds.channel_names()
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_neutralised(c) for c in names])
    text = buf.getvalue()
    try:
        (cells,) = list(csv.reader(io.StringIO(text, newline="")))
        joint_names, _, _ = _csv_layout(Path(ds.source), cells, 1)
    except (DataFormatError, ValueError):
        joint_names = None
    if joint_names != list(ds.joint_names) or cells[0].lstrip().startswith("#"):
        raise DataFormatError(ds.source, f"joint names {list(ds.joint_names)} cannot be CSV column "
                              "names that read back the same (surrounding spaces, a trailing "
                              "[...], a name like dq1 or u_x); write .npz")
    return text


def check_readable(ds: TorqueDataset, path: str | Path) -> None:
    """Refuse to write what :func:`load_dataset` would refuse: non-finite or absurd values.

    Raises :class:`DataFormatError` naming ``path`` and the first bad channel and sample.
    """
    names = ds.channel_names()
    rows = ds.rows() if ds.constraint_force is None else np.vstack([ds.rows(), ds.constraint_force.T])
    try:
        _check_values(Path(path), rows, lambda i, j: (f" in {names[i]}, sample {j + 1}", {}))
    except DataFormatError as exc:
        raise DataFormatError(path, f"not written: {str(exc).split(': ', 1)[1]}; the data readers "
                              f"refuse it (values are bounded by {MAX_ABS:g})") from None


def dataset_bytes(ds: TorqueDataset, fmt: str) -> bytes:
    """Serialise ``ds`` into the bytes of a ``fmt`` file (deterministic)."""
    if fmt == "course":
        if ds.constraint_force is not None:
            raise DataFormatError(ds.source, "the course layout has no constraint-force channel; "
                                  "write .npz or .csv")
        buf = io.StringIO()
        buf.write(_header_line(ds, names=True))
        np.savetxt(buf, ds.rows(), fmt=_FLOAT_FMT, delimiter=" ")
        return buf.getvalue().encode()
    if fmt == "csv":
        buf = io.StringIO()
        buf.write(_header_line(ds, names=False))
        buf.write(_csv_header(ds))
        rows = ds.rows() if ds.constraint_force is None else np.vstack([ds.rows(), ds.constraint_force.T])
        np.savetxt(buf, rows.T, fmt=_FLOAT_FMT, delimiter=",")
        return buf.getvalue().encode()
    if fmt == "npz":
        raw = io.BytesIO()
        arrays: dict[str, np.ndarray] = {g: np.ascontiguousarray(getattr(ds, g)) for g in GROUPS}
        if ds.constraint_force is not None:
            arrays["constraint_force"] = np.ascontiguousarray(ds.constraint_force)
        if ds.rate is not None:
            arrays["rate"] = np.asarray(ds.rate, np.float64)
        arrays["joint_names"] = np.array(ds.joint_names, dtype=str)
        arrays["units"] = np.array(ds.units, dtype=str)
        arrays["metadata"] = np.array(json.dumps(to_jsonable(dict(ds.metadata)), sort_keys=True))
        # Fixed member time stamps, so that equal data give equal bytes.
        with zipfile.ZipFile(raw, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for name, arr in arrays.items():
                member = io.BytesIO()
                np.lib.format.write_array(member, np.asanyarray(arr), allow_pickle=False)
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                zf.writestr(info, member.getvalue())
        return raw.getvalue()
    raise DataFormatError(ds.source, f"unknown format {fmt!r} (choose from {', '.join(FORMATS)})")


def save_dataset(ds: TorqueDataset, path: str | Path, fmt: str | None = None) -> Path:
    """Write ``ds`` to ``path`` (atomically) in ``fmt`` or the suffix's format."""
    if not isinstance(ds, TorqueDataset):
        raise ArgumentTypeError("ds", f"must be a TorqueDataset, got {type(ds).__name__}")
    path = input_path(path, "path", must_exist=False)
    fmt = output_format(path, fmt)
    check_readable(ds, path)
    atomic_write_bytes(path, dataset_bytes(ds, fmt))
    return path
