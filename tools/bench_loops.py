"""Benchmark: many loops on one network, `ncs sim` against one loop and `ncs up` against `ncs sim`.

Everything is measured in this one invocation, on this machine, so the ratios compare like with
like; each round runs every variant once, in an order reversed every round, so load from other
work on a shared machine falls on all alike; medians over the rounds are reported, each with the
foreign load and the steal time (/proc/stat) during its runs.

(a) `ncs sim` of the many-loop scenario (8 pendulums on a link) against N times one loop's cost:
    per-tick wall time with start-up removed, (wall long - wall short) / (ticks long - ticks short),
    of `ncs sim` of one loop (`--one`, the pendulum on its own channel, run N times as long) and of
    the N loops; the
    ratio N x one / many (1: the N loops cost what N separate loops cost; goal >= 0.8).
(b) `ncs up` of the N loops against `ncs sim` of them: ticks/s of `ncs up` from go to the
    recorder's summary (the launcher's own clock: start-up excluded) over `ncs sim`'s ticks/s
    with start-up removed as in (a); the ratio (goal >= 0.3). Recording many loops under
    `ncs up` is not there yet, so neither records.

    python tools/bench_loops.py [--scenario scenarios/pendulum-8-link.toml] [--one scenarios/pendulum.toml]
        [--sim-long 60] [--up-long 10] [--short 1] [--repeat 2]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_up import ROOT, Run, med, run, runs_text


def sim_cost(scenario: str, long: float, short: float, dt: float) -> tuple[float, list[Run]]:
    """(s of wall time per tick, start-up removed; the two runs) of `ncs sim scenario`."""
    runs = [run(["sim", scenario, "--set", f"duration={d}", "--allow-violations"]) for d in (long, short)]
    return (runs[0].wall - runs[1].wall) / ((long - short) / dt), runs


def load_text(runs: list[Run]) -> str:
    return (f"foreign load {runs_text([r.foreign for r in runs], '.2f')} CPUs, "
            f"steal {runs_text([r.steal for r in runs], '.3f')} CPUs")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "pendulum-8-link.toml"))
    parser.add_argument("--one", default=str(ROOT / "scenarios" / "pendulum.toml"), help="one of its loops, alone")
    parser.add_argument("--sim-long", type=float, default=60.0, help="simulated seconds of the long ncs sim runs")
    parser.add_argument("--up-long", type=float, default=10.0, help="simulated seconds of the ncs up runs")
    parser.add_argument("--short", type=float, default=1.0, help="simulated seconds of the short runs (start-up)")
    parser.add_argument("--repeat", type=int, default=2, help="rounds; medians are reported")
    args = parser.parse_args()

    from ncs import scenario as scenario_module

    sc, _ = scenario_module.load(args.scenario)
    n, dt = sc.network.loops, sc.dt
    one_cost, many_cost, up_rate, sim_rate = [], [], [], []
    seen: dict[str, list[Run]] = {"one": [], "many": [], "up": []}
    for r in range(args.repeat):
        order = ["one", "many", "up"] if r % 2 == 0 else ["up", "many", "one"]
        for variant in order:
            if variant == "one":
                # N times as long: the same loop-ticks as the N loops' run, start-up as small beside it
                cost, runs = sim_cost(args.one, n * args.sim_long, args.short, dt)
                one_cost.append(cost)
            elif variant == "many":
                cost, runs = sim_cost(args.scenario, args.sim_long, args.short, dt)
                many_cost.append(cost)
                sim_rate.append(1 / cost)
            else:
                runs = [run(["up", args.scenario, "--set", f"duration={args.up_long}", "--allow-violations"])]
                up_rate.append(float(runs[0].summary["transport"]["ticks_per_s"]))
            seen[variant] += runs
        print(f"round {r + 1}: one loop {one_cost[-1] * 1e6:.1f} µs/tick, {n} loops {many_cost[-1] * 1e6:.1f} µs/tick, "
              f"ncs up {up_rate[-1]:,.0f} ticks/s", file=sys.stderr)
    a = n * med(one_cost) / med(many_cost)
    b = med(up_rate) / med(sim_rate)
    print(f"{sc.name}: {n} loops, dt {dt} s; {args.repeat} rounds, alternated; medians")
    print(f"(a) ncs sim, {n} loops vs {n} x one loop ({Path(args.one).name}): {n} x {med(one_cost) * 1e6:.1f} µs/tick "
          f"/ {med(many_cost) * 1e6:.1f} µs/tick = {a:.2f}  (goal >= 0.8; runs {args.sim_long:g} s, "
          f"{n * args.sim_long:g} s for one loop, less {args.short:g} s)")
    print(f"    one loop: {load_text(seen['one'])}")
    print(f"    {n} loops: {load_text(seen['many'])}")
    print(f"(b) ncs up vs ncs sim, {n} loops, no recording: {med(up_rate):,.0f} / {med(sim_rate):,.0f} ticks/s = {b:.3f}"
          f"  (goal >= 0.3; up: go to summary over {args.up_long:g} s, runs {runs_text(up_rate)} ticks/s)")
    print(f"    ncs up: {load_text(seen['up'])}")


if __name__ == "__main__":
    main()
