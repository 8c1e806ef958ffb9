"""Realtime under load: several realtime `ncs up` runs at once, with and without the host's means to keep time.

    python tools/bench_realtime.py [--runs 4] [--duration 30] [--rounds 2] [--means none,fifo,mlock,fifo+mlock]

Each round starts `--runs` realtime runs of the pendulum (dt 5 ms) at once for every choice of
`--means` in turn (the order rotated from round to round, so a change of the machine's load
falls on every choice alike), and prints each run's tick lateness (p50, p99, max, as its summary
gives them), whether it reported a miss of real time, and the machine's CPU use over the round
(/proc/stat: every process, the runs included) beside the 1-minute load average. The last lines
give, per choice, the medians over every run of every round.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

from ncs.verdict.guarantees import REAL_TIME_KEPT

PENDULUM = Path(__file__).resolve().parent.parent / "scenarios" / "pendulum.toml"
MEANS = {"none": [], "fifo": ["--sched-fifo", "1"], "mlock": ["--mlock"], "fifo+mlock": ["--sched-fifo", "1", "--mlock"]}


def _cpu_ticks() -> tuple[int, int]:
    """(busy, total) jiffies of the whole machine, from /proc/stat's first line."""
    with open("/proc/stat") as f:
        values = [int(v) for v in f.readline().split()[1:]]
    idle = values[3] + values[4]  # idle + iowait
    return sum(values) - idle, sum(values)


def _round(runs: int, duration: float, means: str) -> tuple[list[dict[str, Any]], float]:
    """`runs` concurrent realtime runs with `means`: each one's realtime section, and the machine's busy share."""
    args = [sys.executable, "-m", "ncs", "up", str(PENDULUM), "--json", "--allow-violations",
            "--set", 'clock.mode="realtime"', "--set", f"duration={duration}", *MEANS[means]]
    busy0, total0 = _cpu_ticks()
    procs = [subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(runs)]
    out = []
    for p in procs:
        stdout, stderr = p.communicate(timeout=duration * 4 + 120)
        if p.returncode != 0:
            raise SystemExit(f"{means}: ncs up exited {p.returncode}: {stderr[-2000:]}")
        out.append(json.loads(stdout)["realtime"])
    busy1, total1 = _cpu_ticks()
    return out, (busy1 - busy0) / max(1, total1 - total0)


def _missed(rts: list[dict[str, Any]]) -> int:
    """How many of the runs reported that they did not keep real time."""
    return sum(not c["ok"] for rt in rts for c in rt["checks"] if c["rule"] == REAL_TIME_KEPT.rule)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=4)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--means", default=",".join(MEANS))
    a = ap.parse_args()
    chosen = a.means.split(",")
    print(f"{a.runs} concurrent realtime runs of {a.duration:g} s, pendulum dt 5 ms, on {os.cpu_count()} CPUs")
    seen: dict[str, list[dict[str, Any]]] = {m: [] for m in chosen}
    for r in range(a.rounds):
        for means in chosen[r % len(chosen):] + chosen[:r % len(chosen)]:
            load = os.getloadavg()[0]
            rts, busy = _round(a.runs, a.duration, means)
            seen[means] += rts
            missed = _missed(rts)
            print(f"round {r + 1} {means:<11} machine busy {busy:.0%}, load {load:.2f}; lateness ms (p50/p99/max): "
                  + ", ".join(f"{rt['lateness_p50'] * 1e3:.2f}/{rt['lateness_p99'] * 1e3:.1f}/{rt['lateness_max'] * 1e3:.0f}"
                              for rt in rts) + f"; {missed} of {len(rts)} reported a miss", flush=True)
    for means, rts in seen.items():
        def med(key: str, rts: list[dict[str, Any]] = rts) -> float:
            return statistics.median(rt[key] for rt in rts) * 1e3
        missed = _missed(rts)
        print(f"{means:<11} medians over {len(rts)} runs: p50 {med('lateness_p50'):.2f} ms, p99 {med('lateness_p99'):.1f} "
              f"ms, max {med('lateness_max'):.0f} ms; {missed} of {len(rts)} reported a miss of real time")


if __name__ == "__main__":
    main()
