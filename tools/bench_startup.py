"""Benchmark: where the wall and CPU time of a short `ncs up` go, outside its ticks.

Each round runs, one after the other:

- the whole command, `python -m ncs up SCENARIO --set duration=D --json` and `python -m ncs sim`
  of the same (wall; CPU of every process, getrusage of the children);
- one `ncs up` in this process with a launcher that notes when each step happened (spawn, each
  role's liveliness token, its ready, go, the recorder's done, every done and bye, the last exit),
  the CPU each role used by the time it reported done (/proc/<pid>/stat, less its own go-to-done
  CPU from its done status: the start-up's CPU), and each role's imports (its stderr with
  PYTHONPROFILEIMPORTTIME=1, in a separate run: the profile itself costs time).

Medians over the rounds. Times are since the command's start (the launcher's: since `ncs.up` was
called; its own imports are in "whole" only).

    python tools/bench_startup.py [--scenario scenarios/pendulum.toml] [--duration 1] [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import statistics
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import ncs  # noqa: E402
from ncs.runtime import launcher as launcher_module  # noqa: E402

TICK = os.sysconf("SC_CLK_TCK")
IMPORT_LINE = re.compile(r"import time:\s+\d+ \|\s+(\d+) \| (\S+)$")  # top-level: no indent before the name


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def process_cpu(pid: int) -> float:
    """utime + stime of a live process, s (/proc/<pid>/stat, fields 14 and 15)."""
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def whole(args: list[str]) -> tuple[float, float]:
    """(wall, CPU) of one `ncs` command, every process of it."""
    cpu, start = children_cpu(), time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "ncs", *args, "--json"], capture_output=True, check=False)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"ncs {' '.join(args)} failed (exit {done.returncode}):\n{done.stderr.decode()}")
    return wall, children_cpu() - cpu


class Timed(launcher_module.Launcher):
    """The launcher, noting when each step of the run happened (monotonic s)."""

    begun = 0.0

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.marks: dict[str, float] = {"launcher built": 0.0}
        self.startup_cpu: dict[str, float] = {}
        super().__init__(*args, **kwargs)
        self._mark("launcher built")

    def _mark(self, what: str) -> None:
        self.marks[what] = time.monotonic() - Timed.begun

    def _spawn(self, role: str) -> None:
        super()._spawn(role)
        self._mark("spawned")

    def _drain(self) -> None:
        super()._drain()
        for peer in self.peers.values():
            if peer.alive and f"{peer.role} token" not in self.marks:
                self._mark(f"{peer.role} token")
            if peer.ready and f"{peer.role} ready" not in self.marks:
                self._mark(f"{peer.role} ready")
            if peer.done and peer.role not in self.startup_cpu and peer.process is not None:
                self.startup_cpu[peer.role] = process_cpu(peer.process.pid) - peer.status.cpu_s

    def _wait_ready(self) -> None:
        super()._wait_ready()
        self._mark("go")

    def _watch(self, started: float) -> dict[str, Any]:
        summary = super()._watch(started)
        self._mark("recorder done")
        return summary

    def _finish(self) -> None:
        super()._finish()
        self._mark("bye")

    def _reap(self, grace: float) -> set[str]:
        signalled = super()._reap(grace)
        self._mark("every node exited")
        return signalled


def timed_run(sc: Any, env: dict[str, str]) -> Timed:
    made: list[Timed] = []

    def launch(spec: Any, options: Any) -> Any:
        made.append(Timed(spec, options))
        return made[-1].run()

    saved, launcher_module.launch = launcher_module.launch, launch
    os.environ.update(env)
    try:
        Timed.begun = time.monotonic()
        ncs.up(sc)
    finally:
        launcher_module.launch = saved
        for key in env:
            os.environ.pop(key)
    return made[0]


def imports(sc: Any) -> dict[str, dict[str, float]]:
    """Each role's top-level imports, ms (cumulative), from its stderr under PYTHONPROFILEIMPORTTIME."""
    run = timed_run(sc, {"PYTHONPROFILEIMPORTTIME": "1"})
    found: dict[str, dict[str, float]] = {}
    for peer in run.peers.values():
        found[peer.role] = {m.group(2): int(m.group(1)) / 1000 for line in peer._stderr_lines()
                            if (m := IMPORT_LINE.search(line))}
    return found


def median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "pendulum.toml"))
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    sets = ["--set", f"duration={args.duration}"]
    sc = ncs.load(args.scenario, {"duration": args.duration})
    walls: dict[str, list[float]] = defaultdict(list)
    marks: dict[str, list[float]] = defaultdict(list)
    cpus: dict[str, list[float]] = defaultdict(list)
    for _ in range(args.repeat):
        for what in ("up", "sim"):
            wall, cpu = whole([what, args.scenario, *sets])
            walls[f"{what} wall"].append(wall)
            walls[f"{what} cpu"].append(cpu)
        run = timed_run(sc, {})
        for what, at in run.marks.items():
            marks[what].append(at)
        for role, cpu in run.startup_cpu.items():
            cpus[role].append(cpu)
    print(f"{Path(args.scenario).name}, duration {args.duration:g} s, medians of {args.repeat} rounds")
    for what, values in walls.items():
        print(f"  whole command, {what}: {median(values):.2f} s")
    print("  ncs up in process, s since ncs.up() was called:")
    for what, values in sorted(marks.items(), key=lambda item: median(item[1])):
        print(f"    {what:24} {median(values):6.3f}")
    print("  CPU of each role from its start to its done, less its go-to-done CPU, s:")
    for role, values in cpus.items():
        print(f"    {role:12} {median(values):.3f}")
    print("  each role's top-level imports (ms, cumulative, one run with PYTHONPROFILEIMPORTTIME=1):")
    for role, found in imports(sc).items():
        top = sorted(found.items(), key=lambda item: -item[1])[:6]
        print(f"    {role:12} total {sum(found.values()):5.0f}: " + ", ".join(f"{n} {ms:.0f}" for n, ms in top))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
