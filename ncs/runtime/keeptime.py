"""The host's means to keep real time, for the roles of a realtime run (`ncs up --sched-fifo`, `--mlock`).

A role paced to the wall clock sleeps until its tick is due; how late it wakes is the scheduler's
doing. `SCHED_FIFO` puts the role ahead of every ordinary process the moment it wakes (a CPU hog
no longer delays it), and `mlockall` keeps its pages in memory (no page fault on the tick's path).
Each is asked for explicitly and applied by the role's own process before its Zenoh session
opens, so the session's threads inherit the policy; where the host does not permit it, the role
stops with a message saying what is missing, before the run starts. Which CPUs a role runs on is
a separate matter (its placement), untouched here.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

from ncs.errors import RunError

MCL_CURRENT, MCL_FUTURE = 1, 2  # <sys/mman.h> on Linux
FIFO_PRIORITIES = range(1, 100)  # what sched_get_priority_min/max give for SCHED_FIFO on Linux


@dataclass(frozen=True)
class KeepTime:
    """What a role does to keep real time: SCHED_FIFO at `fifo` (None: the ordinary policy), `mlock`."""

    fifo: int | None = None
    mlock: bool = False

    def __post_init__(self) -> None:
        if self.fifo is not None and self.fifo not in FIFO_PRIORITIES:
            raise RunError(f"--sched-fifo {self.fifo}: a SCHED_FIFO priority is 1 to 99 (1 is enough to come "
                           "before every ordinary process)")

    def args(self) -> list[str]:
        """The `ncs role` options that ask a role for the same."""
        return [*(["--sched-fifo", str(self.fifo)] if self.fifo is not None else []),
                *(["--mlock"] if self.mlock else [])]

    def apply(self) -> None:
        """In the role's process, before it opens its session: each means asked for, or a RunError
        saying why the host refused it and what would permit it."""
        if self.fifo is not None:
            set_fifo(self.fifo)
        if self.mlock:
            lock_memory()


def set_fifo(priority: int) -> None:
    """This thread (and every thread it starts) under SCHED_FIFO at `priority`."""
    if not hasattr(os, "sched_setscheduler"):
        raise RunError(f"--sched-fifo: this platform ({sys.platform}) has no SCHED_FIFO; run without it")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        raise RunError(f"--sched-fifo {priority}: this host does not let this user run SCHED_FIFO (it needs "
                       f"CAP_SYS_NICE, or `ulimit -r` of at least {priority}; in a container, --cap-add SYS_NICE "
                       "and a real-time CPU budget for its cgroup); run without --sched-fifo") from None


def lock_memory() -> None:
    """mlockall(MCL_CURRENT | MCL_FUTURE) for this process, through libc."""
    if not sys.platform.startswith("linux"):
        raise RunError(f"--mlock: mlockall is called here on Linux only, not on {sys.platform}; run without it")
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        errno = ctypes.get_errno()
        raise RunError(f"--mlock: mlockall failed ({os.strerror(errno)}): it needs CAP_IPC_LOCK, or `ulimit -l` "
                       "above the role's memory (unlimited is simplest); run without --mlock")
