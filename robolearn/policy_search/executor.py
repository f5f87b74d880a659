"""Where the groups of trials run: in this process, a local process pool, or Dask.

The runner evaluates all episodes of an iteration in one batched call when it runs
serially (the throwing environment is multi-threaded itself), so a pool or a cluster
pays only when one call does not fit one machine: many trials, or the physical
profile's sweeps. Each executor maps a picklable task over byte payloads.

Faults
------
- Local workers watch their parent (a daemon thread polling ``os.getppid``) and exit
  when it dies, so a SIGKILLed ``search run`` leaves no orphans. They ignore Ctrl-C;
  the CLI turns Ctrl-C and SIGTERM into one ``error: interrupted`` line after the
  pool has shut down (no worker traceback, no leaked semaphores).
- Dask: the scheduler address is checked before anything is written; losing the
  scheduler, or every worker for ``worker_timeout`` seconds, raises
  :class:`~robolearn.errors.SimulationError` with a one-line message. The run folder
  holds the last checkpoint and resumes with ``--resume``.
- Every wait is bounded: the connection *and* the handshake (:data:`CONNECT_TIMEOUT`
  seconds: a server that accepts and never answers, or one that is not a Dask scheduler,
  is one error), and the collection of each result (a worker lost after its task
  finished is detected by the same no-worker watchdog; the scheduler resubmits the
  task to another worker when there is one).
- ``tls://`` (and ``wss://``) use distributed's security configuration: the dask config
  keys ``distributed.comm.tls.ca-file``, ``distributed.comm.tls.client.cert`` and
  ``distributed.comm.tls.client.key`` (environment variables
  ``DASK_DISTRIBUTED__COMM__TLS__CA_FILE``, ``..._CLIENT__CERT``, ``..._CLIENT__KEY``).
  Without them the address is one error saying so.
"""

from __future__ import annotations

import os
import re
import signal
import threading
import time
from collections.abc import Callable
from multiprocessing.context import SpawnContext, SpawnProcess
from typing import Any

from robolearn import validate
from robolearn.errors import ParameterError, SimulationError

__all__ = ["MAX_WORKERS", "MAX_WORKER_TIMEOUT", "Executor", "check_scheduler_address"]

_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
_HOST = re.compile(r"^(?=.{1,253}$)[A-Za-z0-9]([A-Za-z0-9-]{0,62})?(\.[A-Za-z0-9]([A-Za-z0-9-]{0,62})?)*\.?$")
#: Most local worker processes (``--workers``): more than any machine has cores.
MAX_WORKERS = 256
#: Longest wait without any Dask worker (``--worker-timeout``), in seconds: one day.
MAX_WORKER_TIMEOUT = 86_400.0
#: Seconds to connect to a Dask scheduler and finish its handshake.
CONNECT_TIMEOUT = 10.0
_TLS_KEYS = ("distributed.comm.tls.ca-file", "distributed.comm.tls.client.cert",
             "distributed.comm.tls.client.key")


def _tls_configured() -> bool:
    import dask

    return all(dask.config.get(k, None) for k in _TLS_KEYS)


def _connect(address: str, timeout: float):
    """A :class:`distributed.Client` of ``address``, or ParameterError within ``timeout`` s.

    distributed's own ``timeout`` covers the TCP connection, not the handshake after it: a
    server that accepts and never answers hung the run. The client is built in a daemon
    thread, and the wait for it is bounded here.
    """
    from distributed import Client

    box: dict[str, Any] = {}

    def build() -> None:
        try:
            box["client"] = Client(address, timeout=f"{timeout:g}s")
        except BaseException as exc:  # reported by the caller
            box["error"] = exc

    thread = threading.Thread(target=build, daemon=True, name="robolearn-dask-connect")
    thread.start()
    thread.join(timeout + 2.0)
    if thread.is_alive():
        raise ParameterError("scheduler", f"cannot connect to {address} (no Dask handshake within "
                             f"{timeout:g} s: is it a Dask scheduler?)")
    exc = box.get("error")
    if exc is None:
        return box["client"]
    if isinstance(exc, KeyboardInterrupt):
        raise exc
    why = (str(exc).strip().splitlines() or [type(exc).__name__])[0][:200]
    if isinstance(exc, TypeError) and "ssl" in why.lower():
        why = "TLS needs a certificate configuration"
    raise ParameterError("scheduler", f"cannot connect to {address} ({why})")


