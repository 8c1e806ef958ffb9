"""Benchmark: ticks/s of `ncs up` (2-tick bundles and windows) and of `ncs sim` on one scenario,
their ratios, and Zenoh's hop latency.

Everything is measured in this one invocation, on this machine, so the ratios compare like with
like; the runs alternate (sim, up without windows, up in windows) so load on a shared machine
falls on all three alike. Without windows is `--set clock.windows=false`. `ncs up` is timed
from "go" to the recorder's summary (start-up reported apart), `--record` writing its MCAP file
(to a temporary directory); `ncs sim` is timed around `simulate`. The hop latency is half the
round trip of a small message between this process (the router, as in a run) and one client
process, with the run's Zenoh settings (bare payloads: no seal).

    python tools/bench_up.py [--scenario scenarios/pendulum.toml] [--duration 50] [--repeat 3] [--record]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ncs import scenario as scenario_mod  # noqa: E402
from ncs.plants.model import design_for  # noqa: E402
from ncs.runtime.local import simulate  # noqa: E402
from ncs.transport import zenoh as zt  # noqa: E402


def bench_sim(path: str, sets: list[str]) -> float:
    sc, _ = scenario_mod.load(path, sets)
    t = time.perf_counter()
    simulate(design_for(sc))
    return sc.ticks / (time.perf_counter() - t)


def bench_up(path: str, sets: list[str]) -> tuple[float, float, dict[str, float]]:
    """(ticks/s from go to summary, total wall s of the command, µs of CPU per tick of each process)."""
    args = [sys.executable, "-m", "ncs", "up", path, "--json", *[a for s in sets for a in ("--set", s)]]
    t = time.perf_counter()
    done = subprocess.run(check=False, args=args, capture_output=True, text=True, timeout=600, cwd=ROOT)
    wall = time.perf_counter() - t
    if done.returncode != 0:
        raise SystemExit(f"ncs up failed:\n{done.stderr}")
    summary = json.loads(done.stdout)
    cpu_per_tick = {p: s / summary["ticks"] * 1e6 for p, s in summary["transport"]["cpu_s"].items()}
    return float(summary["transport"]["ticks_per_s"]), wall, cpu_per_tick


def echo(endpoint: str) -> None:
    """The far end of the latency probe: send back every message, until an empty one."""
    with zt.run_session(zt.config("client", [], [endpoint]), "echo") as link:
        pub = link.declare(zt.publisher(link.session, "ncs/bench/pong"))
        sub = link.declare(zt.fifo_subscriber(link.session, "ncs/bench/ping"))
        link.token("ncs/bench/echo")
        while True:
            payload = sub.recv().payload.to_bytes()
            pub.put(payload)
            if not payload:
                break
        time.sleep(0.1)  # let the last reply leave before closing


def bench_hop(count: int) -> tuple[float, float]:
    """(median, p99) one-way latency in µs: half the round trip router <-> client process."""
    endpoint = f"tcp/127.0.0.1:{zt.free_port()}"
    with zt.run_session(zt.config("router", [endpoint], []), "bench router") as link:
        proc = subprocess.Popen([sys.executable, __file__, "--echo", endpoint])
        pub = link.declare(zt.publisher(link.session, "ncs/bench/ping"))
        sub = link.declare(zt.fifo_subscriber(link.session, "ncs/bench/pong"))
        try:
            deadline = time.monotonic() + 10
            while not pub.matching_status or not list(link.session.liveliness().get("ncs/bench/echo", timeout=1)):
                if time.monotonic() > deadline:
                    raise SystemExit("the echo process never subscribed")
                time.sleep(0.01)
            payload = b"x" * 64
            for _ in range(200):  # warm up
                pub.put(payload)
                sub.recv()
            rtts = []
            for _ in range(count):
                t = time.perf_counter()
                pub.put(payload)
                sub.recv()
                rtts.append(time.perf_counter() - t)
            pub.put(b"")
            sub.recv()
            proc.wait(timeout=10)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    rtts.sort()
    return rtts[len(rtts) // 2] / 2 * 1e6, rtts[int(0.99 * len(rtts))] / 2 * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "pendulum.toml"))
    parser.add_argument("--duration", type=float, default=50.0, help="simulated seconds per run")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each; the median is reported")
    parser.add_argument("--hops", type=int, default=5000, help="round trips for the latency probe")
    parser.add_argument("--record", action="store_true", help="ncs up writes its MCAP recording")
    parser.add_argument("--echo", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.echo:
        echo(args.echo)
        return
    with tempfile.TemporaryDirectory(prefix="ncs-bench-") as recordings:  # the MCAP files go with it
        report(args, recordings)


def report(args: argparse.Namespace, recordings: str) -> None:
    """Every run of the benchmark, and what it prints."""
    sets = [f"duration={args.duration}"]
    up_sets = sets
    if args.record:
        up_sets = [*sets, f'record.mcap="{recordings}/{{stamp}}.mcap"']
    variants = {"bundles": [*up_sets, "clock.windows=false"], "windows": up_sets}
    sims: list[float] = []
    runs: dict[str, list[tuple[float, float, dict[str, float]]]] = {v: [] for v in variants}
    for _ in range(args.repeat):
        sims.append(bench_sim(args.scenario, sets))
        for variant, variant_sets in variants.items():
            runs[variant].append(bench_up(args.scenario, variant_sets))
    sim = statistics.median(sims)
    hop_median, hop_p99 = bench_hop(args.hops)
    ticks = scenario_mod.load(args.scenario, sets)[0].ticks
    print(f"scenario {Path(args.scenario).name}, {ticks} ticks, {args.repeat} runs each (median), {os.cpu_count()} CPUs")
    print(f"ncs sim:            {sim:10,.0f} ticks/s   (runs: {', '.join(f'{v:,.0f}' for v in sims)})")
    ups = {}
    for variant, results in runs.items():
        rates = [r for r, _, _ in results]
        ups[variant] = statistics.median(rates)
        cpus = [c for _, _, c in results]
        totals = [sum(c.values()) for c in cpus]
        print(f"ncs up, {variant:8}:  {ups[variant]:10,.0f} ticks/s   (runs: {', '.join(f'{v:,.0f}' for v in rates)}; "
              f"whole command {statistics.median(w for _, w, _ in results):.2f} s with start-up)")
        print(f"    CPU per tick, go to done: {statistics.median(totals):.0f} µs over all processes; by process: "
              + ", ".join(f"{p} {statistics.median(c[p] for c in cpus):.0f}" for p in cpus[0]))
    print(f"ratio up/sim: bundles {ups['bundles'] / sim:.3f}, windows {ups['windows'] / sim:.3f}; "
          f"windows/bundles {ups['windows'] / ups['bundles']:.2f}")
    print(f"Zenoh one hop (router <-> client process, half a round trip): median {hop_median:.0f} µs, "
          f"p99 {hop_p99:.0f} µs")


if __name__ == "__main__":
    main()
