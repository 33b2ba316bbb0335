"""User-facing errors.

Every error a user can cause (a wrong path, a corrupt file, an absurd value) is raised as an
:class:`EmsError` whose message says what was wrong and what to do. The CLI prints the message
alone and exits non-zero; the demo shows it; anything else is a bug and keeps its traceback.
"""
from __future__ import annotations


class EmsError(Exception):
    """An error caused by input, with a message meant for the user."""


class BvhError(EmsError):
    """A BVH file that cannot be read: names the file and, where known, the line."""

    def __init__(self, path, message: str, line: int | None = None):
        self.path = str(path)
        self.line = line
        where = f"{self.path}, line {line}" if line is not None else self.path
        self.message = message
        super().__init__(f"{where}: {message}")

    def __reduce__(self):  # picklable, so that worker processes can report it
        return (type(self), (self.path, self.message, self.line))


class DataNotFound(EmsError):
    """The data directory or a clip in it is missing."""