def check_scheduler_address(address: str) -> str:
    """Parse and check a Dask scheduler address, ``SCHEME://HOST:PORT``.

    The scheme is one of tcp, tls, ws, wss, ucx; the host a name, an IPv4 address or a
    bracketed IPv6 one; the port an integer in 1..65535. Anything else is a
    :class:`ParameterError` naming the address, before any connection or file.
    """
    import ipaddress

    def bad(why: str) -> ParameterError:
        shown = address if len(address) <= 80 else address[:77] + "..."
        return ParameterError("scheduler", f"{shown!r} is not a Dask scheduler address ({why}); "
                              "expected tcp://HOST:PORT")

    if not isinstance(address, str):
        raise ParameterError("scheduler", f"must be a string, got {type(address).__name__}")
    scheme, sep, rest = address.partition("://")
    if not sep or scheme not in _SCHEMES:
        raise bad(f"scheme must be one of {', '.join(_SCHEMES)}")
    rest = rest.removesuffix("/")
    port: str | None
    if rest.startswith("["):
        host, close, port = rest[1:].partition("]")
        if not close:
            raise bad("unclosed [")
        try:
            ipaddress.IPv6Address(host)
        except ValueError:
            raise bad(f"{host!r} is not an IPv6 address") from None
        port = port.removeprefix(":") if port.startswith(":") else (None if not port else "x")
    else:
        host, colon, port = rest.rpartition(":")
        if not colon:
            host, port = rest, None
        if not _HOST.match(host or "-"):
            raise bad(f"{host[:40]!r} is not a host name or address")
    if port is not None:
        if not (port.isascii() and port.isdigit()) or not 1 <= int(port) <= 65535:
            raise bad(f"port {port!r} is not an integer in 1..65535")
    elif scheme == "tcp":
        raise bad("no port")
    return address


def _watch_parent(parent: int, period: float = 0.5) -> None:
    while True:
        time.sleep(period)
        if os.getppid() != parent:
            os._exit(1)


