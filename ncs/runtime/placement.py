"""Where `ncs up` places its processes on the CPUs (`ncs up --placement`).

In windows the four roles of the loop (plant, sensor, controller, channel) compute one after the
other: at any moment one of them works while the others wait for it, so one CPU serves them all,
and each hand-over is a wake-up on the CPU that just went idle instead of one across CPUs (on a
VM a cross-CPU wake-up costs several times as much and shows up as steal time). The recorder
works in parallel with the loop, on the frames already logged: it goes on the other CPUs. The
launcher (the router: control and status only) is left where it is.

Choices: "auto" places them so where that was measured to pay (windows on, 2 to `FEW` CPUs
available to the launcher; docs/distributed.md, "Placement"), "split" always where there are two
CPUs or more (real time too), "off" leaves placement to the operating system. `ncs sweep`'s points
run side by side, so they run "off": every point's loop on one CPU would pile up there.
"""

from __future__ import annotations

import os
from collections.abc import Callable

from ncs.roles.dataflow import ORDER

CHOICES = ("auto", "split", "off")
FEW = 4  # CPUs at most for "auto" to place: measured on a 2-CPU machine, where it pays most

Plan = dict[str, frozenset[int]]  # role -> the CPUs it may run on (a role not in it: anywhere)


def available() -> list[int]:
    """The CPUs this process may run on (none known: an empty list)."""
    getaffinity = getattr(os, "sched_getaffinity", None)
    return sorted(getaffinity(0)) if getaffinity is not None else []


def plan(choice: str, windows: bool, cpus: list[int]) -> Plan:
    """The CPUs of each local role for `choice`, when the run is in windows or not, on `cpus`."""
    if choice not in CHOICES:
        raise ValueError(f"placement {choice!r}: choose one of {', '.join(CHOICES)}")
    if choice == "off" or len(cpus) < 2 or (choice == "auto" and (not windows or len(cpus) > FEW)):
        return {}
    chain, rest = frozenset(cpus[:1]), frozenset(cpus[1:])
    return {**dict.fromkeys(ORDER, chain), "recorder": rest}


def pinned(cpus: frozenset[int] | None, before: Callable[[], None] | None) -> Callable[[], None] | None:
    """What a spawned process runs between fork and exec: `before`, then its affinity set to `cpus`
    (inherited by every thread the program starts, Zenoh's too, since it is set before any exists)."""
    if not cpus:
        return before

    def in_child() -> None:
        if before is not None:
            before()
        os.sched_setaffinity(0, cpus)

    return in_child
