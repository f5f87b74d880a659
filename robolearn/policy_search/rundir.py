"""The run directory of one policy-search experiment: its files, lock and checks.

Files
-----
``config.json``
    the configuration (:meth:`RunConfig.to_dict`, plus ``robolearn_version``).
``log/iter_0001.json`` ...
    per iteration and trial: mean return, per-episode returns, mu and sigma of the
    distribution that generated the episodes, divergence flag.
``checkpoint.pkl``
    pickled state of every trial after the last finished iteration, with the SHA-256
    of the configuration (:meth:`RunConfig.digest`): a checkpoint from another run or
    a hand-edited ``config.json`` is refused on resume.
``results.npz``, ``summary.json``
    the arrays and the summary when the run finishes.
``.lock``
    held (``fcntl.flock``, exclusive) by the process running the experiment, so two
    runs into one folder cannot interleave: the second fails at once.

Every file is written atomically (temporary ``.NAME.<hex>.tmp`` + rename). Temporary
files a killed run left behind are removed when the folder is next opened (the lock
guarantees no one else is writing them).
"""

from __future__ import annotations

import io
import json
import os
import pickle
from pathlib import Path
from typing import Any

import numpy as np

from robolearn import __version__
from robolearn.errors import DataFormatError, ParameterError
from robolearn.io import atomic_write_bytes, from_json_number, to_jsonable, write_json
from robolearn.policy_search.config import RunConfig
from robolearn.policy_search.trial import Trial

CHECKPOINT = "checkpoint.pkl"
CONFIG = "config.json"
SUMMARY = "summary.json"
RESULTS = "results.npz"
LOG_DIR = "log"
LOCK = ".lock"
CHECKPOINT_VERSION = 2


def read_config(path: Path) -> RunConfig:
    """The :class:`RunConfig` stored in ``config.json``; a bad file is a :class:`DataFormatError`."""
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise DataFormatError(path, "not a UTF-8 JSON file") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataFormatError(path, f"invalid JSON: {exc.msg}", line=exc.lineno,
                              column=exc.colno) from None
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
        self.path = Path(path)
        self._lock_fd: int | None = None

    # ------------------------------------------------------------ paths
    @property
    def config_path(self) -> Path:
        return self.path / CONFIG

    @property
    def checkpoint_path(self) -> Path:
        return self.path / CHECKPOINT

    def iteration_path(self, it: int) -> Path:
        """Log file of iteration ``it`` (0-based)."""
        return self.path / LOG_DIR / f"iter_{it + 1:04d}.json"

    # ------------------------------------------------------------ lock
    def check_writable(self) -> None:
        """Refuse an output path that cannot be a run folder (before anything is written)."""
        p = self.path
        if str(p) in ("", "."):
            raise ParameterError("out", f"{str(p)!r} is not a run folder; name a new directory")
        if p.exists() and not p.is_dir():
            raise ParameterError("out", f"{p} exists and is not a directory")
        for parent in p.parents:
            if parent.exists():
                if not parent.is_dir():
                    raise ParameterError("out", f"{p}: {parent} is not a directory")
                if not os.access(parent, os.W_OK | os.X_OK) and not p.exists():
                    raise ParameterError("out", f"{p}: {parent} is not writable")
                break

    def acquire(self) -> RunDir:
        """Create the folder and take its exclusive lock; fail at once if another run holds it."""
        import fcntl

        self.check_writable()
        self.path.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path / LOCK, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise ParameterError(
                "out", f"{self.path} is in use by another 'search run' (pid "
                f"{self._holder()}); wait for it or choose another directory") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._lock_fd = fd
        self.clean_temporaries()
        return self

    def _holder(self) -> str:
        try:
            return (self.path / LOCK).read_text().strip() or "unknown"
        except OSError:  # pragma: no cover - racing with the holder
            return "unknown"

    def release(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # closing the descriptor drops the flock
            self._lock_fd = None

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
        return self.config_path.exists()

    def write_config(self, config: RunConfig) -> None:
        write_json(self.config_path, config.to_dict() | {"robolearn_version": __version__})

    def stored_config(self) -> RunConfig:
        if not self.config_path.is_file():
            raise ParameterError("resume", f"{self.path}: no {CONFIG} to resume")
        return read_config(self.config_path)

    def write_iteration(self, it: int, records: list[dict[str, Any]]) -> None:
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
        _replace_quickly(self.iteration_path(it), (text + "\n").encode())

    def save_checkpoint(self, config: RunConfig, state: dict[str, Any]) -> None:
        payload = {"version": CHECKPOINT_VERSION, "config_sha256": config.digest()} | state
        atomic_write_bytes(self.checkpoint_path, pickle.dumps(payload))

    def load_checkpoint(self, config: RunConfig) -> dict[str, Any] | None:
        """The stored state, or None without a checkpoint; corrupt or foreign ones are refused."""
        path = self.checkpoint_path
        if not path.exists():
            return None
        data = path.read_bytes()
        try:
            state = pickle.loads(data)
        except Exception as exc:
            why = "empty file" if not data else f"{type(exc).__name__}"
            raise DataFormatError(path, f"corrupt checkpoint ({why}); delete the run folder "
                                  "or start a fresh run elsewhere") from None
        if not isinstance(state, dict) or state.get("version") != CHECKPOINT_VERSION:
            raise DataFormatError(path, "not a checkpoint of this robolearn version")
        if state.get("config_sha256") != config.digest():
            raise DataFormatError(path, f"belongs to another configuration than {CONFIG} "
                                  "(copied from another run, or config.json was edited)")
        trials = state.get("trials")
        it = state.get("iteration")
        ok = (isinstance(trials, list) and len(trials) == config.trials
              and all(isinstance(t, Trial) for t in trials)
              and isinstance(it, int) and 0 <= it <= config.iterations)
        if not ok:
            raise DataFormatError(path, "inconsistent checkpoint (trials or iteration)")
        return state

    def load_iterations(self, upto: int, trials: int) -> list[list[dict[str, Any]]]:
        out = []
        for it in range(upto):
            path = self.iteration_path(it)
            try:
                data = json.loads(path.read_text(encoding="utf-8"))
                recs = []
                for r in data["trials"][:trials]:
                    recs.append({
                        "mean_return": from_json_number(r["mean_return"]),
                        "returns": np.array([from_json_number(v) for v in r["returns"]]),
                        "mu": np.array([from_json_number(v) for v in r["mu"]]),
                        "sigma": np.array([from_json_number(v) for v in r["sigma"]]),
                        "diverged": bool(r["diverged"]),
                    })
                if len(recs) != trials:
                    raise ValueError(f"{len(recs)} trials")
            except FileNotFoundError:
                raise DataFormatError(path, "missing iteration log (the checkpoint is ahead of "
                                      "the log)") from None
            except (ValueError, KeyError, TypeError, UnicodeDecodeError) as exc:
                raise DataFormatError(path, f"corrupt iteration log ({exc})") from None
            out.append(recs)
        return out

    def write_results(self, summary: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        atomic_write_bytes(self.path / RESULTS, npz_bytes(arrays))
        write_json(self.path / SUMMARY, summary)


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
    import uuid

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{uuid.uuid4().hex}.tmp"
    try:
        with open(tmp, "wb") as fh:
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
    """Load a finished run: ``{"config", "summary", "arrays"}`` (corrupt files refused)."""
    run_dir = Path(run_dir)
    summary_path = run_dir / SUMMARY
    if not summary_path.is_file():
        raise ParameterError("run_dir", f"{run_dir}: no {SUMMARY} (not a finished run directory)")
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DataFormatError(summary_path, f"corrupt summary ({exc})") from None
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