def _worker_init(parent: int) -> None:
    """Pool initializer: die with the parent (a killed parent would otherwise orphan us).

    Ctrl-C reaches every process of the terminal's group: a worker ignores it (no
    worker traceback), and the parent, which owns the run folder, stops the pool.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True,
                     name="robolearn-parent-watch").start()


class _QuietProcess(SpawnProcess):
    """A spawned worker that starts with SIGINT ignored.

    The pool starts a worker when a task needs one, so a Ctrl-C could reach a worker still
    importing, before :func:`_worker_init` runs, and it printed a traceback. A process
    started while its parent ignores SIGINT starts ignoring it (Python keeps an inherited
    ``SIG_IGN``), so the parent ignores it only while it starts one.
    """

    def start(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return super().start()  # signal dispositions are the main thread's to change
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            return super().start()
        finally:
            signal.signal(signal.SIGINT, previous)


class _QuietSpawnContext(SpawnContext):
    Process = _QuietProcess


def _quiet_spawn_context() -> _QuietSpawnContext:
    """The ``spawn`` context whose workers start with SIGINT ignored (:class:`_QuietProcess`)."""
    return _QuietSpawnContext()


def _mute_distributed() -> list[tuple[Any, int]]:
    """Silence distributed's own logging while we hold a client; return what to restore.

    A lost scheduler makes distributed log dozens of traceback lines per reconnection
    attempt; the failure reaches the user as one error of ours instead. Records
    propagate to the handlers of the ``distributed`` logger whatever the ancestors'
    levels, so the loggers *and* those handlers are raised.
    """
    import logging

    saved: list[tuple[Any, int]] = []
    # asyncio: a task of the client's loop killed by SIGTERM logs "Task exception was never
    # retrieved" with its traceback
    names = ["distributed", "asyncio"] + [n for n in logging.root.manager.loggerDict
                                          if n.startswith("distributed.")]
    for name in names:
        lg = logging.getLogger(name)
        saved.append((lg, lg.level))
        lg.setLevel(logging.CRITICAL + 1)
        for h in lg.handlers:
            saved.append((h, h.level))
            h.setLevel(logging.CRITICAL + 1)
    return saved


class Executor:
    """Serial, local process pool, or Dask client: ``map(func, payloads) -> results``.

    Parameters
    ----------
    workers : int
        Local worker processes; 1 runs in this process.
    scheduler : str, optional
        Dask scheduler address; overrides ``workers``.
    worker_timeout : float
        Seconds a Dask run may go without any worker before it fails.
    """

    def __init__(self, workers: int = 1, scheduler: str | None = None, *,
                 worker_timeout: float = 60.0) -> None:
        from robolearn import validate

        workers = validate.positive_int("workers", workers, maximum=MAX_WORKERS)
        validate.positive("worker_timeout", worker_timeout, maximum=MAX_WORKER_TIMEOUT)
        self.kind = "serial"
        self.pool = None
        self.client = None
        self.slots = 1
        self.worker_timeout = float(worker_timeout)
        if scheduler:
            check_scheduler_address(scheduler)
            if scheduler.startswith(("tls://", "wss://")) and not _tls_configured():
                raise ParameterError("scheduler", f"{scheduler}: TLS needs the client's certificates "
                                     "in the dask config (DASK_DISTRIBUTED__COMM__TLS__CA_FILE, "
                                     "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT and __CLIENT__KEY); "
                                     "or use tcp://")
            self._muted = _mute_distributed()
            try:
                self.client = _connect(scheduler, CONNECT_TIMEOUT)
            except BaseException:
                self.close()
                raise
            self.address = scheduler
            self.kind = "dask"
            self.slots = max(1, sum(self.client.nthreads().values()))
        elif workers > 1:
            from concurrent.futures import ProcessPoolExecutor

            self.kind = "pool"
            self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=_quiet_spawn_context(),
                                            initializer=_worker_init, initargs=(os.getpid(),))
            self.slots = workers

    def map(self, func: Callable[[bytes], bytes], payloads: list[bytes]) -> list[bytes]:
        """``[func(p) for p in payloads]`` on the workers (in order)."""
        validate.instance("func", func, Callable, "callable")
        validate.instance("payloads", payloads, list)
        if self.pool is not None:
            return list(self.pool.map(func, payloads))
        if self.client is not None:
            return self._dask_map(func, payloads)
        return [func(p) for p in payloads]

    def _dask_map(self, func: Callable[[bytes], bytes], payloads: list[bytes]) -> list[bytes]:
        assert self.client is not None  # map() calls this only with a client

        try:
            futures = [self.client.submit(func, p, pure=False) for p in payloads]
            results: list[bytes] = []
            no_worker_since: float | None = None
            for future in futures:  # each result with a bounded wait: no unbounded gather
                while True:
                    try:
                        results.append(future.result(timeout=1.0))
                        break
                    except TimeoutError:
                        pass
                    if self.client.status in ("closed", "closing", "closed-with-error"):
                        raise OSError("connection closed")
                    if self.client.scheduler_info(n_workers=-1).get("workers"):
                        no_worker_since = None
                    elif no_worker_since is None:
                        no_worker_since = time.monotonic()
                    elif time.monotonic() - no_worker_since > self.worker_timeout:
                        raise SimulationError(
                            f"scheduler {self.address}: no Dask worker for {self.worker_timeout:g} s; "
                            "the run folder holds the last checkpoint (--resume continues)")
            return results
        except SimulationError:
            raise
        except Exception as exc:
            raise SimulationError(
                f"scheduler {self.address}: lost the Dask cluster ({type(exc).__name__}); the run "
                "folder holds the last checkpoint (--resume continues)") from None

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(cancel_futures=True)
            self.pool = None
        if self.client is not None:
            try:
                self.client.close(timeout=5)
            except Exception:
                pass
            self.client = None
        if getattr(self, "_muted", None):
            import gc

            gc.collect()  # "Task exception was never retrieved" of the closed loop: while muted
        for obj, level in getattr(self, "_muted", []):
            obj.setLevel(level)
        self._muted = []

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
