"""Benchmark of recording and analysis, in one process, printing ratios measured in the same run.

    python tools/bench_record.py [--duration 100] [--sweep-points 6] [--sweep-duration 20]

Side by side on the pendulum, each the same run: no recorder; the recorder writing through the
mcap library's Writer; through foxglove-sdk's native writer (the default); the native writer fed
by a writer thread; fewer, larger messages (one per tick holding every frame, which Foxglove
could not plot by field: the measure of what the message count costs). Then a small Fig. (d)
sweep (gamma axis, one MCAP per run against none) and `ncs analyze` throughput.
CPU time (process_time, all threads) is the figure compared: on a shared machine wall time
varies with load, CPU time much less. Each configuration runs `--repeat` times, the best kept.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import orjson

from ncs import scenario
from ncs.record import mcap
from ncs.record.analysis import analyze
from ncs.runtime.local import simulate
from ncs.scheme import design
from ncs.studies import sweep
from ncs.studies.points import run_point

PENDULUM = Path(__file__).resolve().parent.parent / "scenarios" / "pendulum.toml"


def cpu_of(fn: Callable[[], Any], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        cpu = time.process_time()
        fn()
        best = min(best, time.process_time() - cpu)
    return best


class ThreadedSink:
    """A sink whose writes happen on a thread of their own, fed batches of a chunk's messages."""

    def __init__(self, file: Any) -> None:
        self._inner = mcap.FoxgloveSink(file)
        self._batch: list[tuple[mcap.Log, bytes, int]] = []
        self._queue: queue.Queue[list[tuple[mcap.Log, bytes, int]] | None] = queue.Queue()
        self._thread = threading.Thread(target=self._drain, daemon=True)
        self._thread.start()

    def _drain(self) -> None:
        while (batch := self._queue.get()) is not None:
            for log, data, t_ns in batch:
                log(data, t_ns)
            self._inner.flush()
            self._queue.task_done()

    def channel(self, topic: str, schema: dict[str, Any], metadata: dict[str, str]) -> mcap.Log:
        log = self._inner.channel(topic, schema, metadata)
        return lambda data, t_ns: self._batch.append((log, data, t_ns))

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self.flush()
        self._queue.join()  # the messages before it are written first
        self._inner.metadata(name, values)

    def flush(self) -> None:
        self._queue.put(self._batch)
        self._batch = []

    def close(self) -> None:
        self.flush()
        self._queue.put(None)
        self._thread.join()
        self._inner.close()


mcap.SINKS["threaded"] = ThreadedSink


