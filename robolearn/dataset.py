"""Joint-torque data sets: samples of (q, dq, ddq, u) and their file formats.

Three formats are read and written:

``course``
    The course file layout: ``4 n`` whitespace-separated rows (``q``, ``dq``,
    ``ddq``, ``u``, each with one row per joint) and one column per sample.
    For the 3-DoF Spinbot that is 12 rows (``robolearn/data/README.md``).
``csv``
    One row per sample, a header naming each channel with its unit, e.g.
    ``q1 [m]``; comma separated.
``npz``
    numpy archive with arrays ``q``, ``dq``, ``ddq``, ``u`` of shape (N, n), plus
    ``rate`` and ``joint_names``.

Writing is byte-for-byte deterministic (fixed float formatting, no time stamps
inside the files), so the same seed produces the same bytes.
"""

from __future__ import annotations

import csv
import io
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robolearn.errors import DataFormatError
from robolearn.io import atomic_write_bytes

FORMATS = ("course", "csv", "npz")
GROUPS = ("q", "dq", "ddq", "u")
_SUFFIX_FORMAT = {".txt": "course", ".dat": "course", ".csv": "csv", ".npz": "npz"}
_FLOAT_FMT = "%.16e"  # round-trips float64 exactly


@dataclass(frozen=True)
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
        Unit of each joint's position (``"m"`` for slides, ``"rad"`` for hinges).
    """

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    u: np.ndarray
    rate: float | None = None
    joint_names: tuple[str, ...] = field(default=())
    units: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        arrays = {}
        for name in GROUPS:
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.ndim == 1:
                arr = arr[:, None]
            if arr.ndim != 2:
                raise DataFormatError("<dataset>", f"{name} must be 2-D (N, n), got {arr.shape}")
            arrays[name] = arr
        shapes = {name: a.shape for name, a in arrays.items()}
        if len(set(shapes.values())) != 1:
            raise DataFormatError("<dataset>", f"q, dq, ddq and u differ in shape: {shapes}")
        for name, arr in arrays.items():
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        n = arrays["q"].shape[1]
        names = tuple(self.joint_names) or tuple(f"q{i + 1}" for i in range(n))
        units = tuple(self.units) or ("",) * n
        if len(names) != n or len(units) != n:
            raise DataFormatError("<dataset>", f"{n} joints but {len(names)} names/{len(units)} units")
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "units", units)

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

    def subset(self, index) -> TorqueDataset:
        """Samples selected by a slice, mask or index array."""
        return TorqueDataset(
            self.q[index], self.dq[index], self.ddq[index], self.u[index],
            self.rate, self.joint_names, self.units,
        )

    def channel_names(self) -> list[str]:
        """Column names with units, e.g. ``['q1 [m]', ..., 'u3 [N]']``."""
        out = []
        for group in GROUPS:
            for j, (name, unit) in enumerate(zip(self.joint_names, self.units, strict=True)):
                out.append(f"{_channel(group, name, j)} [{_unit(group, unit)}]")
        return out


def _channel(group: str, joint: str, j: int) -> str:
    if group == "q":
        return joint
    if group == "u":
        return f"u{j + 1}"
    return f"{group}{joint[1:]}" if joint.startswith("q") else f"{group}_{joint}"


def _unit(group: str, unit: str) -> str:
    if not unit:
        return {"q": "-", "dq": "1/s", "ddq": "1/s^2", "u": "-"}[group]
    force = {"m": "N", "rad": "Nm"}.get(unit, "-")
    return {"q": unit, "dq": f"{unit}/s", "ddq": f"{unit}/s^2", "u": force}[group]


def _resolve_format(path: Path, fmt: str | None) -> str:
    if fmt is not None:
        if fmt not in FORMATS:
            raise DataFormatError(path, f"unknown format {fmt!r} (choose from {', '.join(FORMATS)})")
        return fmt
    try:
        return _SUFFIX_FORMAT[path.suffix.lower()]
    except KeyError:
        raise DataFormatError(
            path, f"cannot tell the format from suffix {path.suffix!r}; pass a format "
            f"({', '.join(FORMATS)})"
        ) from None


def _from_rows(path: Path, rows: np.ndarray, n_joints: int | None, **meta) -> TorqueDataset:
    n_rows = rows.shape[0]
    if n_joints is not None and n_rows != 4 * n_joints:
        raise DataFormatError(
            path, f"expected {4 * n_joints} channels (q, dq, ddq, u for {n_joints} joints), "
            f"found {n_rows}"
        )
    if n_rows % 4 or n_rows == 0:
        raise DataFormatError(path, f"{n_rows} channels is not 4 x joints (q, dq, ddq, u)")
    n = n_rows // 4
    return TorqueDataset(*(rows[k * n:(k + 1) * n].T for k in range(4)), **meta)


def _parse_float(path: Path, token: str, line: int, column: int) -> float:
    try:
        return float(token)
    except ValueError:
        raise DataFormatError(path, f"not a number: {token!r}", line=line, column=column) from None


def _load_course(path: Path, n_joints: int | None) -> TorqueDataset:
    text = path.read_text()
    rows: list[list[float]] = []
    first_len = None
    for lineno, line in enumerate(text.splitlines(), start=1):
        tokens = line.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        values = [_parse_float(path, t, lineno, c) for c, t in enumerate(tokens, start=1)]
        if first_len is None:
            first_len = len(values)
        elif len(values) != first_len:
            raise DataFormatError(
                path, f"ragged rows: {len(values)} samples, the first row has {first_len}",
                line=lineno,
            )
        rows.append(values)
        arr = np.asarray(values)
        if not np.all(np.isfinite(arr)):
            col = int(np.argmax(~np.isfinite(arr))) + 1
            raise DataFormatError(path, f"non-finite value {arr[col - 1]}", line=lineno, column=col)
    if not rows:
        raise DataFormatError(path, "empty file: no data rows")
    return _from_rows(path, np.asarray(rows), n_joints)


_HEADER = re.compile(r"^\s*([A-Za-z_][\w]*)\s*(?:\[(.*)\])?\s*$")


def _load_csv(path: Path, n_joints: int | None) -> TorqueDataset:
    text = path.read_text()
    reader = csv.reader(io.StringIO(text))
    lines = [(i, row) for i, row in enumerate(reader, start=1) if row and any(c.strip() for c in row)]
    if not lines:
        raise DataFormatError(path, "empty file: no header")
    header_line, header = lines[0]
    names = []
    for c, cell in enumerate(header, start=1):
        match = _HEADER.match(cell)
        if match is None:
            raise DataFormatError(path, f"bad header cell {cell!r}", line=header_line, column=c)
        names.append(match.group(1))
    if len(lines) == 1:
        raise DataFormatError(path, "no data rows after the header")
    values = np.empty((len(lines) - 1, len(header)))
    for k, (lineno, row) in enumerate(lines[1:]):
        if len(row) != len(header):
            raise DataFormatError(
                path, f"{len(row)} fields, the header has {len(header)}", line=lineno
            )
        values[k] = [_parse_float(path, t.strip(), lineno, c) for c, t in enumerate(row, start=1)]
        if not np.all(np.isfinite(values[k])):
            col = int(np.argmax(~np.isfinite(values[k]))) + 1
            raise DataFormatError(path, f"non-finite value {values[k, col - 1]}", line=lineno,
                                  column=col)
    n_cols = values.shape[1]
    n = n_cols // 4
    units = []
    for j in range(n):
        match = _HEADER.match(header[j])
        unit = (match.group(2) or "") if match else ""
        units.append("" if unit == "-" else unit)
    joint_names = tuple(names[:n]) if n_cols % 4 == 0 else ()
    return _from_rows(path, values.T, n_joints, joint_names=joint_names, units=tuple(units))


def _load_npz(path: Path, n_joints: int | None) -> TorqueDataset:
    try:
        archive = np.load(path, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise DataFormatError(path, f"not a readable npz archive ({exc})") from None
    with archive:
        missing = [g for g in GROUPS if g not in archive.files]
        if missing:
            raise DataFormatError(path, f"missing arrays {missing} (need {list(GROUPS)})")
        arrays = [np.asarray(archive[g], dtype=float) for g in GROUPS]
        rate = float(archive["rate"]) if "rate" in archive.files else None
        names = tuple(str(s) for s in archive["joint_names"]) if "joint_names" in archive.files else ()
        units = tuple(str(s) for s in archive["units"]) if "units" in archive.files else ()
    shapes = [a.shape for a in arrays]
    if len(set(shapes)) != 1 or arrays[0].ndim != 2:
        raise DataFormatError(path, f"arrays q, dq, ddq, u must share one (N, n) shape, got {shapes}")
    if n_joints is not None and arrays[0].shape[1] != n_joints:
        raise DataFormatError(
            path, f"expected {n_joints} joints ({4 * n_joints} channels), found "
            f"{arrays[0].shape[1]} ({4 * arrays[0].shape[1]} channels)"
        )
    if arrays[0].shape[0] == 0:
        raise DataFormatError(path, "empty data set: no samples")
    for g, a in zip(GROUPS, arrays, strict=True):
        bad = np.argwhere(~np.isfinite(a))
        if bad.size:
            r, c = bad[0]
            raise DataFormatError(path, f"non-finite value in {g}[{r}, {c}]")
    rate = rate if rate is None or np.isfinite(rate) else None
    return TorqueDataset(*arrays, rate=rate, joint_names=names, units=units)


def load_dataset(
    path: str | Path, fmt: str | None = None, *, n_joints: int | None = None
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

    Raises
    ------
    DataFormatError
        Naming the file and, where it applies, the line and column of the first
        problem: empty file, ragged rows, non-numeric or non-finite values, a
        channel count that is not ``4 n`` (or not ``4 n_joints``).
    FileNotFoundError
        When ``path`` does not exist.
    """
    path = Path(path)
    fmt = _resolve_format(path, fmt)
    if not path.exists():
        raise FileNotFoundError(2, "No such file or directory", str(path))
    if n_joints is not None and n_joints < 1:
        raise DataFormatError(path, f"n_joints must be >= 1, got {n_joints}")
    loader = {"course": _load_course, "csv": _load_csv, "npz": _load_npz}[fmt]
    try:
        return loader(path, n_joints)
    except UnicodeDecodeError:
        raise DataFormatError(path, f"not a text file (format {fmt!r})") from None


