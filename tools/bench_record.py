"""Benchmark of recording and analysis, in one process, printing ratios measured in the same run.

    python tools/bench_record.py [--duration 100]

Prints: ncs sim ticks/s without and with the MCAP recorder (and the recorder's share), the file's
size, and `ncs analyze` throughput in messages/s (read + decode + replay through the Monitor).
CPU time (process_time) is printed beside wall time: on a shared machine the wall numbers vary
with load, the CPU numbers much less.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from ncs import scenario
from ncs.plants.model import design_for
from ncs.record.analysis import analyze
from ncs.record.mcap import Recorder
from ncs.runtime.local import simulate
from ncs.scheme import design

PENDULUM = Path(__file__).resolve().parent.parent / "scenarios" / "pendulum.toml"


def timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    result = fn()
    return result, time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=100.0, help="run time of the pendulum run (s)")
    args = parser.parse_args()
    sc, text = scenario.load(PENDULUM, [f"duration={args.duration}"])
    ticks = sc.ticks
    _, wall0, cpu0 = timed(lambda: simulate(design_for(sc)))
    path = Path(tempfile.mkdtemp()) / "bench.mcap"

    def recorded():
        d = design.build(sc)
        with Recorder(path, d, text) as rec:
            return simulate(d, [rec.observe])

    _, wall1, cpu1 = timed(recorded)
    a, wall2, cpu2 = timed(lambda: analyze(path))
    n = a.recording.messages
    print(f"pendulum, {ticks} ticks ({args.duration:g} s), load average {os.getloadavg()[0]:.2f}")
    print(f"sim without recorder: {ticks / wall0:,.0f} ticks/s wall, {ticks / cpu0:,.0f} ticks/s CPU")
    print(f"sim with recorder:    {ticks / wall1:,.0f} ticks/s wall, {ticks / cpu1:,.0f} ticks/s CPU "
          f"(recorder: {(cpu1 - cpu0) / cpu1:.0%} of the CPU, {(cpu1 - cpu0) / ticks * 1e6:.1f} us/tick)")
    print(f"file: {path.stat().st_size:,} bytes, {n:,} messages ({n / ticks:.2f} per tick)")
    print(f"analyze: {n / wall2:,.0f} messages/s wall, {n / cpu2:,.0f} messages/s CPU "
          f"({ticks / cpu2:,.0f} ticks/s CPU)")
    path.unlink()
    path.parent.rmdir()


if __name__ == "__main__":
    main()
