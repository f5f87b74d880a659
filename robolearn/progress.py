"""Progress bars on stderr that switch themselves off when nobody watches."""

from __future__ import annotations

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