def dataset_bytes(ds: TorqueDataset, fmt: str) -> bytes:
    """Serialise ``ds`` into the bytes of a ``fmt`` file (deterministic)."""
    if fmt == "course":
        buf = io.StringIO()
        np.savetxt(buf, ds.rows(), fmt=_FLOAT_FMT, delimiter=" ")
        return buf.getvalue().encode()
    if fmt == "csv":
        buf = io.StringIO()
        buf.write(",".join(ds.channel_names()) + "\n")
        np.savetxt(buf, ds.rows().T, fmt=_FLOAT_FMT, delimiter=",")
        return buf.getvalue().encode()
    if fmt == "npz":
        buf = io.BytesIO()
        arrays = {g: np.ascontiguousarray(getattr(ds, g)) for g in GROUPS}
        arrays["rate"] = np.float64(np.nan if ds.rate is None else ds.rate)
        arrays["joint_names"] = np.array(ds.joint_names)
        arrays["units"] = np.array(ds.units)
        # Fixed member time stamps, so that equal data give equal bytes.
        with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for name, arr in arrays.items():
                member = io.BytesIO()
                np.lib.format.write_array(member, np.asanyarray(arr), allow_pickle=False)
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                zf.writestr(info, member.getvalue())
        return buf.getvalue()
    raise DataFormatError("<dataset>", f"unknown format {fmt!r} (choose from {', '.join(FORMATS)})")


def save_dataset(ds: TorqueDataset, path: str | Path, fmt: str | None = None) -> Path:
    """Write ``ds`` to ``path`` (atomically) in ``fmt`` or the suffix's format."""
    path = Path(path)
    fmt = _resolve_format(path, fmt)
    atomic_write_bytes(path, dataset_bytes(ds, fmt))
    return path
