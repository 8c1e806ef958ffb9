"""Opening the files a user names (a scenario, a recording): regular files only; writing a file
only its owner can read; and a process's private temporary folders.

A FIFO, a device or a socket given as a scenario or a recording path would block `open()`
forever (a FIFO with no one at the other end) or read and write something that is no file; it
is refused, by name, instead. The kind is looked at before opening and again on the open file
(`fstat`), which is opened non-blocking so that a path swapped for a FIFO in between cannot hang.
"""

from __future__ import annotations

import errno
import fcntl
import os
import shutil
import stat
import tempfile
import time
from pathlib import Path
from types import TracebackType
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


def open_regular(path: str | Path, write: bool = False, exclusive: bool = False) -> BinaryIO:
    """`path` opened for binary reading, or for writing from empty (created if missing), only if
    it is a regular file; else NotARegularFile (an OSError). `exclusive` (with `write`): only a
    file this call creates, FileExistsError for any other, a symlink too (O_EXCL: no file that
    appears meanwhile is truncated either). Other failures raise as `open` does."""
    refuse_irregular(path)
    flags = (os.O_WRONLY | os.O_CREAT | (os.O_EXCL if exclusive else 0)) if write else os.O_RDONLY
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


TEMP_PREFIX = "ncs-"  # a process's private temporary folders: ncs-<pid>-<random>
OWNER = ".owner"  # in each of them: a file its process holds an exclusive flock on while it runs
UNLOCKED_AGE = 60.0  # s: a folder without its lock file (an instant after mkdir, or an older ncs) kept at least this long


class PrivateFolder:
    """A temporary folder only this user can enter (0700), named ncs-<pid>-…, in `base` (default:
    the temporary directory), removed by `cleanup` or at the end of a `with` block. While it is in
    use its process holds a lock on the folder's `.owner` file, which the kernel lets go when the
    process dies however it dies: that, not the pid in the name, tells `remove_abandoned_folders`
    the folder is free. A pid says nothing across PID namespaces (a container sharing /tmp sees
    another pid 4242) and is reused; a lock is seen by every process that opens the file."""

    def __init__(self, base: str | None = None) -> None:
        self._folder = tempfile.TemporaryDirectory(prefix=f"{TEMP_PREFIX}{os.getpid()}-", dir=base)
        self.name = self._folder.name
        self._lock: int | None = os.open(os.path.join(self.name, OWNER), os.O_WRONLY | os.O_CREAT | os.O_EXCL
                                         | os.O_CLOEXEC, 0o600)
        fcntl.flock(self._lock, fcntl.LOCK_EX)

    def cleanup(self) -> None:
        if self._lock is not None:
            self._folder.cleanup()
            os.close(self._lock)  # only once the folder is gone: never free while it still exists
            self._lock = None

    def __enter__(self) -> str:
        return self.name

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.cleanup()


def remove_abandoned_folders(bases: list[str]) -> None:
    """Remove this user's private folders (ncs-*-* in `bases`) whose process has ended: a `kill -9`
    or a power cut leaves them behind. A folder in use is never touched, whatever PID namespace its
    process runs in."""
    for folder in (f for base in bases for f in Path(base).glob(f"{TEMP_PREFIX}*-*")):
        try:
            info = folder.lstat()
            if stat.S_ISDIR(info.st_mode) and info.st_uid == os.getuid() and _abandoned(folder, info):
                shutil.rmtree(folder, ignore_errors=True)
        except OSError:  # gone meanwhile, or not ours to look into
            continue


def _abandoned(folder: Path, info: os.stat_result) -> bool:
    try:
        fd = os.open(folder / OWNER, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:  # no lock file: made an instant ago, or by an older ncs
        return time.time() - info.st_mtime > UNLOCKED_AGE and not _runs(folder.name[len(TEMP_PREFIX):].split("-")[0])
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # refused while its owner runs
        return True
    except BlockingIOError:
        return False
    finally:
        os.close(fd)


def _runs(pid: str) -> bool:
    """Whether the process `pid` (from a folder's name) runs, as far as this PID namespace sees."""
    if not pid.isdigit():
        return True  # not a name this module gives: leave it alone
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process now has the pid
        return True
    return True
