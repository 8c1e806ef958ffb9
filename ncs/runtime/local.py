"""`ncs sim`: every role of a scenario in this process, over the in-memory transport (many loops:
on one shared network, `simulate_network`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from fractions import Fraction

from ncs.errors import ScenarioError
from ncs.network import fixed_point
from ncs.network.base import DelayBound
from ncs.plants.model import loop_designs
from ncs.record.report import loop_bounds, loops_summary, network_summary, run_summary
from ncs.record.summary import LoopsSummary, RunSummary
from ncs.roles.dataflow import ORDER
from ncs.roles.monitor import Monitor, ViolationListener
from ncs.roles.network import LoopPort, NetworkRole, RunBounds
from ncs.runtime.roster import make_role, single_loop
from ncs.scenario import Network
from ncs.scheme.design import Design
from ncs.transport import memory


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


def run_bounds(net: Network, designs: Sequence[Design], modes: Sequence[int]) -> RunBounds:
    """What each packet of the run is held to (ncs.roles.network.RunBounds): the network's analysis of
    the loops' flows at the sizes offered so far, and after a give-up with every flow's packets in the
    network at once (D + 1) dt apart at least, D its loop's (ncs.network.fixed_point.bounds)."""
    traffics = [fixed_point.traffic_of(d.scenario, d.channel_modes, d.header_bits) for d in designs]
    flows = fixed_point.loop_flows(net, traffics, designs[0].dt)
    timeouts = [d.scenario.max_delay_ticks + 1 for d in designs]
    spacing = [timeouts[f.loop] * Fraction(designs[0].dt) for f in flows]

    def derive(bits: Sequence[int], given_up: bool) -> list[DelayBound]:
        grown = [replace(f, bits=b) for f, b in zip(flows, bits)]
        return fixed_point.bounds(net, grown, spacing if given_up else None)

    return RunBounds(derive, [f.bits for f in flows], modes, timeouts)


def simulate_network(design: Design) -> NetworkSimResult:
    """`ncs sim` of a scenario with a [network] shared by its loops (docs/network.md): every loop's
    roles and monitor in this process, one network in place of the loops' channels."""
    sc = design.scenario
    designs = loop_designs(design)
    for n, d in enumerate(designs):
        where = f"loop[{n}]: " if sc.loop else ""
        if sc.network.kind != "ideal" and d.scenario.channel.lossy:
            raise ScenarioError(f'{where}channel.loss: with network.kind = "{sc.network.kind}" the network drops '
                                "packets by its own rules (a full buffer); leave channel.loss out")
        if d.scenario.plant.disturbance.kind == "adversarial":
            raise ScenarioError(f'{where}plant.disturbance.kind = "adversarial": it plays against one loop\'s own '
                                "channel, not against many loops or a shared network; choose another disturbance")
    if sc.network.kind == "ideal":  # each loop on its own channel: independent runs
        runs = [simulate(d) for d in designs]
        return NetworkSimResult(runs, None, [], loops_summary(sc, [r.summary for r in runs], None))
    net = sc.network
    bounds = loop_bounds(net, designs)
    modes = [len(d.channel_modes) for d in designs]
    ports, first = [], 0
    for n in modes:
        ports.append(LoopPort(bounds=tuple(bounds[first:first + n])))
        first += n
    role = NetworkRole(fixed_point.model(net, len(designs), sc.dt, sc.seed), ports, modes,
                       [d.header_bits for d in designs], [net.priority(n) for n in range(len(designs))],
                       run_bounds(net, designs, modes))
    monitors = [Monitor(d, network=port) for d, port in zip(designs, ports)]
    loops = [{name: make_role(name, d) for name in ORDER if name != "channel"} for d in designs]
    try:
        memory.run_shared(loops, role, sc.ticks, [m.observe for m in monitors])
    finally:
        for roles in loops:
            for r in roles.values():
                r.close()
    runs = [SimResult(d, m, replace(run_summary(d, m), delay=f"shared {net.kind}"))
            for d, m in zip(designs, monitors)]
    summary = loops_summary(sc, [r.summary for r in runs], network_summary(sc, role, designs, monitors, bounds))
    return NetworkSimResult(runs, role, bounds, summary)
