"""Progress bars on stderr that switch themselves off when nobody watches."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

from tqdm.auto import tqdm

__all__ = ["bar", "enabled", "progress", "set_quiet"]

T = TypeVar("T")

_QUIET = False


def set_quiet(quiet: bool) -> None:
    """Globally silence progress bars (the CLI's ``--quiet``)."""
    global _QUIET
    _QUIET = bool(quiet)


def enabled() -> bool:
    """True when bars should be drawn: stderr is a terminal and not ``--quiet``."""
    return not _QUIET and sys.stderr.isatty()


def progress(iterable: Iterable[T], *, desc: str = "", total: int | None = None) -> Iterator[T]:
    """Wrap ``iterable`` in a tqdm bar on stderr, or pass it through unchanged."""
    if not enabled():
        yield from iterable
        return
    yield from tqdm(iterable, desc=desc, total=total, file=sys.stderr, leave=False)


def bar(total: int, desc: str = ""):
    """A manual tqdm bar (``update(n)``, ``close()``), disabled when not :func:`enabled`."""
    return tqdm(total=total, desc=desc, file=sys.stderr, leave=False, disable=not enabled())


#: Seconds between two redraws of a :func:`ticker` line (the report promises one every 10 s).
TICK_SECONDS = 1.0


class _Ticker:
    """The body of :func:`ticker`: a bar without a total that a thread redraws."""

    def __init__(self, desc: str, interval: float) -> None:
        import threading

        self.bar = tqdm(total=None, desc=desc, file=sys.stderr, leave=False,
                        bar_format="{desc}: {elapsed} elapsed", disable=not enabled())
        self._stop = threading.Event()
        self._thread = None
        if not self.bar.disable:
            self._thread = threading.Thread(target=self._run, args=(interval,), daemon=True)
            self._thread.start()

    def _run(self, interval: float) -> None:
        while not self._stop.wait(interval):
            self.bar.refresh()  # tqdm takes its own lock: inner bars may draw meanwhile

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self.bar.close()


@contextlib.contextmanager
def ticker(desc: str, interval: float = TICK_SECONDS) -> Iterator[_Ticker]:
    """A line ``desc: 00:35 elapsed`` on stderr, redrawn every ``interval`` seconds.

    For a long step whose own loops are coarse (a report part): the user sees it is
    alive between the bars of its loops, which draw below it. Disabled, like every bar,
    when stderr is not a terminal or under ``--quiet``.
    """
    body = _Ticker(desc, float(interval))
    try:
        yield body
    finally:
        body.close()
