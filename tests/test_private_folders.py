"""A process's private folders (ncs/files.py): the next run removes those whose process has died,
and never one in use, even when the pid in its name means nothing here (a process in another PID
namespace sharing /tmp, as a container does) or has been reused."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ncs.files import OWNER, TEMP_PREFIX, UNLOCKED_AGE, PrivateFolder, remove_abandoned_folders

# a pid above the kernel's pid_max: no process in this namespace has it, as a process in another
# namespace looks from here
NO_SUCH_PID = int(Path("/proc/sys/kernel/pid_max").read_text()) + 1

HOLD = ("import fcntl, os, sys; fd = os.open(sys.argv[1], os.O_RDONLY); fcntl.flock(fd, fcntl.LOCK_EX); "
        "print('held', flush=True); sys.stdin.read()")


def _folder(base: Path, pid: int, with_owner: bool = True) -> Path:
    folder = base / f"{TEMP_PREFIX}{pid}-abcdefgh"
    folder.mkdir(mode=0o700)
    (folder / "router.sock").write_text("")
    if with_owner:
        (folder / OWNER).write_text("")
    return folder


def test_a_folder_whose_lock_is_held_stays_whatever_its_name_says(tmp_path: Path) -> None:
    folder = _folder(tmp_path, NO_SUCH_PID)
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(folder / OWNER)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline() == "held\n"
        remove_abandoned_folders([str(tmp_path)])
        assert folder.is_dir()  # its process runs (in "another namespace"): in use
    finally:
        holder.communicate(timeout=30)  # its stdin closed: it ends, and the kernel drops the lock
    remove_abandoned_folders([str(tmp_path)])
    assert not folder.exists()


def test_a_folder_of_an_older_ncs_without_a_lock_goes_once_old_and_its_pid_gone(tmp_path: Path) -> None:
    old, fresh, alive = (_folder(tmp_path, pid, with_owner=False) for pid in (NO_SUCH_PID, NO_SUCH_PID - 1, os.getpid()))
    past = time.time() - 2 * UNLOCKED_AGE
    for folder in (old, alive):
        os.utime(folder, (past, past))
    remove_abandoned_folders([str(tmp_path)])
    assert not old.exists()
    assert fresh.is_dir()  # an instant after mkdir, its lock not taken yet
    assert alive.is_dir()  # its pid runs here


def test_a_private_folder_is_locked_while_open_and_gone_after(tmp_path: Path) -> None:
    with PrivateFolder(str(tmp_path)) as name:
        assert (os.stat(name).st_mode & 0o777) == 0o700
        remove_abandoned_folders([str(tmp_path)])  # this process holds it
        assert Path(name, OWNER).is_file()
    assert not Path(name).exists()


@pytest.mark.timeout(60)
def test_the_folder_of_a_killed_process_is_removed(tmp_path: Path) -> None:
    code = ("import sys; from ncs.files import PrivateFolder; f = PrivateFolder(sys.argv[1]); "
            "print(f.name, flush=True); sys.stdin.read()")
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    name = Path(proc.stdout.readline().strip())
    remove_abandoned_folders([str(tmp_path)])
    assert name.is_dir()
    proc.kill()
    proc.wait(timeout=30)
    remove_abandoned_folders([str(tmp_path)])
    assert not name.exists()  # the kernel let the lock go with the process
