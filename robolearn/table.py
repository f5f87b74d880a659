"""The one reader of comma-separated tables: data sets (``dataset.py``) and robot logs (``logs.py``).

A table is a text file of comma-separated rows (the standard :mod:`csv` dialect, quoted
cells included): optional ``#`` comment lines, one header row naming the columns, and
data rows of as many cells. Blank lines and ``#`` lines are skipped wherever they are;
the comment lines before the header are kept (a data set's ``# robolearn-dataset`` line).

Every error is a :class:`~robolearn.errors.DataFormatError` naming the file, and the line
and column where there is one: not a regular file, beyond the size limit, NUL bytes, not
UTF-8, malformed CSV, no header, a row of another width, a cell that is not a plain decimal
number (:func:`robolearn.numparse.parse_float`: no ``1_000``, no non-ASCII digits), a
non-finite value or one beyond :data:`MAX_ABS`.
"""

from __future__ import annotations

import csv
import io
import math
import re
import stat
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robolearn.errors import DataFormatError, MissingFileError
from robolearn.numparse import parse_float

__all__ = ["MAX_ABS", "MAX_FILE_BYTES", "NANOSECOND_NAMES", "TIME_NAMES", "Table", "check_file",
           "name_tokens", "parse_cell", "read_table", "read_text", "split_unit", "time_columns"]

#: Largest magnitude accepted in a data file. Joint signals of real robots in SI units
#: stay far below it; beyond it, products in a regressor overflow float64.
MAX_ABS = 1e12
#: Largest data file read (bytes); beyond it a file is refused before reading.
MAX_FILE_BYTES = 2**30
#: Names of a time column (the last ``/``- or ``.``-separated part of the header, any case).
TIME_NAMES = frozenset({"t", "time", "__time", "stamp", "timestamp", "%time"})
#: Whole header names whose time is in nanoseconds (rostopic's ``echo -p`` export).
NANOSECOND_NAMES = frozenset({"%time", "field.header.stamp"})

_NOT_NUMBER_CHAR = re.compile(r"[^0-9+\-.eE]")
_UNIT = re.compile(r"^(.*?)\s*\[([^\]]*)\]\s*$")


def split_unit(name: str) -> tuple[str, str]:
    """``("time", "ms")`` for a header cell ``time [ms]``; the unit is ``""`` when none is given."""
    m = _UNIT.match(name.strip())
    return (m.group(1).strip(), m.group(2).strip()) if m else (name.strip(), "")


def name_tokens(name: str) -> list[str]:
    """The ``/``- and ``.``-separated parts of a column name: ``/joint_states/j1/position``."""
    return [t for t in re.split(r"[/.]", name) if t]


def time_columns(names: Sequence[str]) -> list[int]:
    """The (0-based) columns whose header names a time (:data:`TIME_NAMES`, :data:`NANOSECOND_NAMES`)."""
    out = []
    for c, raw in enumerate(names):
        name = split_unit(raw)[0]
        toks = name_tokens(name)
        if name.lower() in NANOSECOND_NAMES or (toks and toks[-1].lower() in TIME_NAMES):
            out.append(c)
    return out


