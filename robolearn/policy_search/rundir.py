"""The run directory of one policy-search experiment: its files, lock and checks.

Files
-----
``config.json``
    the configuration (:meth:`RunConfig.to_dict`, plus ``robolearn_version``).
``log/iter_0001.json`` ...
    per iteration and trial: mean return, per-episode returns, mu and sigma of the
    distribution that generated the episodes, divergence flag.
``manifest.json``
    the checkpoint and the folder's manifest in one file, so that one atomic rename
    commits both: the format version, the SHA-256 of the configuration
    (:meth:`RunConfig.digest`), the number of finished iterations, the elapsed time,
    the state of every trial (mean, spread, generator state, divergence flags), and
    the SHA-256 of every file a reader trusts (``config.json``, each committed log,
    and ``results.npz`` and ``summary.json`` once the run has finished).
``results.npz``, ``summary.json``
    the arrays and the summary when the run finishes.

Nothing in the folder is a pickle. A resume first verifies the manifest (a flipped
byte, an edited number, a missing, extra or foreign file is one
:class:`~robolearn.errors.DataFormatError` naming the file), then rebuilds every
trial from the configuration's seeds and *replays* the logged iterations: each
method asks for its samples again (same generator, same numbers) and is told the
logged returns, which JSON stores exactly. The replayed means, spreads and
divergence flags must equal the logged ones, and the final state the manifest's, so a
resumed run continues bitwise from where it stopped, for every method (pycma's
state included) without serialising any optimiser. A folder of the previous
format (``checkpoint.pkl``) is refused with its version and never unpickled; one
killed before its first commit (``config.json`` without ``manifest.json``) resumes
from the start.

``.lock``
    held (an exclusive :class:`filelock.FileLock`, opened with ``O_NOFOLLOW``) by the
    process running the experiment, so two runs into one folder cannot interleave: the
    second fails at once. A ``.lock`` (or ``log/``) that is a symbolic link, FIFO or
    device is refused naming it, never followed.

Nothing is written outside the folder: every file is absent or a regular file before
it is replaced, and a folder that holds other files (not a run folder) is refused.
The manifest is read with size and depth bounds (:func:`robolearn.io.read_json`) and
its counts are checked against ``config.json`` before any replay.

Every file is written atomically (temporary ``.NAME.<hex>.tmp`` + rename). Temporary
files a killed run left behind are removed when the folder is next opened (the lock
guarantees no one else is writing them).
"""

from __future__ import annotations

import io
import json
import math
import os
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from robolearn import __version__, validate
from robolearn.errors import DataFormatError, MissingFileError, ParameterError
from robolearn.io import (
    atomic_write_bytes,
    check_real_folder,
    check_writable_file,
    from_json_number,
    input_path,
    output_dir,
    parse_json,
    read_json,
    read_regular,
    special_file,
    to_jsonable,
)
from robolearn.manifest import digest, file_digest, verify
from robolearn.policy_search.config import RunConfig

__all__ = [
    "CHECKPOINT",
    "CHECKPOINT_VERSION",
    "CONFIG",
    "LEGACY_CHECKPOINT",
    "LOCK",
    "LOG_DIR",
    "MANIFEST",
    "RESULTS",
    "SUMMARY",
    "RunDir",
    "load_run",
    "npz_bytes",
    "read_config",
    "trial_state",
]

#: The commit record of a run folder: checkpoint state plus the hash of every file.
CHECKPOINT = "manifest.json"
MANIFEST = CHECKPOINT
#: The pickled checkpoint of format 2 (robolearn <= 0.x): refused, never read.
LEGACY_CHECKPOINT = "checkpoint.pkl"
CONFIG = "config.json"
SUMMARY = "summary.json"
RESULTS = "results.npz"
LOG_DIR = "log"
LOCK = ".lock"
CHECKPOINT_VERSION = 3
_FORMAT = "robolearn run folder"
_LOG_NAME = re.compile(r"^iter_(\d{4,12})\.json$")
#: What a run folder may hold besides its committed files (a run killed before its first
#: commit leaves ``.lock``, ``log/`` and temporaries).
_RUN_ENTRIES = {CONFIG, MANIFEST, LEGACY_CHECKPOINT, SUMMARY, RESULTS, LOG_DIR, LOCK}
#: Bound of an iteration log (the course set's largest is a few kB per trial).
_LOG_MAX_BYTES = 16 * 2**20


