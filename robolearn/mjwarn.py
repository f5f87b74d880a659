"""Collect MuJoCo's warnings instead of letting them reach stderr and ``MUJOCO_LOG.TXT``.

MuJoCo reports an unstable simulation ("Nan, Inf or huge value in QACC ...") by
printing to stderr and appending to ``MUJOCO_LOG.TXT`` in the working directory.
robolearn flags divergence itself (``diverged`` in the results, or a
:class:`~robolearn.errors.SimulationError`), so inside its batched calls the
messages are collected and handed to the caller, and the previous handler is
restored afterwards.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

import mujoco

__all__ = ["captured_warnings"]

_LOCK = threading.RLock()  # the handler is process-global


@contextmanager
def captured_warnings() -> Iterator[list[str]]:
    """Route MuJoCo warnings into the yielded list for the duration of the block."""
    messages: list[str] = []
    with _LOCK:
        previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(messages.append)
        try:
            yield messages
        finally:
            mujoco.set_mju_user_warning(previous)
