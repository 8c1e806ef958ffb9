"""Runners: wire the roles of a scenario to a transport and run them."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ncs import design as design_mod
from ncs.dataflow import ORDER, Role
from ncs.design import Design
from ncs.plants import disturbance
from ncs.plants.linear import LinearPlant
from ncs.report import run_summary
from ncs.roles.channel import ChannelRole
from ncs.roles.controller import ControllerRole
from ncs.roles.monitor import Monitor
from ncs.roles.plant import PlantRole
from ncs.roles.sensor import SensorRole
from ncs.scenario import Scenario
from ncs.transport import memory

if TYPE_CHECKING:
    from ncs.launcher import LaunchOptions, LaunchResult
    from ncs.node import NodeOptions


def make_plant(design: Design) -> PlantRole:
    sc = design.scenario
    draw = disturbance.make(design, sc.seed)
    if sc.plant.kind == "fmu":
        from ncs.plants.fmu import FmuPlant  # lazy: fmpy is imported for FMU scenarios only

        return PlantRole(FmuPlant.from_scenario(sc.plant, sc.dt), draw)
    return PlantRole(LinearPlant(design.model, sc.plant.x0), draw)


def make_role(name: str, design: Design) -> Role:
    if name == "plant":
        return make_plant(design)
    if name == "sensor":
        return SensorRole(design)
    if name == "channel":
        return ChannelRole(design)
    if name == "controller":
        return ControllerRole(design)
    raise ValueError(f"unknown role {name!r}; the roles are plant, sensor, channel, controller")


@dataclass
class SimResult:
    design: Design
    monitor: Monitor
    summary: dict[str, Any]


def simulate(scenario: Scenario, observers: Sequence[memory.Observer] = ()) -> SimResult:
    """`ncs sim`: every role in this process over the in-memory transport.

    `observers` (e.g. a recorder) see every tick's frames after the monitor has."""
    design = design_mod.build(scenario)
    roles = {name: make_role(name, design) for name in ORDER}
    monitor = Monitor(design)

    def observe_all(tick: int, frames: dict[str, object]) -> None:
        monitor.observe(tick, frames)
        for other in observers:
            other(tick, frames)

    try:
        memory.run(roles, scenario.ticks, observe_all if observers else monitor.observe)
    finally:
        for role in roles.values():
            role.close()
    return SimResult(design, monitor, run_summary(design, monitor))


def run_distributed(scenario: Scenario, options: LaunchOptions) -> LaunchResult:
    """`ncs up`: every role its own process over Zenoh (see ncs.launcher)."""
    from ncs.launcher import launch

    return launch(scenario, options)


def run_role(name: str, scenario: Scenario, scenario_text: str, options: NodeOptions) -> int:
    """`ncs role`: one role of a distributed run in this process (see ncs.node)."""
    from ncs.node import run_node

    return run_node(name, scenario, scenario_text, options)
