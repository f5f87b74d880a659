"""Dask faults bounded in time (issue 31 item 4), on loopback servers only.

A server that accepts and never answers, an HTTP server, a closed port and an
unconfigured ``tls://`` address are each one error within the connect bound; losing the
only worker while its task runs ends in one line after ``worker_timeout``. Every loop
here is bounded and every server listens on 127.0.0.1.
"""

from __future__ import annotations

import http.server
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import robolearn.policy_search.executor as executor_module
from robolearn.errors import ParameterError, SimulationError
from robolearn.policy_search.executor import Executor
from tests.adversarial._harness import REPO, assert_refused, run_cli

ENV = dict(os.environ, PYTHONPATH=str(REPO))
BOUND = 2.0  # the connect bound for these tests (10 s by default)
LIMIT = BOUND + 15  # plus the join margin and a loaded machine


@pytest.fixture(autouse=True)
def _short_connect_bound(monkeypatch):
    monkeypatch.setattr(executor_module, "CONNECT_TIMEOUT", BOUND)


@pytest.fixture
def silent_port():
    """A TCP server on 127.0.0.1 that accepts every connection and never sends a byte."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(16)
    srv.settimeout(0.2)
    conns, stop = [], threading.Event()

    def serve():
        while not stop.is_set():
            try:
                conns.append(srv.accept()[0])
            except OSError:
                continue

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    yield srv.getsockname()[1]
    stop.set()
    t.join(5)
    for c in conns:
        c.close()
    srv.close()


@pytest.fixture
def http_port():
    class Quiet(http.server.BaseHTTPRequestHandler):
        def log_message(self, *args):
            pass

    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    srv.daemon_threads = True  # a handler waiting on an idle connection never blocks shutdown
    srv.block_on_close = False
    t = threading.Thread(target=srv.serve_forever, daemon=True)
    t.start()
    yield srv.server_address[1]
    srv.shutdown()
    srv.server_close()
    t.join(5)


def _refused_in_time(address: str, *needles: str) -> None:
    t = time.monotonic()
    with pytest.raises(ParameterError, match="^scheduler: ") as exc:
        Executor(scheduler=address)
    assert time.monotonic() - t < LIMIT
    for n in needles:
        assert n in str(exc.value)


def test_a_server_that_never_answers_is_one_error_in_time(silent_port, tmp_path):
    t = time.monotonic()
    o = run_cli(["search", "run", "--out", str(tmp_path / "r"), "--trials", "1", "--iterations", "1",
                 "--scheduler", f"tcp://127.0.0.1:{silent_port}"], tmp_path, timeout=LIMIT + 10)
    assert_refused(o, "scheduler", "no Dask handshake")
    assert time.monotonic() - t < LIMIT + 10


def test_an_http_server_is_not_a_scheduler(http_port):
    _refused_in_time(f"tcp://127.0.0.1:{http_port}", f"127.0.0.1:{http_port}")


def test_a_closed_port_and_unconfigured_tls_are_one_error():
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()  # nothing listens there now
    _refused_in_time(f"tcp://127.0.0.1:{port}", "cannot connect")
    t = time.monotonic()
    _refused_in_time("tls://127.0.0.1:18786", "TLS needs the client's certificates",
                     "DASK_DISTRIBUTED__COMM__TLS__CA_FILE")
    assert time.monotonic() - t < 2  # refused before any connection


def _start(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", *args], env=ENV, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def test_losing_the_only_worker_mid_task_ends_in_one_error(tmp_path):
    sf = tmp_path / "scheduler.json"
    procs = [_start(["distributed.cli.dask_scheduler", "--scheduler-file", str(sf), "--port", "0",
                     "--host", "127.0.0.1", "--no-dashboard"])]
    try:
        deadline = time.monotonic() + 60
        while not sf.exists():
            assert time.monotonic() < deadline
            time.sleep(0.1)
        time.sleep(0.3)
        address = json.loads(sf.read_text())["address"]
        worker = _start(["distributed.cli.dask_worker", "--scheduler-file", str(sf), "--nthreads", "1",
                         "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"])
        procs.append(worker)
        with Executor(scheduler=address, worker_timeout=2) as ex:
            deadline = time.monotonic() + 60
            while not ex.client.scheduler_info(n_workers=-1).get("workers"):
                assert time.monotonic() < deadline
                time.sleep(0.1)
            assert ex.map(abs, [-1, -2]) == [1, 2]
            killer = threading.Timer(1.0, worker.send_signal, (signal.SIGKILL,))
            killer.start()
            t = time.monotonic()
            with pytest.raises(SimulationError, match="no Dask worker for 2 s"):
                ex.map(time.sleep, [5.0, 5.0])  # the worker dies while it sleeps
            assert time.monotonic() - t < 30
            killer.join()
    finally:
        for p in procs:
            p.kill()
            p.wait()


def test_the_executor_module_documents_the_tls_options():
    text = Path(executor_module.__file__).read_text()
    assert "distributed.comm.tls.ca-file" in executor_module.__doc__
    assert "DASK_DISTRIBUTED__COMM__TLS__CA_FILE" in text


def test_sigterm_during_a_dask_run_prints_one_line(tmp_path):
    sf = tmp_path / "scheduler.json"
    procs = [_start(["distributed.cli.dask_scheduler", "--scheduler-file", str(sf), "--port", "0",
                     "--host", "127.0.0.1", "--no-dashboard"])]
    try:
        deadline = time.monotonic() + 60
        while not sf.exists():
            assert time.monotonic() < deadline
            time.sleep(0.1)
        time.sleep(0.3)
        address = json.loads(sf.read_text())["address"]
        procs.append(_start(["distributed.cli.dask_worker", "--scheduler-file", str(sf), "--nthreads", "1",
                             "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"]))
        out = tmp_path / "run"
        run = subprocess.Popen([sys.executable, "-m", "robolearn", "search", "run", "--out", str(out),
                                "--trials", "2", "--iterations", "5000", "--samples", "4", "-q",
                                "--scheduler", address], env=ENV, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
        procs.append(run)
        deadline = time.monotonic() + 90
        while not (out / "log" / "iter_0002.json").exists():  # the run is in its Dask loop
            assert run.poll() is None and time.monotonic() < deadline, run.stderr.read() if run.poll() else ""
            time.sleep(0.2)
        run.send_signal(signal.SIGTERM)
        err = run.communicate(timeout=60)[1]
        assert run.returncode == 130 and err == "error: interrupted\n", err
    finally:
        for p in procs:
            p.kill()
            p.wait()
