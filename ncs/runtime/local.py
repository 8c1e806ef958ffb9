"""`ncs sim`: every role of a scenario in this process, over the in-memory transport (many loops:
on one shared network, `simulate_network`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ncs.errors import ScenarioError
from ncs.network import fixed_point
from ncs.network.base import DelayBound
from ncs.plants.disturbance import DISTURBANCES
from ncs.plants.model import loop_designs
from ncs.record.report import loop_bounds, loops_summary, run_summary, shared_summary
from ncs.record.summary import LoopsSummary, RunSummary
from ncs.roles.dataflow import ORDER
from ncs.roles.monitor import Monitor, ViolationListener
from ncs.roles.network import NetworkRole, per_loop, shared_role
from ncs.runtime.roster import make_role, single_loop
from ncs.scheme.design import Design
from ncs.transport import memory

if TYPE_CHECKING:
    from ncs.record.mcap import LoopsRecorder


@dataclass
class SimResult:
    design: Design
    monitor: Monitor
    summary: RunSummary


def simulate(design: Design, observers: Sequence[memory.Observer] = (),
             on_violation: ViolationListener | None = None) -> SimResult:
    """`ncs sim`: every role in this process over the in-memory transport.

    `observers` (e.g. a recorder) see every tick's frames after the monitor has; `on_violation`
    (a recorder's `violation`) hears every case the monitor counts against a guarantee."""
    scenario = design.scenario
    single_loop(scenario, "this command")
    monitor = Monitor(design, on_violation=on_violation)

    def observe_all(tick: int, frames: dict[str, object]) -> None:
        monitor.observe(tick, frames)
        for other in observers:
            other(tick, frames)

    resimulate(design, scenario.ticks, observe_all if observers else monitor.observe)
    return SimResult(design, monitor, run_summary(design, monitor))


def resimulate(design: Design, ticks: int, observe: memory.Observer) -> None:
    """The run's roles in this process through ticks 0 .. ticks-1, `observe` seeing each tick's frames
    (`ncs analyze` of a recording of every Nth tick re-simulates with it)."""
    roles = {name: make_role(name, design) for name in ORDER}
    try:
        memory.run(roles, ticks, observe)
    finally:
        for role in roles.values():
            role.close()


@dataclass
class NetworkSimResult:
    """Many loops on one network: each loop's own result, and the network that carried them."""

    loops: list[SimResult]
    network: NetworkRole | None  # None: kind = "ideal", each loop on its own channel
    bounds: list[DelayBound]  # every flow's derived bound, loop by loop, mode by mode
    summary: LoopsSummary


@dataclass(frozen=True)
class Loops:
    """The loops of a run of many (`loops_of`): the run's design, each loop's, and every flow's
    derived bound on the shared network (loop by loop, mode by mode; none on "ideal")."""

    design: Design
    designs: list[Design]
    bounds: list[DelayBound]


def loops_of(design: Design) -> Loops:
    """The loops of `design`'s scenario on its network, checked: a ScenarioError naming the key of
    a loop that cannot run there."""
    sc = design.scenario
    designs = loop_designs(design)
    for n, d in enumerate(designs):
        where = f"loop[{n}]: " if sc.loop else ""
        if sc.network.kind != "ideal" and d.scenario.channel.lossy:
            raise ScenarioError(f'{where}channel.loss: with network.kind = "{sc.network.kind}" the network drops '
                                "packets by its own rules (a full buffer); leave channel.loss out")
        if DISTURBANCES.find(d.scenario.plant.disturbance.kind).shadows_roles:
            raise ScenarioError(f'{where}plant.disturbance.kind = "{d.scenario.plant.disturbance.kind}": it plays '
                                "against one loop's own channel, not against many loops or a shared network; "
                                "choose another disturbance")
    return Loops(design, designs, [] if sc.network.kind == "ideal" else loop_bounds(sc.network, designs))


def simulate_network(design: Design | Loops, recorder: LoopsRecorder | None = None,
                     observers: Sequence[memory.Observer] = ()) -> NetworkSimResult:
    """`ncs sim` of a scenario with a [network] shared by its loops (docs/network.md): every loop's
    roles and monitor in this process, one network in place of the loops' channels. `recorder`
    (`loops_recorder` of the same loops) records every loop and the network; `observers` (a pacer,
    a signal check) see the last loop's frames of every tick, after the recorder has the tick whole."""
    loops = design if isinstance(design, Loops) else loops_of(design)
    sc, designs, bounds = loops.design.scenario, loops.designs, loops.bounds
    heard = [None if recorder is None else recorder.violation(n) for n in range(len(designs))]
    seen: list[list[memory.Observer]] = [[] if recorder is None else [recorder.observer(n)] for n in range(len(designs))]
    seen[-1].extend(observers)
    if sc.network.kind == "ideal":  # each loop on its own channel: independent runs, stepped side by side
        monitors = [Monitor(d, on_violation=h) for d, h in zip(designs, heard)]
        roles = [{name: make_role(name, d) for name in ORDER} for d in designs]
        _run(roles, lambda: memory.run_each(roles, sc.ticks, _observers(monitors, seen)))
        runs = [SimResult(d, m, run_summary(d, m)) for d, m in zip(designs, monitors)]
        return NetworkSimResult(runs, None, [], loops_summary(sc, [r.summary for r in runs], None))
    role = shared_role(sc.network, designs, bounds, fixed_point.model(sc.network, len(designs), sc.dt, sc.seed),
                       None if recorder is None else recorder.network)
    monitors = [Monitor(d, network=port, on_violation=h) for d, port, h in zip(designs, role.ports, heard)]
    roles = [{name: make_role(name, d) for name in ORDER if name != "channel"} for d in designs]
    try:
        _run(roles, lambda: memory.run_shared(roles, role, sc.ticks, _observers(monitors, seen)))
    finally:
        role.close()  # the network's own (ns-3's simulator)
    summaries, summary = shared_summary(sc, designs, monitors, role, bounds)
    return NetworkSimResult([SimResult(d, m, r) for d, m, r in zip(designs, monitors, summaries)], role, bounds,
                            summary)


def loops_recorder(loops: Loops, path: Path | None, text: str) -> LoopsRecorder:
    """The MCAP writer of a run of `loops` to `path` (None: a live server alone); `text`: the scenario as written."""
    from ncs.record.mcap import LoopsRecorder  # lazy: the MCAP writer only to record

    return LoopsRecorder(path, loops.design, loops.designs, per_loop(loops.bounds, loops.designs), text)


def _observers(monitors: Sequence[Monitor], others: Sequence[Sequence[memory.Observer]]) -> list[memory.Observer]:
    """Loop i's observer: its monitor, then `others[i]` (its recorder)."""
    def both(monitor: Monitor, rest: Sequence[memory.Observer]) -> memory.Observer:
        if not rest:
            return monitor.observe

        def observe(tick: int, frames: dict[str, object]) -> None:
            monitor.observe(tick, frames)
            for other in rest:
                other(tick, frames)
        return observe

    return [both(m, rest) for m, rest in zip(monitors, others)]


def _run(loops: Sequence[dict[str, Any]], run: Callable[[], None]) -> None:
    """`run` the loops' roles, closed however it ends."""
    try:
        run()
    finally:
        for roles in loops:
            for r in roles.values():
                r.close()
