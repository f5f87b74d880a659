"""Small file helpers: output-path checks, atomic writes and JSON that survives numpy types.

Every command that writes files checks its output path first with
:func:`output_dir` or :func:`output_file` (before any work, so a bad path costs
nothing and leaves nothing behind); the atomic writers name the user's path,
never their temporary file, when the system refuses a write.
"""

from __future__ import annotations

import json
import os
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from robolearn.errors import ArgumentTypeError, MissingFileError, ParameterError, RobolearnError

__all__ = [
    "atomic_write_bytes", "atomic_write_text", "dumps", "from_json_number", "input_path",
    "output_dir", "output_file", "to_jsonable", "write_json",
]


def _user_path(path: str | os.PathLike, arg: str) -> Path:
    if not isinstance(path, str | bytes | os.PathLike):
        input_path(path, arg, must_exist=False)  # the type error, naming the argument
    text = os.fsdecode(path)
    if not str(text).strip():
        raise ParameterError(arg, "empty path; name a file or folder for the output")
    return Path(text)


def _check_ancestors(path: Path, arg: str, shown: str) -> None:
    """Refuse ``path`` when a parent is a file or the nearest existing one is not writable."""
    for parent in path.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise ParameterError(arg, f"{shown}: {parent} is a file, not a folder")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise ParameterError(arg, f"{shown}: {parent} is not writable")
            return


def input_path(path: object, arg: str = "path", *, must_exist: bool = True) -> Path:
    """``path`` as a :class:`~pathlib.Path` to an existing file or folder, checked first.

    Raises :class:`~robolearn.errors.ArgumentTypeError` (a ``TypeError``) for what is not
    a path, :class:`~robolearn.errors.ParameterError` for an empty one or a symbolic-link
    loop, and :class:`~robolearn.errors.MissingFileError` (a ``FileNotFoundError``) when
    nothing is there (unless ``must_exist`` is false: the type and emptiness checks only).
    """
    if isinstance(path, bytes):
        path = os.fsdecode(path)
    if not isinstance(path, str | os.PathLike):
        raise ArgumentTypeError(arg, f"must be a path (str or os.PathLike), got "
                                     f"{type(path).__name__}")
    p = Path(path)
    if not str(path).strip():
        raise ParameterError(arg, "empty path")
    if not must_exist:
        return p
    try:
        p.stat()
    except FileNotFoundError:
        if p.is_symlink():
            raise MissingFileError(p, "a symbolic link to nothing") from None
        raise MissingFileError(p) from None
    except OSError as exc:  # ELOOP, ENAMETOOLONG, EACCES on a parent
        raise ParameterError(arg, f"{os.fspath(path)}: {exc.strerror or exc}") from None
    return p


def _resolved(path: Path, arg: str, shown: str) -> Path:
    """``path`` with its links resolved; a symbolic-link loop is one error naming the path."""
    try:
        return path.absolute().resolve(strict=False)
    except (RuntimeError, OSError) as exc:  # Python < 3.13: RuntimeError on a loop
        why = getattr(exc, "strerror", None) or "symbolic link loop"
        raise ParameterError(arg, f"{shown}: {why}") from None


def output_dir(path: str | os.PathLike, arg: str = "--out", *, allow_cwd: bool = False) -> Path:
    """Check ``path`` as an output folder (it need not exist yet) and return it.

    Refused, with a :class:`~robolearn.errors.ParameterError` naming ``arg`` and the
    user's path: an empty path, an existing file, a path under a file, an unwritable
    place, and (unless ``allow_cwd``, for a few loose figures) the current directory
    itself: a report or run folder would mix with the user's files. Nothing is created.
    """
    p = _user_path(path, arg)
    shown = os.fspath(path)
    real = _resolved(p, arg, shown)
    if p.exists() and not p.is_dir():
        raise ParameterError(arg, f"{shown}: is a file, not a folder")
    if not allow_cwd and real == Path.cwd().resolve():
        raise ParameterError(arg, f"{shown}: is the current directory; name a folder for the output")
    if p.is_dir():
        if not os.access(p, os.W_OK | os.X_OK):
            raise ParameterError(arg, f"{shown}: folder is not writable")
    else:
        _check_ancestors(p, arg, shown)
    return p


def output_file(path: str | os.PathLike, arg: str = "--out",
                suffixes: tuple[str, ...] | None = None) -> Path:
    """Check ``path`` as an output file (existing files are replaced) and return it.

    Refused like :func:`output_dir`: empty, an existing folder (``.`` included), a
    path ending in a separator, under a file, in an unwritable place, or (when
    ``suffixes`` is given) a suffix not in ``suffixes``.
    """
    p = _user_path(path, arg)
    shown = os.fspath(path)
    if (p.is_dir() or str(shown).endswith(("/", os.sep)) or p.name in ("", ".", "..")
            or _resolved(p, arg, shown).is_dir()):
        raise ParameterError(arg, f"{shown}: is a folder; name a file")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise ParameterError(arg, f"{shown}: unsupported suffix {p.suffix or '(none)'!r} "
                                  f"(use {', '.join(suffixes)})")
    _check_ancestors(p, arg, shown)
    return p


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays (recursively) into plain Python objects.

    Non-finite floats become ``null`` (JSON has no NaN; a ``"nan"`` string would
    make a number column hold text). Where a missing number means something
    (a diverged run, an unidentified parameter, no interval from one trial) the
    writer adds an explicit flag next to it, such as ``diverged`` or
    ``unidentified_by_data``.
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        val = float(obj)
        return val if np.isfinite(val) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def from_json_number(value: Any) -> float:
    """A float read back from robolearn JSON: ``null`` is NaN (see :func:`to_jsonable`)."""
    return float("nan") if value is None else float(value)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers never see a partial file."""
    path = Path(path)
    if not path.name or path.is_dir():
        raise RobolearnError(f"{os.fspath(path)}: is a folder, cannot write a file there")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError) as exc:
        raise RobolearnError(f"{os.fspath(path)}: cannot write: a parent is a file") from exc
    except OSError as exc:
        raise RobolearnError(f"{os.fspath(path)}: cannot write: {exc.strerror}") from exc
    # Not tempfile.mkstemp: its 0600 mode would survive the rename; os.open with 0666
    # lets the umask decide, as for any file the user writes.
    tmp = path.parent / f".{path.name}.{uuid.uuid4().hex}.tmp"
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as exc:  # name the user's path, not the temporary file
        raise RobolearnError(f"{os.fspath(path)}: cannot write: {exc.strerror}") from exc
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise RobolearnError(f"{os.fspath(path)}: cannot write: {exc.strerror}") from exc
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Text version of :func:`atomic_write_bytes` (UTF-8)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def write_json(path: str | os.PathLike, obj: Any) -> None:
    """Atomically write ``obj`` as indented JSON."""
    atomic_write_text(path, json.dumps(to_jsonable(obj), indent=2, sort_keys=False, allow_nan=False) + "\n")


def dumps(obj: Any) -> str:
    """One-line JSON of ``obj`` for ``--json`` output."""
    return json.dumps(to_jsonable(obj), allow_nan=False)
