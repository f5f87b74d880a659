"""Locate the MJCF models shipped with robolearn.

The files live in the repository's top-level ``models/`` directory. A built
wheel carries them as ``robolearn/models`` (hatch ``force-include``); an
editable install or a source checkout finds them next to the package.

Third-party robots (MuJoCo Menagerie, each with its license) sit under
``models/menagerie/<robot>/``; they are found by the short name
``"menagerie/<file stem>"``, e.g. ``model_path("menagerie/panda")``.
"""

from __future__ import annotations

from pathlib import Path

from robolearn.errors import ModelError

__all__ = ["available_models", "model_path", "models_dir"]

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


def _short_name(path: Path, root: Path) -> str:
    rel = path.relative_to(root)
    return rel.stem if len(rel.parts) == 1 else f"{rel.parts[0]}/{rel.stem}"


def available_models() -> list[str]:
    """Names :func:`model_path` accepts: ``"spinbot"``, ..., ``"menagerie/panda"``, ..."""
    root = models_dir()
    return sorted(_short_name(p, root) for p in root.rglob("*.xml"))


def model_path(name: str) -> Path:
    """Path of a shipped model by file name (``"spinbot.xml"``), stem (``"spinbot"``) or, for the
    third-party robots, ``"menagerie/<stem>"`` (e.g. ``"menagerie/ur5e"``)."""
    root = models_dir()
    fname = name if name.endswith(".xml") else f"{name}.xml"
    path = root / fname
    if path.is_file():
        return path
    folder, _, stem = fname.rpartition("/")
    if folder and (root / folder).is_dir() and ".." not in Path(folder).parts:
        hits = sorted((root / folder).rglob(stem))
        if len(hits) == 1:
            return hits[0]
    raise ModelError(f"no shipped model {name!r} (available: {', '.join(available_models())})")
