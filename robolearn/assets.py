"""Locate the MJCF models shipped with robolearn.

The files live in the repository's top-level ``models/`` directory. A built
wheel carries them as ``robolearn/models`` (hatch ``force-include``); an
editable install or a source checkout finds them next to the package.
"""

from __future__ import annotations

from pathlib import Path

from robolearn.errors import ModelError

_PACKAGE_DIR = Path(__file__).resolve().parent


def models_dir() -> Path:
    """Return the directory holding the shipped MJCF files."""
    inside = _PACKAGE_DIR / "models"  # wheel layout
    if inside.is_dir():
        return inside
    source = _PACKAGE_DIR.parent / "models"  # checkout / editable install
    if source.is_dir():
        return source
    raise ModelError(f"robolearn's MJCF models were not found (looked in {inside} and {source})")


def model_path(name: str) -> Path:
    """Path of a shipped model, by file name (``"spinbot.xml"``) or stem (``"spinbot"``)."""
    fname = name if name.endswith(".xml") else f"{name}.xml"
    path = models_dir() / fname
    if not path.is_file():
        available = ", ".join(sorted(p.stem for p in models_dir().glob("*.xml")))
        raise ModelError(f"no shipped model {name!r} (available: {available})")
    return path