def one_message_per_tick(path: Path, d: design.Design) -> Callable[[int, dict[str, object]], None]:
    """An observer writing every frame of a tick as one JSON message on one channel."""
    sink = mcap.FoxgloveSink(open(path, "wb"))
    log = sink.channel("/tick", {"title": "ncs.Tick", "type": "object"}, {})
    dt_ns, start, every = round(d.dt * 1e9), time.time_ns(), round(0.5 / d.dt)

    def observe(tick: int, frames: dict[str, object]) -> None:
        log(orjson.dumps({"tick": tick, **frames}, default=tuple), start + tick * dt_ns)
        if tick % every == every - 1:
            sink.flush()
        if tick == d.scenario.ticks - 1:
            sink.close()

    return observe


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=100.0, help="run time of the pendulum run (s)")
    parser.add_argument("--repeat", type=int, default=2, help="runs of each configuration (the best is kept)")
    parser.add_argument("--sweep-points", type=int, default=6, help="gamma values of the sweep (0 to skip it)")
    parser.add_argument("--sweep-duration", type=float, default=20.0, help="run time of each sweep run (s)")
    parser.add_argument("--up-duration", type=float, default=0.0,
                        help="also time `ncs up` of this run time with the recorder's file on and off (0: skip)")
    args = parser.parse_args()
    # record.overwrite: every round writes the same file again
    sc, text = scenario.load(PENDULUM, [f"duration={args.duration}", "record.overwrite=true"])
    d = design.build(sc)
    ticks = sc.ticks
    tmp = Path(tempfile.mkdtemp())
    path = tmp / "bench.mcap"

    def recorded(sink: str) -> Callable[[], Any]:
        def run() -> Any:
            with mcap.Recorder(path, d, text, sink=sink) as rec:
                return simulate(d, [rec.observe], rec.violation)
        return run

    base = cpu_of(lambda: simulate(d), args.repeat)
    print(f"pendulum, {ticks} ticks ({args.duration:g} s), load average {os.getloadavg()[0]:.2f}")
    print(f"sim without recorder: {ticks / base:,.0f} ticks/s CPU ({base / ticks * 1e6:.1f} us/tick)")
    sizes = {}
    for label, fn in [("mcap library Writer", recorded("mcap")), ("foxglove-sdk native writer", recorded("foxglove")),
                      ("native writer, writer thread", recorded("threaded")),
                      ("one message per tick (native)", lambda: simulate(d, [one_message_per_tick(path, d)]))]:
        cpu = cpu_of(fn, args.repeat)
        sizes[label] = path.stat().st_size
        print(f"{label:31s} {cpu / base:.2f}x the run without, recorder {(cpu - base) / ticks * 1e6:5.1f} us/tick, "
              f"file {sizes[label]:,} bytes")
    recorded("foxglove")()
    wall = time.perf_counter()
    cpu = time.process_time()
    a = analyze(path)
    n = a.recording.messages
    print(f"analyze: {n:,} messages ({n / ticks:.2f} per tick), {n / (time.perf_counter() - wall):,.0f} messages/s wall, "
          f"{n / (time.process_time() - cpu):,.0f} messages/s CPU")
    if args.sweep_points:
        fig_d_sweep(tmp, args.sweep_points, args.sweep_duration, args.repeat)
    if args.up_duration:
        up_with_and_without(tmp, args.up_duration, args.repeat)
    for p in tmp.glob("*.mcap"):
        p.unlink()
    tmp.rmdir()


def fig_d_sweep(tmp: Path, points: int, duration: float, repeat: int) -> None:
    """The sweep of Fig. (d), R_s over gamma, run inline with one MCAP per run and without."""
    base, text = scenario.load(str(PENDULUM), [f"duration={duration}"])
    axis = sweep.parse_axis(f"channel.gamma=0.01:0.2:{points}")
    assert axis is not None

    def run(record_dir: Path | None) -> None:
        for task in sweep.tasks_for(base, text, [axis], 1, record_dir):
            run_point(task, "sim", lambda: False)

    without = cpu_of(lambda: run(None), repeat)
    with_files = cpu_of(lambda: run(tmp), repeat)
    print(f"Fig. (d) sweep, {points} gamma values x {duration:g} s: {without:.2f} s CPU without MCAP files, "
          f"{with_files:.2f} s with one per run: {with_files / without:.2f}x")


def up_with_and_without(tmp: Path, duration: float, repeat: int) -> None:
    """`ncs up` ticks/s (go to summary, as the run reports it) without and with its MCAP file, alternated."""
    def ticks_per_s(*sets: str) -> float:
        args = [sys.executable, "-m", "ncs", "up", str(PENDULUM), "--json", "--set", f"duration={duration}",
                *[a for s in sets for a in ("--set", s)]]
        done = subprocess.run(args, capture_output=True, text=True, timeout=900, check=True)
        return float(json.loads(done.stdout)["transport"]["ticks_per_s"])

    off, on = [], []
    for _ in range(repeat):
        off.append(ticks_per_s())
        on.append(ticks_per_s(f'record.mcap="{tmp / "up.mcap"}"', "record.overwrite=true"))
    print(f"ncs up, {duration:g} s: {max(off):,.0f} ticks/s without the file, {max(on):,.0f} with it "
          f"(best of {repeat}): {max(off) / max(on):.2f}x the time")


if __name__ == "__main__":
    main()
