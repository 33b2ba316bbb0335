"""Small file helpers shared by every writer in ``ems``: writes are atomic."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import EmsError


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write to a temporary file beside ``path`` and rename it over ``path``.

    A reader never sees a half-written file, and an interrupted write leaves the old file.
    """
    path = Path(path)
    if path.exists() and path.is_dir():
        raise EmsError(f"{path} is a directory; give a file name to write to.")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise EmsError(f"cannot write {path}: the folder {parent} does not exist; create it first.")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=parent)
    except OSError as e:
        raise EmsError(f"cannot write {path}: {e.strerror}; choose a folder you can write to.") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
