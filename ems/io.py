"""Small file helpers shared by every writer in ``ems``: writes are atomic."""
from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from .errors import EmsError


def resolve_cache_dir(path: str | os.PathLike | None = None) -> Path:
    """The package's cache folder: ``path``, else ``$EMS_CACHE_DIR``, else ``$XDG_CACHE_HOME/ems`` or
    ``~/.cache/ems`` (prepared clips, text features)."""
    if path:
        return Path(path).expanduser()
    if os.environ.get("EMS_CACHE_DIR"):
        return Path(os.environ["EMS_CACHE_DIR"]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "ems"


def check_output_path(path, suffixes: tuple[str, ...] | None = None) -> Path:
    """Raise a clear :class:`EmsError` unless ``path`` names a file that can be written here:
    not a folder, ending in one of ``suffixes`` (lower case, with the dot), in an existing folder.
    Callers check before expensive work, so that a typo costs nothing."""
    path = Path(path)
    if str(path) in ("", "."):
        raise EmsError("no output file given")
    if path.is_dir():
        raise EmsError(f"{path} is a directory; give a file name to write to.")
    if suffixes and not any(path.name.lower().endswith(s) for s in suffixes):
        raise EmsError(f"cannot write {path}: the file name must end in {' or '.join(suffixes)}.")
    if not path.parent.is_dir():
        raise EmsError(f"cannot write {path}: the folder {path.parent} does not exist; create it first.")
    return path


@contextmanager
def atomic_output(path, suffixes: tuple[str, ...] | None = None) -> Iterator[Path]:
    """Yield a temporary file beside ``path``; on success rename it onto ``path``.

    A reader never sees a half-written file, and a failed write leaves the old file as it was
    and no temporary file behind.
    """
    path = check_output_path(path, suffixes)
    parent = path.parent
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=parent)
    except OSError as e:
        raise EmsError(f"cannot write {path}: {e.strerror}; choose a folder you can write to.") from None
    os.close(fd)
    tmp = Path(tmp)
    mask = os.umask(0)
    os.umask(mask)
    try:
        os.chmod(tmp, 0o666 & ~mask)  # mkstemp makes it private; give it a normal file's mode
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_output`)."""
    with atomic_output(path) as tmp:
        tmp.write_bytes(data)
