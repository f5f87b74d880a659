"""Small file helpers: output-path checks, atomic writes and JSON that survives numpy types.

Every command that writes files checks its output path first with
:func:`output_dir` or :func:`output_file` (before any work, so a bad path costs
nothing and leaves nothing behind); the atomic writers name the user's path,
never their temporary file, when the system refuses a write.
"""

from __future__ import annotations

import json
import os
import re
import stat
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from robolearn.errors import (
    ArgumentTypeError,
    DataFormatError,
    MissingFileError,
    ParameterError,
    RobolearnError,
)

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


def special_file(path: str | os.PathLike) -> str | None:
    """What makes ``path`` unfit to be written over, or None (absent or a regular file).

    A symbolic link (a planted one would send the write elsewhere), a folder, a
    device (``/dev/full``, ``/dev/null``: replacing the node would break the system),
    a FIFO or a socket. The entry itself is inspected (``lstat``), never its target.
    """
    try:
        st = os.lstat(path)
    except OSError:  # absent, or under a file: the ancestor checks name that
        return None
    if stat.S_ISLNK(st.st_mode):
        return "a symbolic link; refusing to write through it"
    if stat.S_ISDIR(st.st_mode):
        return "a folder, not a file"
    if stat.S_ISREG(st.st_mode):
        return None
    kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode)
            else "a device")
    return f"{kind}, not a regular file; refusing to replace it"


def check_writable_file(path: str | os.PathLike, arg: str | None = None) -> None:
    """Refuse to write over ``path`` unless it is absent or a regular file (see :func:`special_file`).

    The error names ``arg`` (a :class:`~robolearn.errors.ParameterError`) when given,
    else it is a :class:`~robolearn.errors.RobolearnError` naming the path.
    """
    why = special_file(path)
    if why is not None:
        if arg is not None:
            raise ParameterError(arg, f"{os.fspath(path)}: is {why}")
        raise RobolearnError(f"{os.fspath(path)}: is {why}")


def check_real_folder(folder: str | os.PathLike, arg: str | None = None) -> None:
    """Refuse a folder of a run (``log/``) that is a symbolic link or not a folder.

    The folder a user names may be a link (their choice); the sub-folders a command
    creates inside it must not be, or a planted link sends the files elsewhere.
    """
    try:
        st = os.lstat(folder)
    except FileNotFoundError:
        return
    if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode):
        why = "a symbolic link" if stat.S_ISLNK(st.st_mode) else "not a folder"
        msg = f"{os.fspath(folder)}: is {why}; refusing to write into it"
        raise ParameterError(arg, msg) if arg is not None else RobolearnError(msg)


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
    if real == Path(real.anchor):
        raise ParameterError(arg, f"{shown}: is the root directory; name a folder for the output")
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
    why = special_file(p)  # /dev/full, a FIFO, a planted link: never replaced
    if why is not None:
        raise ParameterError(arg, f"{shown}: is {why}")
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


def temporary_name(path: Path) -> Path:
    """The temporary file of an atomic write of ``path``: ``.NAME.<32 hex>.tmp``.

    The first 8 hex digits are the writer's process id, so that a later write can tell
    a killed writer's leftover (:func:`clean_temporaries`) from a live one's.
    """
    return path.parent / f".{path.name}.{os.getpid() & 0xFFFFFFFF:08x}{uuid.uuid4().hex[:24]}.tmp"


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError, OverflowError):
        return True  # someone else's process (or unknown): leave its file alone
    return True


