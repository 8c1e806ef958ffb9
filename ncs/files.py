"""Opening the files a user names (a scenario, a recording): regular files only; and writing a
file only its owner can read.

A FIFO, a device or a socket given as a scenario or a recording path would block `open()`
forever (a FIFO with no one at the other end) or read and write something that is no file; it
is refused, by name, instead. The kind is looked at before opening and again on the open file
(`fstat`), which is opened non-blocking so that a path swapped for a FIFO in between cannot hang.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path
from typing import BinaryIO

KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
         (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


class NotARegularFile(OSError):
    """The path names a folder, FIFO, device or socket; `strerror` says which, `str()` the path too."""

    def __init__(self, path: str | Path, mode: int) -> None:
        kind = next((name for test, name in KINDS if test(mode)), "of another kind")
        super().__init__(errno.EINVAL, f"it is {kind}, not a regular file", str(path))

    def __str__(self) -> str:
        return f"{self.filename}: {self.strerror}"


def _check(path: str | Path, mode: int) -> None:
    if not stat.S_ISREG(mode):
        raise NotARegularFile(path, mode)


def refuse_irregular(path: str | Path) -> None:
    """NotARegularFile if `path` exists and is no regular file (a file to be written may be missing)."""
    try:
        _check(path, os.stat(path).st_mode)
    except FileNotFoundError:
        pass


def open_regular(path: str | Path, write: bool = False) -> BinaryIO:
    """`path` opened for binary reading, or for writing from empty (created if missing), only if
    it is a regular file; else NotARegularFile (an OSError). Other failures raise as `open` does."""
    refuse_irregular(path)
    flags = (os.O_WRONLY | os.O_CREAT) if write else os.O_RDONLY
    fd = os.open(path, flags | os.O_NONBLOCK | os.O_CLOEXEC, 0o666)
    try:
        _check(path, os.fstat(fd).st_mode)
        os.set_blocking(fd, True)
        if write:
            os.ftruncate(fd, 0)  # only now: truncating is for the regular file this proved to be
        return os.fdopen(fd, "wb" if write else "rb")
    except BaseException:
        os.close(fd)
        raise


def write_private(path: str | Path, text: str) -> None:
    """A new file only its owner can read, created so (0600): never world-readable, not even for an instant."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(text)
