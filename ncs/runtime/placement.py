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


def args(cpus: frozenset[int] | None) -> list[str]:
    """The `ncs role` option that places a role on `cpus` (none: anywhere)."""
    return ["--cpus", ",".join(map(str, sorted(cpus)))] if cpus else []


def pin(cpus: frozenset[int]) -> None:
    """This process on `cpus`, every thread of it, Zenoh's too (on Linux an affinity is each
    thread's own; a thread started later inherits it from the one that starts it). A role pins
    itself once it is up, before it says ready: its start-up (imports, design, session), the
    same work in every role at once, runs on every CPU instead of the four loop roles' on one."""
    if not cpus:
        return
    done: set[int] = set()
    while threads := {int(tid) for tid in os.listdir("/proc/self/task")} - done:
        for tid in threads:
            try:
                os.sched_setaffinity(tid, cpus)
            except ProcessLookupError:  # the thread ended meanwhile
                pass
        done |= threads