def check_file(path: Path, max_bytes: int) -> None:
    """A plain, readable file of at most ``max_bytes`` (no device, FIFO or directory)."""
    try:
        st = path.stat()
    except FileNotFoundError:
        raise MissingFileError(path) from None
    except OSError as exc:
        raise DataFormatError(path, f"cannot read it ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise DataFormatError(path, "is a directory, not a data file")
    if not stat.S_ISREG(st.st_mode):
        raise DataFormatError(path, "not a regular file (a device, pipe or socket); refusing to read it")
    if st.st_size > max_bytes:
        raise DataFormatError(
            path, f"{st.st_size} bytes is beyond the {max_bytes}-byte limit of a data file"
        )


def read_text(path: Path, fmt: str) -> str:
    """The file's text (UTF-8, a leading BOM dropped); ``fmt`` names the format in errors."""
    raw = path.read_bytes()
    if b"\x00" in raw:
        raise DataFormatError(path, f"not a text file (format {fmt!r}): it contains NUL bytes")
    try:
        return raw.decode("utf-8-sig")  # -sig: files saved by Excel start with a BOM
    except UnicodeDecodeError as exc:
        raise DataFormatError(path, f"not a UTF-8 text file (format {fmt!r}): byte {exc.start}") from None


def parse_cell(path: Path | str, token: str, line: int | None, column: int | None) -> float:
    """One cell as a finite float of at most :data:`MAX_ABS`, or the error naming where it is."""
    try:
        value = parse_float(token)
    except ValueError:
        raise DataFormatError(path, f"not a number: {token!r}", line=line, column=column) from None
    if not math.isfinite(value):
        raise DataFormatError(path, f"non-finite value {value}", line=line, column=column)
    if abs(value) > MAX_ABS:
        raise DataFormatError(path, f"absurd magnitude (beyond {MAX_ABS:g}): {value}", line=line,
                              column=column)
    return value


@dataclass(frozen=True)
class Table:
    """A read table: the header's cells and the data rows, each with its line number.

    Columns are 0-based here; errors name them 1-based, as a spreadsheet does.
    """

    path: Path
    header: tuple[str, ...]
    header_line: int
    rows: tuple[tuple[int, tuple[str, ...]], ...]
    comments: tuple[tuple[int, str], ...] = ()

    @property
    def names(self) -> list[str]:
        """The header cells without surrounding whitespace."""
        return [h.strip() for h in self.header]

    @property
    def width(self) -> int:
        return len(self.header)

    def error(self, message: str, *, line: int | None = None, column: int | None = None) -> DataFormatError:
        """A :class:`DataFormatError` on this file; ``column`` is 0-based."""
        return DataFormatError(self.path, message, line=line, column=None if column is None else column + 1)

    def check_width(self) -> None:
        """Every data row has as many cells as the header."""
        width = self.width
        bad = next((k for k, (_, row) in enumerate(self.rows) if len(row) != width), None)
        if bad is not None:
            line, row = self.rows[bad]
            raise DataFormatError(self.path, f"{len(row)} fields, the header has {width}", line=line)

    def cells(self, column: int) -> list[str]:
        """The stripped text of one column, row by row."""
        self.check_width()
        return [row[column].strip() for _, row in self.rows]

    def numbers(self, columns: Sequence[int] | None = None) -> np.ndarray:
        """The cells of ``columns`` (default all) as floats, shape (rows, columns), each
        checked by :func:`parse_cell`."""
        self.check_width()
        columns = list(range(self.width)) if columns is None else list(columns)
        cells = [row[c].strip() for _, row in self.rows for c in columns]
        # fast path: only ASCII digits, signs, points and exponents (no "_", no other digits,
        # no nan/inf words), then float(); the loop below finds and names the first bad
        # cell only when there is one
        if all(cells) and not _NOT_NUMBER_CHAR.search("".join(cells)):
            try:
                out = np.fromiter(map(float, cells), dtype=float, count=len(cells))
            except ValueError:  # "1e", "+-1": float() refuses them too
                out = None
            if out is not None and np.all(np.abs(out) <= MAX_ABS):
                return out.reshape(len(self.rows), len(columns))
        out = np.empty((len(self.rows), len(columns)))
        for k, (line, row) in enumerate(self.rows):
            out[k] = [parse_cell(self.path, row[c].strip(), line, c + 1) for c in columns]
        return out

    def subset(self, keep: np.ndarray) -> Table:
        """The same table with only the data rows where ``keep`` (a mask or indices) selects."""
        index = np.arange(len(self.rows))[keep]
        return Table(self.path, self.header, self.header_line, tuple(self.rows[i] for i in index),
                     self.comments)


def read_table(path: Path | str, *, fmt: str = "csv", max_bytes: int = MAX_FILE_BYTES) -> Table:
    """Read ``path`` as a comma-separated table (see the module docstring).

    ``fmt`` names the format in errors ("csv", "log").
    """
    path = Path(path)
    check_file(path, max_bytes)
    reader = csv.reader(io.StringIO(read_text(path, fmt), newline=""))
    comments: list[tuple[int, str]] = []
    rows: list[tuple[int, tuple[str, ...]]] = []
    try:
        for row in reader:
            if not row or not any(c.strip() for c in row):
                continue
            if row[0].lstrip().startswith("#"):
                if not rows:
                    comments.append((reader.line_num, ",".join(row)))
                continue
            rows.append((reader.line_num, tuple(row)))
    except csv.Error as exc:
        raise DataFormatError(path, f"not valid CSV ({exc})", line=reader.line_num) from None
    if not rows:
        raise DataFormatError(path, "empty file: no header")
    (header_line, header), data = rows[0], rows[1:]
    return Table(path, header, header_line, tuple(data), tuple(comments))
