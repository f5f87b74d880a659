"""Saving figures the way every robolearn plot is saved: PNG (150 dpi) and PDF, atomically.

Library plots build :class:`matplotlib.figure.Figure` objects with :func:`new_figure`
(no pyplot, so no backend is selected: the CLI or a notebook chooses one) and save
them with :func:`save_figure`.
"""

from __future__ import annotations

import io
import os
import sys
from pathlib import Path

from matplotlib.figure import Figure

from robolearn.io import atomic_write_bytes

__all__ = ["DPI", "new_figure", "save_figure"]

DPI = 150


def new_figure(figsize: tuple[float, float] = (6.4, 4.8), **kwargs) -> Figure:
    """A figure not registered with pyplot (library code never selects a backend)."""
    return Figure(figsize=figsize, **kwargs)


def save_figure(fig: Figure, path: str | os.PathLike) -> list[Path]:
    """Write ``fig`` as ``path.png`` and ``path.pdf`` (a ``.png``/``.pdf`` suffix is replaced).

    Both files are written atomically (no half-written figure survives an
    interruption) with a tight bounding box; a pyplot-managed figure is closed.
    Returns ``[png, pdf]``.
    """
    path = Path(path)
    stem = path.with_suffix("") if path.suffix.lower() in (".png", ".pdf") else path
    out = []
    for ext in ("png", "pdf"):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=DPI, bbox_inches="tight")
        target = stem.with_name(f"{stem.name}.{ext}")
        atomic_write_bytes(target, buf.getvalue())
        out.append(target)
    if "matplotlib.pyplot" in sys.modules:  # figures made with pyplot stay open otherwise
        sys.modules["matplotlib.pyplot"].close(fig)
    return out
