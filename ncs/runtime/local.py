"""`ncs sim`: every role of a scenario in this process, over the in-memory transport."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ncs.record.report import run_summary
from ncs.record.summary import RunSummary
from ncs.roles.dataflow import ORDER
from ncs.roles.monitor import Monitor, ViolationListener
from ncs.runtime.roster import make_role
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