def clean_temporaries(path: str | os.PathLike) -> list[Path]:
    """Remove the temporaries that killed writers of ``path`` left next to it.

    Only regular files named like :func:`temporary_name` whose writer process is gone
    are removed (a running writer's file is left alone); returns the removed paths.
    """
    path = Path(path)
    pattern = re.compile(rf"^\.{re.escape(path.name)}\.([0-9a-f]{{8}})[0-9a-f]{{24}}\.tmp$")
    removed: list[Path] = []
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return removed
    for entry in entries:
        m = pattern.match(entry.name)
        if m and entry.is_file(follow_symlinks=False) and not _alive(int(m.group(1), 16)):
            try:
                os.unlink(entry.path)
                removed.append(Path(entry.path))
            except OSError:  # pragma: no cover - racing with another cleaner
                pass
    return removed


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers never see a partial file.

    ``path`` must be absent or a regular file: a symbolic link, a device, a FIFO or a
    socket there is refused (:func:`check_writable_file`), never replaced. Temporaries a
    killed writer left next to ``path`` are removed first (:func:`clean_temporaries`).
    """
    path = Path(path)
    if not path.name or path.is_dir():
        raise RobolearnError(f"{os.fspath(path)}: is a folder, cannot write a file there")
    check_writable_file(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError) as exc:
        raise RobolearnError(f"{os.fspath(path)}: cannot write: a parent is a file") from exc
    except OSError as exc:
        raise RobolearnError(f"{os.fspath(path)}: cannot write: {exc.strerror}") from exc
    # Not tempfile.mkstemp: its 0600 mode would survive the rename; os.open with 0666
    # lets the umask decide, as for any file the user writes.
    clean_temporaries(path)
    tmp = temporary_name(path)
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o666)
    except OSError as exc:  # name the user's path, not the temporary file
        raise RobolearnError(f"{os.fspath(path)}: cannot write: {exc.strerror}") from exc
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        check_writable_file(path)  # a link or FIFO planted while we wrote
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise RobolearnError(f"{os.fspath(path)}: cannot write: {exc.strerror}") from exc
    except RobolearnError:
        Path(tmp).unlink(missing_ok=True)
        raise
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


#: Bounds of a JSON file robolearn reads back (a run's manifest, configuration, logs).
JSON_MAX_BYTES = 64 * 2**20
JSON_MAX_DEPTH = 64
#: Integers beyond 64 bits are out of range for every count and seed robolearn stores.
JSON_MAX_INT_DIGITS = 40


def read_regular(path: str | os.PathLike, max_bytes: int) -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them.

    A FIFO, device or socket is refused before it is read (opened non-blocking, so a
    FIFO with no writer cannot hang the reader, and checked with ``fstat``), and so is a
    file beyond ``max_bytes`` (``/dev/zero`` never reaches the reader). Errors are one
    :class:`~robolearn.errors.DataFormatError` naming the path.
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOFOLLOW", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise MissingFileError(path) from None
    except OSError as exc:
        why = "a symbolic link" if getattr(exc, "errno", None) == 40 else (exc.strerror or exc)
        raise DataFormatError(path, f"cannot read it ({why})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise DataFormatError(path, "not a regular file (a folder, device, FIFO or socket); "
                                  "refusing to read it")
        if st.st_size > max_bytes:
            raise DataFormatError(path, f"{st.st_size} bytes, beyond the {max_bytes}-byte limit")
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:  # grew while we read
                raise DataFormatError(path, f"beyond the {max_bytes}-byte limit")
        return b"".join(chunks)
    finally:
        os.close(fd)


def _json_depth(text: str) -> int:
    """The deepest nesting of ``[``/``{`` in JSON ``text`` (strings skipped)."""
    depth = deepest = 0
    for m in re.finditer(r'"(?:[^"\\]|\\.)*"|[\[\]{}]', text):
        tok = m.group()
        if tok in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif tok in "]}":
            depth -= 1
    return deepest


def parse_json(text: str, source: object, *, max_depth: int = JSON_MAX_DEPTH) -> Any:
    """``json.loads`` with a nesting bound and range-checked integers.

    Raises :class:`~robolearn.errors.DataFormatError` naming ``source`` for invalid JSON
    (with its line and column), nesting beyond ``max_depth`` and integers of more than
    :data:`JSON_MAX_INT_DIGITS` digits ("out of range"), never a ``RecursionError``.
    """
    if _json_depth(text) > max_depth:
        raise DataFormatError(source, f"JSON nested deeper than {max_depth} levels")

    def parse_int(digits: str) -> int:
        if len(digits.lstrip("-")) > JSON_MAX_INT_DIGITS:
            raise DataFormatError(source, f"integer of {len(digits.lstrip('-'))} digits is out of range")
        return int(digits)

    try:
        return json.loads(text, parse_int=parse_int)
    except json.JSONDecodeError as exc:
        raise DataFormatError(source, f"invalid JSON: {exc.msg}", line=exc.lineno,
                              column=exc.colno) from None
    except RecursionError:  # pragma: no cover - the depth check comes first
        raise DataFormatError(source, f"JSON nested deeper than {max_depth} levels") from None


def read_json(path: str | os.PathLike, *, max_bytes: int = JSON_MAX_BYTES,
              max_depth: int = JSON_MAX_DEPTH) -> Any:
    """The JSON value in the regular file ``path``, read with bounds (:func:`read_regular`,
    :func:`parse_json`); not UTF-8 is a :class:`~robolearn.errors.DataFormatError` too."""
    raw = read_regular(path, max_bytes)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise DataFormatError(path, "not a UTF-8 JSON file") from None
    return parse_json(text, path, max_depth=max_depth)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Text version of :func:`atomic_write_bytes` (UTF-8)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def write_json(path: str | os.PathLike, obj: Any) -> None:
    """Atomically write ``obj`` as indented JSON."""
    atomic_write_text(path, json.dumps(to_jsonable(obj), indent=2, sort_keys=False, allow_nan=False) + "\n")


def dumps(obj: Any) -> str:
    """One-line JSON of ``obj`` for ``--json`` output."""
    return json.dumps(to_jsonable(obj), allow_nan=False)
