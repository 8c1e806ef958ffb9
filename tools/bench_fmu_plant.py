"""Per-tick cost of the FMU plant against the native linear plant, measured in one run.

    .venv/bin/python tools/bench_fmu_plant.py [--ticks 20000] [--repeats 5]

Both plants advance the paper's pendulum with the same u and w every tick (the FMU: one SetReal,
one DoStep with its RK4 sub-steps, one GetReal through FMPy). Best of several repeats, taken
alternately, so that both see the same machine state; then the whole `ncs sim` run of
pendulum.toml against fmu-pendulum.toml.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

from ncs import scenario
from ncs.plants import Plant
from ncs.plants.fmu import FmuPlant
from ncs.plants.linear import LinearPlant
from ncs.plants.model import design_for
from ncs.runtime.local import simulate
from ncs.scheme import design

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def per_tick(plant: Plant, ticks: int) -> float:
    """Seconds per advance(), from a small angle, with a bounded input so the state stays finite."""
    plant.reset()
    u, w = (0.0,), (0.01, -0.01, 0.01, -0.01)
    start = time.perf_counter()
    for k in range(ticks):
        if k % 200 == 0:
            plant.reset()  # keep the open-loop pendulum near upright; cost of reset included, rarely
        plant.advance(u, w)
    return (time.perf_counter() - start) / ticks


def best(measure: Callable[[], float], repeats: int) -> float:
    return min(measure() for _ in range(repeats))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()

    lin_sc, _ = scenario.load(SCENARIOS / "pendulum.toml")
    fmu_sc, _ = scenario.load(SCENARIOS / "fmu-pendulum.toml")
    native = LinearPlant(design.build(lin_sc).model, lin_sc.plant.x0)
    fmu = FmuPlant.from_scenario(fmu_sc.plant, fmu_sc.dt)
    try:
        native_s, fmu_s = [], []
        for _ in range(args.repeats):
            native_s.append(per_tick(native, args.ticks))
            fmu_s.append(per_tick(fmu, args.ticks))
    finally:
        fmu.close()
    n, f = min(native_s), min(fmu_s)
    print(f"plant.advance, best of {args.repeats} x {args.ticks} ticks:")
    print(f"  native linear plant  {n * 1e6:8.2f} us/tick")
    print(f"  FMU plant (FMPy)     {f * 1e6:8.2f} us/tick   (dt {fmu_sc.dt:g} s, RK4 max_step 0.001 s: 5 sub-steps)")
    print(f"  ratio FMU / native   {f / n:8.2f}")

    def sim_time(sc: scenario.Scenario) -> float:
        start = time.perf_counter()
        simulate(design_for(sc))
        return time.perf_counter() - start

    lin_run = best(lambda: sim_time(lin_sc), args.repeats)
    fmu_run = best(lambda: sim_time(fmu_sc), args.repeats)
    ticks = lin_sc.ticks
    print(f"ncs sim, {ticks} ticks, best of {args.repeats}:")
    print(f"  pendulum.toml        {lin_run * 1e3:8.1f} ms  ({ticks / lin_run:8.0f} ticks/s)")
    print(f"  fmu-pendulum.toml    {fmu_run * 1e3:8.1f} ms  ({ticks / fmu_run:8.0f} ticks/s)")
    print(f"  ratio FMU / native   {fmu_run / lin_run:8.2f}")


if __name__ == "__main__":
    main()
