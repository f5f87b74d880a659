"""Content hashes of the files a folder's reader trusts, and their verification.

A manifest maps relative paths (``"config.json"``, ``"log/iter_0001.json"``) to the
SHA-256 of their bytes. A reader verifies it before reading anything else: a flipped
byte, an edited number, a missing file or one copied from another folder is refused with
one :class:`~robolearn.errors.DataFormatError` naming the file, never read into numbers.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Mapping
from pathlib import Path

from robolearn.errors import DataFormatError

__all__ = ["digest", "file_digest", "verify"]


def digest(data: bytes) -> str:
    """SHA-256 of ``data``, as 64 hexadecimal digits."""
    return hashlib.sha256(data).hexdigest()


def file_digest(path: str | os.PathLike) -> str:
    """SHA-256 of the file at ``path``."""
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def verify(root: str | os.PathLike, files: Mapping[str, str], manifest: str | os.PathLike) -> None:
    """Check every file of ``files`` (relative to ``root``) against its hash.

    Raises
    ------
    DataFormatError
        Naming the first file that is missing, not a regular file or whose content
        differs from the hash recorded in ``manifest``.
    """
    root = Path(root)
    for rel, want in files.items():
        path = root / rel
        if not isinstance(want, str) or Path(rel).is_absolute() or ".." in Path(rel).parts:
            raise DataFormatError(manifest, f"malformed entry for {rel!r}")
        if not path.is_file() or path.is_symlink():
            raise DataFormatError(path, f"missing (listed in {Path(manifest).name})")
        if file_digest(path) != want:
            raise DataFormatError(path, f"content differs from {Path(manifest).name} (edited, "
                                  "corrupt or copied from another run)")
