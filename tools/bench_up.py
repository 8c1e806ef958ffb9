"""Benchmark: `ncs up` against `ncs sim` on one scenario, and the serial chain that bounds `ncs up`.

Everything is measured in this one invocation, on this machine, so the ratios compare like with
like. Each round runs, one after the other, `ncs sim` and `ncs up` at the long and at the short
duration (both with `--record` when asked), the order of sim and up swapped every round, so load
from other work on a shared machine falls on all alike; medians over the rounds are reported,
with the foreign load during the runs.

- Start-up removed: ticks/s = (ticks long - ticks short) / (wall long - wall short) of the whole
  command, and CPU per tick the same difference of the CPU of every process of the command
  (getrusage of the children: `ncs up`'s launcher and every role it waited for).
- The chain (docs/distributed.md, "Windows"): in windows the four roles plant, sensor,
  controller, channel compute one after the other, so ticks/s <= 1 / (the sum of their CPU per
  tick), the bound 1/Σchain; measured ÷ bound says how close the run came (1: nothing but the
  chain's own work). Per role, CPU per tick and per window (go to done, from the run's summary),
  and W, the ticks per window. With `--fit-duration` (default on) a run in 2-tick bundles
  (`clock.windows=false`) gives a second W, and the two fit the chain's cost per window cycle
  F + W p: F fixed per cycle (puts, wake-ups, seals, empty windows), p per tick.
- Foreign load: /proc/stat's busy CPU time over the run less this command's own, in CPUs (2.0:
  two CPUs' worth of other work), and steal time (a VM's CPUs taken by the host).

    python tools/bench_up.py [--scenario scenarios/pendulum.toml] [--long 600] [--short 1]
        [--repeat 3] [--record] [--fit-duration 20] [--set KEY=VALUE] [--up-option=--placement=off]
        [--against=--placement=off] [--against-env=ZENOH_RUNTIME=()] [--hops 2000]

and the hop latency: half the round trip of a small message between this process (the router, as
in a run) and one client process, with the run's Zenoh settings (bare payloads: no seal).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ncs.transport import zenoh as zt  # noqa: E402

CHAIN = ("plant", "sensor", "controller", "channel")  # ncs.roles.dataflow.ORDER: the roles of the serial chain
TICK = os.sysconf("SC_CLK_TCK")


def cpu_times() -> tuple[float, float]:
    """(busy, steal) CPU seconds of the whole machine since boot, every CPU together (/proc/stat)."""
    with open("/proc/stat") as stat:
        fields = [int(v) for v in stat.readline().split()[1:]]
    user, nice, system, _idle, _iowait, irq, softirq, steal = fields[:8]
    return (user + nice + system + irq + softirq) / TICK, steal / TICK


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


@dataclass(frozen=True, kw_only=True)
class Run:
    """One command: its summary (JSON), wall and CPU seconds, and the foreign load meanwhile."""

    summary: dict[str, Any]
    wall: float
    cpu: float  # every process of the command
    foreign: float  # CPUs' worth of other work on the machine during the run
    steal: float  # CPUs' worth of steal time during the run

    @property
    def ticks(self) -> int:
        return int(self.summary["ticks"])


def run(args: list[str], env: dict[str, str] | None = None) -> Run:
    """`ncs *args --json`, with `env` added to this process's environment."""
    busy0, steal0 = cpu_times()
    cpu0, t = children_cpu(), time.perf_counter()
    done = subprocess.run(check=False, args=[sys.executable, "-m", "ncs", *args, "--json"], capture_output=True,
                          text=True, timeout=7200, cwd=ROOT, env={**os.environ, **(env or {})})
    wall, cpu = time.perf_counter() - t, children_cpu() - cpu0
    busy1, steal1 = cpu_times()
    if done.returncode != 0:
        raise SystemExit(f"ncs {' '.join(args)} failed (exit {done.returncode}):\n{done.stderr}")
    return Run(summary=json.loads(done.stdout), wall=wall, cpu=cpu,
               foreign=max(0.0, busy1 - busy0 - cpu) / wall, steal=(steal1 - steal0) / wall)


