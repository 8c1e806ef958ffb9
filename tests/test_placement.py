"""`ncs up --placement`: the loop's roles together on one CPU, the recorder apart, where it pays."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from ncs.roles.dataflow import ORDER
from ncs.runtime import placement


def test_auto_splits_a_run_in_windows_on_a_few_cpus_only() -> None:
    split = placement.plan("auto", True, [2, 5])
    assert {split[r] for r in ORDER} == {frozenset({2})}  # the whole loop on one CPU
    assert split["recorder"] == frozenset({5})  # the recorder on the others
    assert placement.plan("auto", True, list(range(placement.FEW)))["recorder"] == frozenset(range(1, placement.FEW))
    assert placement.plan("auto", False, [0, 1]) == {}  # bundles or real time: every role wakes every tick
    assert placement.plan("auto", True, list(range(placement.FEW + 1))) == {}  # many CPUs: not measured to pay
    assert placement.plan("auto", True, [0]) == {}  # one CPU: nothing to split
    assert placement.plan("off", True, [0, 1]) == {}
    assert placement.plan("split", False, list(range(8)))["recorder"] == frozenset(range(1, 8))
    with pytest.raises(ValueError, match="placement 'both': choose one of auto, split, off"):
        placement.plan("both", True, [0, 1])


# a child with a thread of its own (as a role has Zenoh's), pinned after it started, and a thread
# started after the pin: the CPUs of every thread of it, one line each
PIN = """
import os, sys, threading
from ncs.runtime import placement
ready, stop = threading.Event(), threading.Event()
before = threading.Thread(target=lambda: (ready.set(), stop.wait()))
before.start()
ready.wait()
placement.pin(frozenset({int(sys.argv[1])}))
after = threading.Thread(target=stop.wait)
after.start()
for tid in sorted(int(t) for t in os.listdir("/proc/self/task")):
    print(sorted(os.sched_getaffinity(tid)))
stop.set()
"""


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity") or len(placement.available()) < 2,
                    reason="needs CPU affinity (Linux) and two CPUs")
def test_a_pinned_process_runs_every_thread_on_its_cpus_those_before_the_pin_too() -> None:
    cpu = placement.available()[-1]
    child = subprocess.run([sys.executable, "-c", PIN, str(cpu)], capture_output=True, text=True, check=True, timeout=60)
    lines = child.stdout.split()
    assert len(lines) == 3 and set(lines) == {f"[{cpu}]"}, child.stdout  # main, the thread before, the one after
    assert placement.args(frozenset({cpu, 0})) == ["--cpus", f"0,{cpu}"]
    assert placement.args(None) == []  # unplaced: no option, the role runs anywhere
