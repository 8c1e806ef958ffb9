"""The roster of a run: every role's name, and how each is built from a design.

One place maps a role name to its object, for the in-process runner and for a role's own
process alike; the launcher and the nodes take the list of names from here.
"""

from __future__ import annotations

import hashlib

from ncs.errors import ScenarioError
from ncs.plants import disturbance
from ncs.plants.linear import LinearPlant
from ncs.roles.channel import ChannelRole
from ncs.roles.controller import ControllerRole
from ncs.roles.dataflow import ORDER, Role
from ncs.roles.plant import PlantRole, disturbance_for
from ncs.roles.sensor import SensorRole
from ncs.scenario import Scenario
from ncs.scheme.design import Design

RECORDER = "recorder"  # the node that records the run and sums it up (ncs.runtime.recorder)
ROLES = (*ORDER, RECORDER)  # the processes of a distributed run


def scenario_hash(scenario: Scenario) -> str:
    """What every node of a run must agree on: the validated scenario, not its file's bytes."""
    return hashlib.sha256(scenario.model_dump_json().encode()).hexdigest()[:16]


def make_plant(design: Design) -> PlantRole:
    sc = design.scenario
    draw = disturbance_for(design)
    if sc.plant.kind == "fmu":
        from ncs.plants.fmu import FmuPlant  # lazy: fmpy is imported for FMU scenarios only

        return PlantRole(FmuPlant.from_scenario(sc.plant, sc.dt), draw, disturbance.on_state(design))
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


def single_loop(sc: Scenario, what: str) -> None:
    """`what` runs one loop on its own channel: a clear refusal of many loops or a shared network."""
    if sc.network.shared:
        raise ScenarioError(f"network: {what} runs one loop on its own channel, not network.loops = "
                            f'{sc.network.loops} on network.kind = "{sc.network.kind}"; run those with ncs sim')