def read_config(path: Path) -> RunConfig:
    """The :class:`RunConfig` stored in ``config.json``; a bad file is a :class:`DataFormatError`."""
    data = read_json(path)
    try:
        return RunConfig.from_dict(data)
    except ParameterError as exc:
        raise DataFormatError(path, f"not a run configuration of this robolearn version ({exc}); "
                              "start the run afresh in another folder") from None


class RunDir:
    """An experiment's folder, opened for writing (locked) by :meth:`open`.

    Use as a context manager; the lock is released on exit.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = input_path(path, "out", must_exist=False)
        self._lock: Any = None
        self._hashes: dict[str, str] = {}
        self._history: list[list[dict[str, Any]]] | None = None
        self._last: tuple[Any, ...] | None = None

    # ------------------------------------------------------------ paths
    @property
    def config_path(self) -> Path:
        return self.path / CONFIG

    @property
    def checkpoint_path(self) -> Path:
        return self.path / CHECKPOINT

    def iteration_path(self, it: int) -> Path:
        """Log file of iteration ``it`` (0-based)."""
        it = validate.integer("it", it, minimum=0)
        return self.path / LOG_DIR / f"iter_{it + 1:04d}.json"

    # ------------------------------------------------------------ lock
    def check_writable(self, arg: str = "out") -> None:
        """Refuse an output path that cannot be a run folder (before anything is written):
        :func:`robolearn.io.output_dir`'s rules (not a file, not under one, writable, not
        the current directory), the error naming ``arg``."""
        output_dir(self.path, arg)
        self.check_entries(arg)

    def check_entries(self, arg: str = "out") -> None:
        """Refuse a folder that holds files of no run (``--out /``, a home folder), and a
        ``.lock``, ``log/`` or committed name that is a link or a special file."""
        try:
            names = [e.name for e in os.scandir(self.path)]
        except FileNotFoundError:
            return
        except NotADirectoryError:
            raise ParameterError(arg, f"{self.path}: is a file, not a folder") from None
        foreign = sorted(n for n in names if n not in _RUN_ENTRIES
                         and not (n.startswith(".") and n.endswith(".tmp")))
        if foreign:
            shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
            raise ParameterError(arg, f"{self.path}: a folder that is not a run folder and not empty "
                                 f"({shown}); name a new or empty folder")
        check_real_folder(self.path / LOG_DIR, arg)
        for name in _RUN_ENTRIES - {LOG_DIR}:
            why = special_file(self.path / name)
            if why is not None:
                raise ParameterError(arg, f"{self.path / name}: is {why}")

    def acquire(self) -> RunDir:
        """Create the folder and take its exclusive lock; fail at once if another run holds it."""
        from filelock import FileLock, Timeout

        self.check_writable()
        self.path.mkdir(parents=True, exist_ok=True)
        self.check_entries()  # again: the folder may have been made between the checks
        lock_path = self.path / LOCK

        def stamp(fd: int) -> None:  # the holder's pid, for the "in use" message
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())

        lock = FileLock(lock_path, timeout=0, thread_local=False, on_acquired=stamp,
                        fallback_to_soft=False, preserve_lock_file=True)
        try:
            lock.acquire()
        except Timeout:
            raise ParameterError(
                "out", f"{self.path} is in use by another 'search run' (pid "
                f"{self._holder()}); wait for it or choose another directory") from None
        except OSError as exc:  # a link planted between the check and the open: O_NOFOLLOW
            raise ParameterError("out", f"{lock_path}: cannot lock it ({exc.strerror or exc}); "
                                 "a symbolic link or special file is never followed") from None
        self._lock = lock
        self.clean_temporaries()
        return self

    def _holder(self) -> str:
        try:
            return read_regular(self.path / LOCK, 64).decode().strip() or "unknown"
        except (OSError, ValueError):  # pragma: no cover - racing with the holder
            return "unknown"

    def release(self) -> None:
        lock = getattr(self, "_lock", None)
        if lock is not None:
            lock.release()
            self._lock = None

    def __enter__(self) -> RunDir:
        return self.acquire()

    def __exit__(self, *exc: Any) -> None:
        self.release()

    def clean_temporaries(self) -> list[Path]:
        """Remove the ``.NAME.<hex>.tmp`` files of interrupted atomic writes of our files."""
        patterns = [(self.path, f".{name}.*.tmp") for name in (CHECKPOINT, CONFIG, SUMMARY, RESULTS)]
        patterns.append((self.path / LOG_DIR, ".iter_*.json.*.tmp"))
        removed = []
        for folder, pattern in patterns:
            if folder.is_dir():
                for tmp in folder.glob(pattern):
                    tmp.unlink(missing_ok=True)
                    removed.append(tmp)
        return removed

    # ------------------------------------------------------------ state
    def holds_run(self) -> bool:
        return any((self.path / n).exists() for n in (CONFIG, MANIFEST, LEGACY_CHECKPOINT))

    def refuse_legacy(self) -> None:
        """Refuse a folder of the pickled format (its checkpoint is never opened)."""
        legacy = self.path / LEGACY_CHECKPOINT
        if legacy.exists() or legacy.is_symlink():
            raise DataFormatError(legacy, f"a run folder of robolearn {_written_by(self.path)} "
                                  "(format 2, a pickled checkpoint, which this version never "
                                  "opens: a crafted one could run code); start the run afresh "
                                  "in another folder")

    def write_config(self, config: RunConfig) -> None:
        """Write ``config.json`` and commit the empty run (iteration 0)."""
        validate.instance("config", config, RunConfig)
        data = json.dumps(to_jsonable(config.to_dict() | {"robolearn_version": __version__}),
                          indent=2, allow_nan=False) + "\n"
        atomic_write_bytes(self.config_path, data.encode())
        self._hashes = {CONFIG: digest(data.encode())}
        self._commit(config, 0, None, 0.0)

    def stored_config(self) -> RunConfig:
        self.refuse_legacy()
        if not self.config_path.is_file():
            raise ParameterError("resume", f"{self.path}: no {CONFIG} to resume")
        return read_config(self.config_path)

    def write_iteration(self, it: int, records: list[dict[str, Any]]) -> None:
        it = validate.integer("it", it, minimum=0)
        _check_records("records", records, ("returns", "mu", "sigma"))
        # one finiteness check and one tolist per field over all trials (not per trial)
        columns: dict[str, list[Any]] = {}
        for key in ("returns", "mu", "sigma"):
            rows = [r[key] for r in records]
            if len({np.shape(v) for v in rows}) == 1:
                stacked = np.asarray(rows, float)
                columns[key] = (stacked.tolist() if np.all(np.isfinite(stacked))
                                else to_jsonable(stacked))
        trials = []
        for i, r in enumerate(records):
            row = {k: (columns[k][i] if k in columns else _fast_json(v)) for k, v in r.items()}
            trials.append(row | {"trial": i})
        text = json.dumps({"iteration": it + 1, "trials": trials}, separators=(",", ":"))
        data = (text + "\n").encode()
        check_real_folder(self.path / LOG_DIR, "out")
        _replace_quickly(self.iteration_path(it), data)
        self._hashes[self._rel(self.iteration_path(it))] = digest(data)

    def save_checkpoint(self, config: RunConfig, state: dict[str, Any]) -> None:
        """Commit the run after ``state["iteration"]`` iterations (logs already written)."""
        validate.instance("config", config, RunConfig)
        validate.instance("state", state, dict)
        _check_records("state", [state], ("iteration", "trials", "elapsed"))
        self._commit(config, int(state["iteration"]), [trial_state(t) for t in state["trials"]],
                     float(state["elapsed"]))

    def _rel(self, path: Path) -> str:
        return path.relative_to(self.path).as_posix()

    def _commit(self, config: RunConfig, iteration: int, trials: list[dict] | None,
                elapsed: float, finished: tuple[str, ...] = ()) -> None:
        """Atomically write the manifest: the state and the hash of every trusted file."""
        names = [CONFIG, *(self._rel(self.iteration_path(i)) for i in range(iteration)), *finished]
        files = {}
        for name in names:
            if name not in self._hashes:  # e.g. config.json of a run resumed before its first commit
                self._hashes[name] = file_digest(self.path / name)
            files[name] = self._hashes[name]
        payload = {"format": _FORMAT, "version": CHECKPOINT_VERSION,
                   "robolearn_version": __version__, "config_sha256": config.digest(),
                   "iteration": iteration, "elapsed": elapsed, "trials": trials, "files": files}
        self._last = (config, iteration, trials, elapsed)
        text = json.dumps(to_jsonable(payload), indent=1, allow_nan=False) + "\n"
        atomic_write_bytes(self.checkpoint_path, text.encode())

    def load_checkpoint(self, config: RunConfig, fresh: list[Any],
                        step: Callable[[list[Any], Any], tuple[list[Any], list[dict[str, Any]]]],
                        ) -> dict[str, Any] | None:
        """The verified, replayed state (``iteration``, ``trials``, ``elapsed``), or None.

        ``fresh`` are the run's trials before its first iteration and ``step`` the
        runner's ``step_group(trials, objective)``; the logged iterations are replayed
        on them (:meth:`replay`). None: the run was killed before its first commit and
        starts from the beginning. Every mismatch is a :class:`DataFormatError` naming
        the file (see the module doc).
        """
        self.refuse_legacy()
        path = self.checkpoint_path
        self._hashes = {}
        if not path.exists():
            return None
        state = _read_manifest(path, self.path)
        it = state["iteration"]
        files = state["files"]
        if it > config.iterations or len(files) > config.iterations + 3:  # before any range(it)
            raise DataFormatError(path, f"inconsistent manifest ({str(it)[:20]} iterations, "
                                  f"{len(files)} files for a run of {config.iterations} iterations)")
        if state["config_sha256"] != config.digest() or (
                self.config_path.is_file() and file_digest(self.config_path) != files.get(CONFIG)):
            raise DataFormatError(self.config_path, f"belongs to another configuration than "
                                  f"{MANIFEST} ({CONFIG} was edited, or {MANIFEST} copied from "
                                  "another run)")
        done = it == config.iterations
        logs = {self._rel(self.iteration_path(i)) for i in range(it)}
        want = {CONFIG} | logs
        if not (want <= set(files) <= want | ({RESULTS, SUMMARY} if done else set())):
            raise DataFormatError(path, f"inconsistent manifest (the files of {it} iterations of "
                                  f"{config.iterations} expected)")
        if (state["trials"] is None) != (it == 0) or (
                it and len(state["trials"]) != config.trials):
            raise DataFormatError(path, "inconsistent manifest (trial states)")
        verify(self.path, files, path)
        self._check_extra(files, it, config.iterations)
        self._hashes = dict(files)
        self._history = self._read_logs(it, config.trials)
        trials = self.replay(fresh, step, self._history)
        if it and json.dumps([trial_state(t) for t in trials]) != json.dumps(state["trials"]):
            raise DataFormatError(path, "the trial states differ from the replayed logs (edited)")
        self._last = (config, it, state["trials"], state["elapsed"])
        return {"iteration": it, "trials": trials, "elapsed": state["elapsed"]}

    def _check_extra(self, files: dict[str, str], it: int, iterations: int) -> None:
        """Refuse a file a reader might take for the run's own; drop uncommitted logs.

        A log after the committed iteration (up to the run's last) is what a run killed
        between writing its logs and committing them leaves: it is removed and rewritten.
        """
        log_dir = self.path / LOG_DIR
        entries = sorted(log_dir.iterdir()) if log_dir.is_dir() else []
        for entry in entries:
            if self._rel(entry) in files or entry.name.startswith("."):
                continue
            m = _LOG_NAME.match(entry.name)
            if (m and entry.is_file() and not entry.is_symlink()
                    and it < int(m.group(1)) <= iterations):
                entry.unlink()
                continue
            raise DataFormatError(entry, f"not listed in {MANIFEST} (an extra file in the run's log)")
        for name in (RESULTS, SUMMARY):
            extra = self.path / name
            if name not in files and (extra.exists() or extra.is_symlink()):
                if it == iterations and extra.is_file():  # a finish interrupted before its commit
                    extra.unlink()
                    continue
                raise DataFormatError(extra, f"not listed in {MANIFEST} (the run has not finished)")

    def replay(self, trials: list[Any], step: Callable[[list[Any], Any], tuple[list[Any], list]],
               history: list[list[dict[str, Any]]]) -> list[Any]:
        """The trials after re-running the logged iterations without the objective.

        Each trial asks again (its own generator: the same samples) and is told the
        logged returns; a logged mean, spread or flag that the replay does not reproduce
        is a :class:`DataFormatError` naming the log.
        """
        validate.instance("trials", trials, list)
        validate.instance("step", step, Callable, "callable")
        validate.instance("history", history, list)
        for recs in history:
            _check_records("history", recs, ("returns",))
        for it, recs in enumerate(history):
            for t, rec in zip(trials, recs, strict=True):
                _, (got,) = step([t], _Logged(rec["returns"]))
                if _canon(got) != _canon(rec):
                    raise DataFormatError(self.iteration_path(it), f"trial {t.index} does not "
                                          "replay to its logged numbers (edited log)")
        return trials

    def load_iterations(self, upto: int, trials: int) -> list[list[dict[str, Any]]]:
        upto = validate.integer("upto", upto, minimum=0)
        trials = validate.integer("trials", trials, minimum=0)
        cached = getattr(self, "_history", None)
        if cached is not None and len(cached) == upto:
            return cached
        return self._read_logs(upto, trials)

    def _read_logs(self, upto: int, trials: int) -> list[list[dict[str, Any]]]:
        out = []
        for it in range(upto):
            path = self.iteration_path(it)
            try:
                data = parse_json(read_regular(path, _LOG_MAX_BYTES).decode("utf-8"), path)
                if data["iteration"] != it + 1:
                    raise ValueError(f"iteration {data['iteration']} in the log of {it + 1}")
                recs = []
                for r in data["trials"]:
                    recs.append({
                        "mean_return": from_json_number(r["mean_return"]),
                        "returns": np.array([from_json_number(v) for v in r["returns"]]),
                        "mu": np.array([from_json_number(v) for v in r["mu"]]),
                        "sigma": np.array([from_json_number(v) for v in r["sigma"]]),
                        "diverged": bool(r["diverged"]),
                    })
                if len(recs) != trials:
                    raise ValueError(f"{len(recs)} trials")
            except DataFormatError:
                raise
            except FileNotFoundError:
                raise DataFormatError(path, "missing iteration log (the checkpoint is ahead of "
                                      "the log)") from None
            except (ValueError, KeyError, TypeError, UnicodeDecodeError) as exc:
                raise DataFormatError(path, f"corrupt iteration log ({exc})") from None
            out.append(recs)
        return out

    def write_results(self, summary: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """Write ``results.npz`` and ``summary.json``, then commit them with the final state."""
        validate.instance("summary", summary, dict)
        validate.instance("arrays", arrays, dict)
        npz = npz_bytes(arrays)
        atomic_write_bytes(self.path / RESULTS, npz)
        text = json.dumps(to_jsonable(summary), indent=2, allow_nan=False) + "\n"
        atomic_write_bytes(self.path / SUMMARY, text.encode())
        self._hashes[RESULTS], self._hashes[SUMMARY] = digest(npz), digest(text.encode())
        assert self._last is not None, "write_results before any state"  # the runner's order
        config, it, trials, elapsed = self._last
        self._commit(config, it, trials, elapsed, finished=(RESULTS, SUMMARY))


def _check_records(name: str, records, keys: tuple[str, ...]) -> None:
    """:class:`ParameterError` naming ``name`` unless ``records`` is a list of dicts with
    ``keys``."""
    validate.instance(name, records, list)
    for r in records:
        validate.instance(name, r, dict, "list of dicts")
        missing = [k for k in keys if k not in r]
        if missing:
            raise ParameterError(name, f"a record lacks {missing}")


class _Logged:
    """An objective that returns one logged iteration's returns (for :meth:`RunDir.replay`)."""

    def __init__(self, returns: np.ndarray) -> None:
        self.returns = np.asarray(returns, float)

    def evaluate(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if len(thetas) != len(self.returns):
            raise ValueError(f"{len(self.returns)} logged returns for {len(thetas)} samples")
        return self.returns.copy(), np.isnan(self.returns)


def _canon(rec: dict[str, Any]) -> str:
    return json.dumps(to_jsonable({k: rec[k] for k in ("mean_return", "returns", "mu", "sigma",
                                                       "diverged")}))


def trial_state(trial: Any) -> dict[str, Any]:
    """What the manifest records of a trial: enough to check a replay bit for bit."""
    m = trial.method
    return to_jsonable({"index": trial.index, "iteration": trial.iteration,
                        "diverged": bool(trial.diverged), "nonfinite_at": trial.nonfinite_at,
                        "first_mean": trial.first_mean, "mean": m.mean, "sigma": m.sigma,
                        "rng": m.rng.bit_generator.state})


def _written_by(folder: Path) -> str:
    """The robolearn version named in a folder's ``config.json`` (read as JSON only)."""
    try:
        v = read_json(folder / CONFIG).get("robolearn_version")
    except (OSError, ValueError, AttributeError):
        v = None
    return str(v)[:40] if isinstance(v, str) else "of an unknown version"


def _read_manifest(path: Path, folder: Path) -> dict[str, Any]:
    """The parsed, type-checked manifest; anything else is one :class:`DataFormatError`."""
    try:
        data = read_json(path)
    except DataFormatError as exc:
        raise DataFormatError(path, f"corrupt manifest ({str(exc).split(': ', 1)[-1]})", line=exc.line,
                              column=exc.column) from None
    if not isinstance(data, dict) or data.get("format") != _FORMAT:
        raise DataFormatError(path, "not a robolearn run-folder manifest")
    if data.get("version") != CHECKPOINT_VERSION:
        raise DataFormatError(path, f"a run folder of robolearn {_written_by(folder)} (format "
                              f"{str(data.get('version'))[:20]}); this version reads format "
                              f"{CHECKPOINT_VERSION}: start the run afresh in another folder")
    it, el, files = data.get("iteration"), data.get("elapsed"), data.get("files")
    ok = (isinstance(it, int) and not isinstance(it, bool) and it >= 0
          and isinstance(el, int | float) and not isinstance(el, bool) and math.isfinite(el)
          and el >= 0 and isinstance(files, dict)
          and all(isinstance(k, str) and isinstance(v, str) for k, v in files.items())
          and isinstance(data.get("config_sha256"), str)
          and (data.get("trials") is None or isinstance(data.get("trials"), list)))
    if not ok:
        raise DataFormatError(path, "inconsistent manifest (iteration, elapsed time or files)")
    data["elapsed"] = float(el)  # type: ignore[arg-type]  # a finite number (checked above)
    return data


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """An ``.npz`` whose bytes depend only on the arrays.

    ``numpy.savez`` stamps every member with the current time, so two runs with the
    same numbers would differ in bytes; here every member has the zip epoch.
    """
    import zipfile

    bio = io.BytesIO()
    with zipfile.ZipFile(bio, "w", compression=zipfile.ZIP_STORED) as zf:
        for key, value in arrays.items():
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            with zf.open(info, "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, np.asanyarray(value), allow_pickle=False)
    return bio.getvalue()


def _replace_quickly(path: Path, data: bytes) -> None:
    """Atomic (temporary file + rename) but not fsynced: for the iteration logs.

    A killed process never leaves a partial log; after an OS crash a log may be lost,
    and resume then names it. The checkpoint written after the logs is fsynced
    (:func:`robolearn.io.atomic_write_bytes`). Skipping the per-log fsync saves ~8 ms
    per iteration and configuration on a busy disk (600 logs in the course set).
    """
    from robolearn.io import temporary_name

    path.parent.mkdir(parents=True, exist_ok=True)
    check_writable_file(path)
    tmp = temporary_name(path)
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o666)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _fast_json(value: Any) -> Any:
    """JSON-able value; finite arrays skip the element-wise walk of ``to_jsonable``."""
    if isinstance(value, np.ndarray) and np.all(np.isfinite(value)):
        return value.tolist()
    return to_jsonable(value)


def load_run(run_dir: str | os.PathLike) -> dict[str, Any]:
    """Load a finished run: ``{"config", "summary", "arrays"}``.

    ``summary.json`` and ``results.npz`` are verified against the manifest first (a
    corrupt, edited or foreign file is refused naming it); no array may hold objects.
    """
    run_dir = input_path(run_dir, "run_dir", must_exist=False)
    summary_path = run_dir / SUMMARY
    if not run_dir.exists():
        raise MissingFileError(run_dir, "no such run folder")
    RunDir(run_dir).refuse_legacy()
    manifest = run_dir / MANIFEST
    if not summary_path.is_file() or not manifest.is_file():
        raise ParameterError("run_dir", f"{run_dir}: no {SUMMARY} and {MANIFEST} (not a finished "
                             "run directory)")
    files = _read_manifest(manifest, run_dir)["files"]
    if RESULTS not in files or SUMMARY not in files:
        raise DataFormatError(manifest, "the run did not finish (no results committed)")
    verify(run_dir, {SUMMARY: files[SUMMARY], RESULTS: files[RESULTS]}, manifest)
    try:
        summary = read_json(summary_path)
    except DataFormatError as exc:
        raise DataFormatError(summary_path, f"corrupt summary ({str(exc).split(': ', 1)[-1]})") from None
    if not isinstance(summary, dict) or not isinstance(summary.get("config"), dict):
        raise DataFormatError(summary_path, "not a run summary (no 'config')")
    try:
        RunConfig.from_dict(summary["config"])
    except ParameterError as exc:
        raise DataFormatError(summary_path, f"not a run configuration: {exc}") from None
    results = run_dir / RESULTS
    try:
        with np.load(results, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise DataFormatError(results, "missing (the run did not finish)") from None
    except Exception as exc:
        raise DataFormatError(results, f"corrupt results ({type(exc).__name__})") from None
    if "mean_returns" not in arrays or arrays["mean_returns"].ndim != 2:
        raise DataFormatError(results, "no (trials, iterations) 'mean_returns' array")
    return {"config": summary["config"], "summary": summary, "arrays": arrays}