@dataclass(frozen=True)
class Chain:
    """The chain model of one `ncs up` run, go to done."""

    ticks_per_s: float
    per_tick: dict[str, float]  # µs of CPU per tick, every process
    per_window: dict[str, float]  # µs of CPU per window, the chain's roles
    w: dict[str, float]  # ticks per window, the chain's roles

    @classmethod
    def of(cls, summary: dict[str, Any]) -> Chain:
        transport, ticks = summary["transport"], summary["ticks"]
        cpu, windows = transport["cpu_s"], transport["windows"]
        return cls(float(transport["ticks_per_s"]), {p: s / ticks * 1e6 for p, s in cpu.items()},
                   {r: cpu[r] / windows[r] * 1e6 for r in CHAIN}, {r: ticks / windows[r] for r in CHAIN})

    @property
    def sum(self) -> float:
        """Σchain: µs of the chain roles' CPU per tick."""
        return sum(self.per_tick[r] for r in CHAIN)

    @property
    def bound(self) -> float:
        """1/Σchain in ticks/s."""
        return 1e6 / self.sum

    @property
    def cycle(self) -> float:
        """The plant's W: ticks per window cycle (the plant sends one window a cycle)."""
        return self.w["plant"]


def fit(windows: Chain, bundles: Chain) -> tuple[float, float]:
    """(F, p) in µs of the chain's cost per cycle F + W p, through its two runs' (W, Σchain W)."""
    w1, w2 = bundles.cycle, windows.cycle
    c1, c2 = bundles.sum * w1, windows.sum * w2
    p = (c2 - c1) / (w2 - w1)
    return c1 - w1 * p, p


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
    """(median, p99) one-way latency in µs: half the round trip router <-> client process, with the
    run's Zenoh settings (bare payloads: no seal)."""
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


def med(values: list[float]) -> float:
    return statistics.median(values)


