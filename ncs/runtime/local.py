"""`ncs sim`: every role of a scenario in this process, over the in-memory transport (many loops:
on one shared network, `simulate_network`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from ncs.errors import ScenarioError
from ncs.network import fixed_point
from ncs.network.base import DelayBound
from ncs.plants.model import loop_designs
from ncs.record.report import loop_bounds, loops_summary, network_summary, run_summary
from ncs.record.summary import LoopsSummary, RunSummary
from ncs.roles.dataflow import ORDER
from ncs.roles.monitor import Monitor, ViolationListener
from ncs.roles.network import LoopPort, NetworkRole
from ncs.runtime.roster import make_role, single_loop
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


def network_designs(design: Design) -> list[Design]:
    """The design of every loop on the network of `design`'s scenario, refusing what a shared
    network cannot run (a loop's own loss, an adversary of one loop's channel)."""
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
    return designs


def shared_network(design: Design, designs: list[Design]) -> tuple[NetworkRole, list[DelayBound]]:
    """The network role of `design`'s [network] carrying `designs`' loops, with every flow's derived bound."""
    sc = design.scenario
    net = sc.network
    bounds = loop_bounds(net, designs)
    ports, first = [], 0
    for d in designs:
        modes = len(d.channel_modes)
        ports.append(LoopPort(bounds=tuple(bounds[first:first + modes])))
        first += modes
    role = NetworkRole(fixed_point.model(net, len(designs), sc.dt, sc.seed), ports,
                       [len(d.channel_modes) for d in designs], [d.header_bits for d in designs],
                       [net.priority(n) for n in range(len(designs))])
    return role, bounds


@dataclass
class SharedLoops:
    """Many loops' monitors on one shared network, and the network role that carries their packets:
    what `ncs sim` steps, and what `ncs up`'s recorder replays from the loops' logged frames."""

    design: Design
    designs: list[Design]
    network: NetworkRole
    bounds: list[DelayBound]  # every flow's derived bound, loop by loop, mode by mode
    monitors: list[Monitor]

    @classmethod
    def build(cls, design: Design, designs: list[Design]) -> SharedLoops:
        role, bounds = shared_network(design, designs)
        return cls(design, designs, role, bounds, [Monitor(d, network=port) for d, port in zip(designs, role.ports)])

    def result(self) -> NetworkSimResult:
        """Each loop's result and summary, and the network's."""
        sc, net = self.design.scenario, self.design.scenario.network
        runs = [SimResult(d, m, replace(run_summary(d, m), delay=f"shared {net.kind}"))
                for d, m in zip(self.designs, self.monitors)]
        summary = loops_summary(sc, [r.summary for r in runs],
                                network_summary(sc, self.network, self.designs, self.monitors, self.bounds))
        return NetworkSimResult(runs, self.network, self.bounds, summary)


def simulate_network(design: Design) -> NetworkSimResult:
    """`ncs sim` of a scenario with a [network] shared by its loops (docs/network.md): every loop's
    roles and monitor in this process, one network in place of the loops' channels."""
    sc = design.scenario
    designs = network_designs(design)
    if sc.network.kind == "ideal":  # each loop on its own channel: independent runs
        runs = [simulate(d) for d in designs]
        return NetworkSimResult(runs, None, [], loops_summary(sc, [r.summary for r in runs], None))
    shared = SharedLoops.build(design, designs)
    loops = [{name: make_role(name, d) for name in ORDER if name != "channel"} for d in designs]
    try:
        memory.run_shared(loops, shared.network, sc.ticks, [m.observe for m in shared.monitors])
    finally:
        for roles in loops:
            for r in roles.values():
                r.close()
    return shared.result()
