"""Measure: the peak resident memory of a command and of every process it starts, summed.

Runs the command and, every 20 ms until it ends, reads VmHWM (the kernel's high-water mark of a
process's resident set) from /proc/<pid>/status of the command and each of its descendants: for
`ncs up`, the launcher and its five roles. A process's VmHWM only grows, so its last reading is
its peak (a process that peaks and ends within 20 ms is missed). Shared pages (the interpreter,
numpy, Zenoh) count once per process, as in the sum of `/usr/bin/time -v` over the processes.

    python tools/peak_memory.py ncs up scenarios/scalar-trace.toml --set channel.trace=big.txt --set duration=0.3
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

SAMPLE = 0.02  # s between readings


def _children() -> dict[int, list[int]]:
    found: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    parent = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):  # ended meanwhile
                continue
            found.setdefault(parent, []).append(int(entry))
    return found


def _tree(root: int) -> list[int]:
    children, todo, out = _children(), [root], []
    while todo:
        pid = todo.pop()
        out.append(pid)
        todo += children.get(pid, [])
    return out


def _peak_kb(pid: int) -> int | None:
    try:
        with open(f"/proc/{pid}/status") as f:
            return next((int(line.split()[1]) for line in f if line.startswith("VmHWM:")), None)
    except OSError:
        return None


def _name(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline") as f:
            return f.read().replace("\0", " ").strip()[:100]
    except OSError:
        return "?"


def main(command: list[str]) -> int:
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL)
    peaks: dict[int, int] = {}
    names: dict[int, str] = {}
    while proc.poll() is None:
        for pid in _tree(proc.pid):
            kb = _peak_kb(pid)
            if kb is not None:
                peaks[pid] = max(peaks.get(pid, 0), kb)
                names.setdefault(pid, _name(pid))
        time.sleep(SAMPLE)
    for pid, kb in sorted(peaks.items()):
        print(f"{kb / 1024:9.1f} MB  {names[pid]}")
    print(f"{sum(peaks.values()) / 1024:9.1f} MB summed over {len(peaks)} processes; the command exited {proc.returncode}")
    return proc.returncode


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1:]))