def runs_text(values: list[float], form: str = ",.0f") -> str:
    return ", ".join(format(v, form) for v in values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "pendulum.toml"))
    parser.add_argument("--long", type=float, default=600.0, help="simulated seconds of the long runs")
    parser.add_argument("--short", type=float, default=1.0, help="simulated seconds of the short runs (start-up)")
    parser.add_argument("--repeat", type=int, default=3, help="rounds; medians are reported")
    parser.add_argument("--record", action="store_true", help="both write their MCAP recording (--record)")
    parser.add_argument("--fit-duration", type=float, default=20.0,
                        help="simulated seconds of the 2-tick bundles run that fits F and p (0: no fit)")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                        help="a scenario override for every run (repeatable)")
    parser.add_argument("--up-option", dest="up_options", action="append", default=[], metavar="OPTION",
                        help="an option of `ncs up` alone, e.g. --up-option=--placement=off (repeatable)")
    parser.add_argument("--against", action="append", default=[], metavar="OPTION",
                        help="also `ncs up` with this option, alternated in the same rounds, e.g. "
                             "--against=--placement=off (repeatable: all of them in one variant)")
    parser.add_argument("--against-env", action="append", default=[], metavar="NAME=VALUE",
                        help="also `ncs up` with this environment variable, alternated in the same rounds, e.g. "
                             "--against-env=ZENOH_RUNTIME='(rx: (worker_threads: 2))' (repeatable; with --against, "
                             "one variant with both)")
    parser.add_argument("--hops", type=int, default=2000, help="round trips for the latency probe (0: none)")
    parser.add_argument("--echo", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if bad := [s for s in args.against_env if not s.partition("=")[0] or "=" not in s]:
        parser.error(f"--against-env {bad[0]!r}: give NAME=VALUE")
    if args.echo:
        echo(args.echo)
        return
    with tempfile.TemporaryDirectory(prefix="ncs-bench-") as recordings:  # the MCAP files go with it
        report(args, recordings)


def report(args: argparse.Namespace, recordings: str) -> None:
    """Every run of the benchmark, and what it prints."""
    variants = {"sim": ["sim"], "up": ["up", *args.up_options]}
    envs: dict[str, dict[str, str]] = {}
    if args.against or args.against_env:
        against = f"up {' '.join([*args.against, *args.against_env])}"
        variants[against] = ["up", *args.up_options, *args.against]
        envs[against] = dict(setting.split("=", 1) for setting in args.against_env)

    def command(variant: str, duration: float, *extra: str) -> list[str]:
        which, *options = variants[variant]
        sets = [a for s in [*args.sets, f"duration={duration}", *extra] for a in ("--set", s)]
        record = ["--record", f"{recordings}/{which}-{{stamp}}.mcap"] if args.record else []
        return [which, args.scenario, *sets, *record, *options]

    results: dict[tuple[str, str], list[Run]] = {(v, d): [] for v in variants for d in ("long", "short")}
    bundles: list[Run] = []
    order = list(variants)
    for i in range(args.repeat):
        for variant in order[i % len(order):] + order[:i % len(order)]:  # each round starts with the next
            for name, duration in (("long", args.long), ("short", args.short)):
                results[(variant, name)].append(run(command(variant, duration), envs.get(variant)))
        if args.fit_duration:
            bundles.append(run(command("up", args.fit_duration, "clock.windows=false")))
    every = [r for rs in results.values() for r in rs] + bundles
    digests = {(r.summary["ticks"], r.summary["digest"]) for r in every}
    long_ticks = results[("sim", "long")][0].ticks
    print(f"scenario {Path(args.scenario).name}, {args.long:g} s ({long_ticks} ticks) minus {args.short:g} s, "
          f"{'recording to MCAP, ' if args.record else ''}{args.repeat} rounds (medians), {os.cpu_count()} CPUs; "
          f"ncs up {' '.join(args.up_options)}")
    print(f"foreign load during the runs: median {med([r.foreign for r in every]):.2f} CPUs "
          f"(runs {min(r.foreign for r in every):.2f} to {max(r.foreign for r in every):.2f}), "
          f"steal {med([r.steal for r in every]):.2f} CPUs")
    rates: dict[str, list[float]] = {}
    cpus: dict[str, list[float]] = {}
    for variant in variants:
        pairs = list(zip(results[(variant, "long")], results[(variant, "short")]))
        rates[variant] = [(lo.ticks - sh.ticks) / (lo.wall - sh.wall) for lo, sh in pairs]
        cpus[variant] = [(lo.cpu - sh.cpu) / (lo.ticks - sh.ticks) * 1e6 for lo, sh in pairs]
        print(f"ncs {variant}: {med(rates[variant]):9,.0f} ticks/s, {med(cpus[variant]):6.1f} µs of CPU a tick over "
              f"all processes, start-up removed (runs: {runs_text(rates[variant])} ticks/s; "
              f"{runs_text(cpus[variant], '.1f')} µs; whole {args.long:g} s command "
              f"{med([lo.wall for lo, _ in pairs]):.1f} s, {args.short:g} s {med([sh.wall for _, sh in pairs]):.2f} s)")
    for variant in list(variants)[1:]:
        ratios = [u / s for u, s in zip(rates[variant], rates["sim"])]
        cpu_ratios = [u / s for u, s in zip(cpus[variant], cpus["sim"])]
        print(f"{variant} / sim: ticks/s {med(ratios):.3f} (rounds {runs_text(ratios, '.3f')}), "
              f"CPU a tick {med(cpu_ratios):.2f}x (rounds {runs_text(cpu_ratios, '.2f')})")
        print_chain(f"ncs {variant}, windows, go to done", [Chain.of(r.summary) for r in results[(variant, "long")]])
    if bundles:
        chains = [Chain.of(r.summary) for r in results[("up", "long")]]
        fitted = [Chain.of(r.summary) for r in bundles]
        print_chain("ncs up, 2-tick bundles (clock.windows=false), go to done", fitted)
        fs, ps = zip(*(fit(c, b) for c, b in zip(chains, fitted)))
        print(f"chain model of ncs up per window cycle F + W p: F {med(list(fs)):.0f} µs, p {med(list(ps)):.1f} µs, "
              f"W {med([c.cycle for c in chains]):.1f} ticks (rounds: F {runs_text(list(fs))}, p {runs_text(list(ps), '.1f')})")
    if args.hops:
        hop_median, hop_p99 = bench_hop(args.hops)
        print(f"Zenoh one hop (router <-> client process, half a round trip): median {hop_median:.0f} µs, "
              f"p99 {hop_p99:.0f} µs")
    same = len({ticks for ticks, _ in digests}) == len(digests)
    print(f"digests: {'equal' if same else 'DIFFER'} between runs of the same length: "
          + ", ".join(f"{ticks} ticks {d}" for ticks, d in sorted(digests)))
    if not same:
        raise SystemExit("digests differ between runs of the same duration")


def print_chain(title: str, chains: list[Chain]) -> None:
    measured = [c.ticks_per_s for c in chains]
    bounds = [c.bound for c in chains]
    print(f"{title}: {med(measured):,.0f} ticks/s; bound 1/Σchain {med(bounds):,.0f} ticks/s "
          f"(Σchain {med([c.sum for c in chains]):.1f} µs); measured / bound "
          f"{med([m / b for m, b in zip(measured, bounds)]):.2f}")
    roles = list(chains[0].per_tick)
    print("    CPU per tick (µs): " + ", ".join(f"{p} {med([c.per_tick[p] for c in chains]):.1f}" for p in roles)
          + f"; all {med([sum(c.per_tick.values()) for c in chains]):.1f}")
    print("    per window (µs) and W (ticks): " + ", ".join(
        f"{r} {med([c.per_window[r] for c in chains]):.0f} / {med([c.w[r] for c in chains]):.1f}" for r in CHAIN))


if __name__ == "__main__":
    main()
