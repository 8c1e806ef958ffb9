"""Ticks per second of `ncs sim` on the pendulum, and where a tick's time goes, from one run.

    .venv/bin/python tools/bench_sim.py [--seconds 200]

Prints the in-process rate (wall and CPU), then runs the same loop again with a clock around
each role's step, so a reader can tell the engine from the machine's load.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ncs import scenario
from ncs.plants.model import design_for
from ncs.roles.dataflow import ORDER, Role
from ncs.runtime.local import simulate
from ncs.runtime.roster import make_role
from ncs.scheme import design
from ncs.transport import memory
from ncs.verdict.monitor import Monitor

ROOT = Path(__file__).resolve().parent.parent


class Timed:
    """A role, or the monitor, with the time spent in its step added up."""

    def __init__(self, step: object) -> None:
        self._step = step
        self.seconds = 0.0

    def step(self, *args: object) -> object:
        start = time.perf_counter()
        out = self._step(*args)  # type: ignore[operator]
        self.seconds += time.perf_counter() - start
        return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=200.0, help="simulated seconds (pendulum, dt 0.005)")
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "pendulum.toml"))
    args = parser.parse_args()
    sc, _ = scenario.load(args.scenario, [f"duration={args.seconds}"])

    wall, cpu = time.perf_counter(), time.process_time()
    simulate(design_for(sc))
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    print(f"ncs sim {Path(args.scenario).name}: {sc.ticks} ticks in {wall:.3f} s: "
          f"{sc.ticks / wall:,.0f} ticks/s wall, {sc.ticks / cpu:,.0f} ticks/s of CPU")

    d = design.build(sc)
    timed = {name: Timed(make_role(name, d).step) for name in ORDER}
    monitor = Timed(Monitor(d).observe)
    roles: dict[str, Role] = timed  # type: ignore[assignment]
    memory.run(roles, sc.ticks, monitor.step)
    parts = {**timed, "monitor": monitor}
    total = sum(p.seconds for p in parts.values())
    print("per tick: " + ", ".join(f"{name} {p.seconds / sc.ticks * 1e6:.1f} us ({p.seconds / total:.0%})"
                                   for name, p in parts.items()))


if __name__ == "__main__":
    main()
