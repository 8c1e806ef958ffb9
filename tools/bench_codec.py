"""Benchmark: µs per tick of the frame codec for each role of `ncs up`, on the frames of a real run.

Each role's frames (simulated in this process) are cut as a run cuts them: windows of --window
ticks (the sensor's and the channel's holding only their frames with events, `dataflow.EVENTS`)
and log batches of `node.LOG_BATCH` ticks; each batch is encoded once and decoded once, as on its
way to a consumer or to the recorder. On the pendulum a role sends ~780 windows in 10,000 ticks,
hence the default of 13 ticks. The best of --repeat passes is reported.

In a run a role codes each batch with its caches cold (the other processes ran in between), and
that costs several times what a tight loop shows, most of it per call rather than per frame:
--cold evicts the caches (copies 4 MB) before each encode and each decode, and reports the
median batch of each kind instead.

    python tools/bench_codec.py [--scenario scenarios/pendulum.toml] [--duration 20] [--window 13] [--cold]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ncs import scenario as scenario_mod  # noqa: E402
from ncs.plants.model import design_for  # noqa: E402
from ncs.roles.dataflow import EVENTS, ORDER  # noqa: E402
from ncs.runtime.local import simulate  # noqa: E402
from ncs.runtime.node import LOG_BATCH  # noqa: E402
from ncs.transport import codec  # noqa: E402

TAG = codec.run_tag("bench")


def frames_of_a_run(path: str, duration: float) -> dict[str, list[codec.Entry]]:
    """Every role's (tick, frame, wall time) of a simulated run."""
    sc, _ = scenario_mod.load(path, [f"duration={duration}"])
    by_role: dict[str, list[codec.Entry]] = {role: [] for role in ORDER}

    def keep(tick: int, frames: dict[str, object]) -> None:
        for role, frame in frames.items():
            by_role[role].append((tick, frame, time.time()))

    simulate(design_for(sc), [keep])
    return by_role


def batches(role: str, entries: list[codec.Entry], window: int) -> list[tuple[bool, list[codec.Entry]]]:
    """(is a window, its entries) of a role's run, windows and log batches as a role cuts them."""
    events = EVENTS.get(role)
    cut = [(True, [e for e in entries[i:i + window] if events is None or getattr(e[1], events)])
           for i in range(0, len(entries), window)]
    return cut + [(False, entries[i:i + LOG_BATCH]) for i in range(0, len(entries), LOG_BATCH)]


def timed(role: str, cut: list[tuple[bool, list[codec.Entry]]], repeat: int) -> tuple[float, float, int]:
    """(s to encode, s to decode, bytes) of every batch, best of `repeat` passes."""
    kind = codec.KIND_OF_ROLE[role]
    best_encode = best_decode = float("inf")
    payloads: list[bytes] = []
    for _ in range(repeat):
        t = time.perf_counter()
        payloads = [codec.encode_window(TAG, kind, entries, 0, (1, -1)) if is_window
                    else codec.encode_bundle(TAG, kind, entries) for is_window, entries in cut]
        best_encode = min(best_encode, time.perf_counter() - t)
        t = time.perf_counter()
        for payload in payloads:
            codec.decode_frames(payload, kind)
        best_decode = min(best_decode, time.perf_counter() - t)
    return best_encode, best_decode, sum(map(len, payloads))


class Evictor:
    """Copies a buffer larger than a core's caches, as another process's work would overwrite them."""

    def __init__(self, size: int = 4 << 20) -> None:
        self._buffer = bytearray(size)
        self._source = bytes(size)

    def __call__(self) -> None:
        self._buffer[:] = self._source


def timed_cold(role: str, cut: list[tuple[bool, list[codec.Entry]]]) -> dict[str, tuple[float, float]]:
    """Median µs to encode and to decode one batch, caches evicted first, by kind of batch."""
    kind = codec.KIND_OF_ROLE[role]
    evict = Evictor()
    times: dict[str, tuple[list[float], list[float]]] = {}
    for is_window, entries in cut:
        label = f"window of {len(entries)}" if is_window else "log batch"
        encodes, decodes = times.setdefault(label, ([], []))
        evict()
        t = time.perf_counter()
        payload = (codec.encode_window(TAG, kind, entries, 0, (1, -1)) if is_window
                   else codec.encode_bundle(TAG, kind, entries))
        encodes.append(time.perf_counter() - t)
        evict()
        t = time.perf_counter()
        codec.decode_frames(payload, kind)
        decodes.append(time.perf_counter() - t)
    return {label: (statistics.median(e) * 1e6, statistics.median(d) * 1e6) for label, (e, d) in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "pendulum.toml"))
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds")
    parser.add_argument("--window", type=int, default=13, help="ticks per window")
    parser.add_argument("--repeat", type=int, default=5, help="passes; the best is reported")
    parser.add_argument("--cold", action="store_true", help="evict the caches before each batch; µs per batch")
    args = parser.parse_args()
    by_role = frames_of_a_run(args.scenario, args.duration)
    ticks = len(by_role[ORDER[0]])
    if args.cold:
        print(f"scenario {Path(args.scenario).name}, caches evicted before each call; median µs per batch "
              "(encode, decode)")
        for role, entries in by_role.items():
            medians = timed_cold(role, batches(role, entries, args.window))
            print(f"  {role:10} " + "; ".join(f"{label} {e:.1f}, {d:.1f}" for label, (e, d) in sorted(medians.items())))
        return
    print(f"scenario {Path(args.scenario).name}, {ticks} ticks, windows of {args.window} ticks, "
          f"log batches of {LOG_BATCH}; µs per tick (encode + decode)")
    total = 0.0
    for role, entries in by_role.items():
        encode, decode, size = timed(role, batches(role, entries, args.window), args.repeat)
        total += encode + decode
        print(f"  {role:10} {(encode + decode) / ticks * 1e6:5.2f}  (encode {encode / ticks * 1e6:.2f}, "
              f"decode {decode / ticks * 1e6:.2f}; {size / ticks:.0f} bytes a tick)")
    print(f"  all roles  {total / ticks * 1e6:5.2f}")


if __name__ == "__main__":
    main()
