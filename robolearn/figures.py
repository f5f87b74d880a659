"""Saving figures the way every robolearn plot is saved: PNG (150 dpi) and PDF, atomically."""

from __future__ import annotations

import io
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from robolearn.io import atomic_write_bytes

DPI = 150


def save_figure(fig: plt.Figure, path: str | os.PathLike) -> list[Path]:
    """Write ``fig`` as ``path.png`` and ``path.pdf`` (a ``.png``/``.pdf`` suffix is replaced).

    Both files are written atomically (no half-written figure survives an
    interruption) with a tight bounding box; the figure is closed. Returns
    ``[png, pdf]``.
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
    plt.close(fig)
    return out
