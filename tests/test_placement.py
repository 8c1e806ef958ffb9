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


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity") or len(placement.available()) < 2,
                    reason="needs CPU affinity (Linux) and two CPUs")
def test_a_pinned_child_runs_on_its_cpus_from_its_first_instruction() -> None:
    cpu = placement.available()[-1]
    read, write = os.pipe()  # what ran before, between fork and exec, says so on it
    try:
        child = subprocess.run([sys.executable, "-c", "import os; print(sorted(os.sched_getaffinity(0)))"],
                               capture_output=True, text=True, check=True, timeout=60,
                               preexec_fn=placement.pinned(frozenset({cpu}), lambda: os.write(write, b"x") and None))
        assert os.read(read, 1) == b"x"
    finally:
        os.close(read)
        os.close(write)
    assert child.stdout.strip() == f"[{cpu}]"
    assert placement.pinned(None, None) is None  # unplaced: nothing runs between fork and exec
