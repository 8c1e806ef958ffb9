"""The roster of a run: every role's name, and how each is built from a design.

One place maps a role name to its object, for the in-process runner and for a role's own
process alike; the launcher and the nodes take the list of names from here, and (`Roster`) the
nodes of a distributed run with who reads whose frames on which key.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

from ncs.errors import ScenarioError
from ncs.plants import disturbance
from ncs.plants.linear import LinearPlant
from ncs.roles.channel import ChannelRole
from ncs.roles.controller import ControllerRole
from ncs.roles.dataflow import INPUTS, ORDER, Role
from ncs.roles.plant import PlantRole, disturbance_for
from ncs.roles.sensor import SensorRole
from ncs.scenario import Scenario
from ncs.scheme.design import Design

RECORDER = "recorder"  # the node that records the run and sums it up (ncs.runtime.recorder)
ROLES = (*ORDER, RECORDER)  # the processes of a distributed run of one loop
NETWORK = "network"  # the node of many loops' shared network, in place of every loop's channel
MAX_LOOPS = 80  # loops `ncs up` runs at most: a seal names its signer in one byte (ncs.transport.zenoh)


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


def member(role: str, loop: int | None) -> str:
    """A node's name: the role's, and for a loop of many `role.<loop>` (e.g. sensor.1)."""
    return role if loop is None else f"{role}.{loop}"


def parse_member(name: str) -> tuple[str, int | None]:
    """(role, loop) of a node's name; loop None for one loop's roles, the network and the recorder."""
    role, dot, loop = name.partition(".")
    return (role, int(loop)) if dot and loop.isdigit() else (name, None)


def describe(name: str) -> str:
    """A node in a message: "role sensor", or "role sensor of loop 1"."""
    role, loop = parse_member(name)
    return f"role {role}" if loop is None else f"role {role} of loop {loop}"


@dataclass(frozen=True)
class Edge:
    """One input of a node: the frames `producer` publishes on `topic` (key ncs/<run>/<producer>/<topic>),
    read with lookahead `lag`, of the frame type of role `kind` (the name the consumer's step reads)."""

    producer: str
    topic: str
    lag: int
    kind: str


@dataclass(frozen=True)
class Roster:
    """The nodes of a distributed run and its dataflow over the keys.

    One loop (`loops` 0): today's roles, each reading its producers' key `frame` (ncs.roles.dataflow).
    Many loops (network.loops, [network]): loop i's roles are `role.i`, reading loop i's keys only;
    with a shared network (`shared`) one node `network` replaces every loop's channel: it reads every
    loop's sensor and publishes loop i's deliveries on `frame.i` (to loop i's controller) and its
    holds on `hold.i` (to loop i's sensor, lookahead 2: a hold first matters at the tick after the
    sensor learns of the delivery, ncs.roles.network). The recorder reads every node's log but the
    network's: it replays the network from the sensors' logs, as `ncs sim` runs it."""

    loops: int = 0
    shared: bool = False

    @classmethod
    def of(cls, sc: Scenario) -> Roster:
        if sc.network.loops > MAX_LOOPS:
            raise ScenarioError(f"network.loops = {sc.network.loops}: ncs up runs at most {MAX_LOOPS} loops "
                                "(3 processes each); run more with ncs sim")
        net = sc.network
        return cls(net.loops, net.kind != "ideal") if net.shared else cls()

    def loop_roles(self) -> tuple[str, ...]:
        return tuple(r for r in ORDER if not (self.shared and r == "channel"))

    @property
    def members(self) -> tuple[str, ...]:
        """Every node, in the order the launcher starts them (the recorder last)."""
        if not self.loops:
            return ROLES
        nodes = [member(r, i) for i in range(self.loops) for r in self.loop_roles()]
        return (*nodes, *([NETWORK] if self.shared else []), RECORDER)

    def inputs(self, name: str) -> tuple[Edge, ...]:
        if name == RECORDER:
            return ()
        if name == NETWORK:
            return tuple(Edge(member("sensor", i), "frame", 0, "sensor") for i in range(self.loops))
        role, loop = parse_member(name)
        edges = []
        for src, lag in INPUTS[role].items():
            if self.shared and src == "channel":
                edges.append(Edge(NETWORK, f"frame.{loop}", lag, "channel"))
            else:
                edges.append(Edge(member(src, loop), "frame", lag, src))
        if self.shared and role == "sensor":
            edges.append(Edge(NETWORK, f"hold.{loop}", 2, "hold"))
        return tuple(edges)

    def logs(self, name: str) -> bool:
        """Whether the node sends the recorder its frames."""
        return name not in (RECORDER, NETWORK)

    def readers(self, name: str) -> set[str]:
        """The nodes subscribed to `name`'s frames (and the recorder to its logs)."""
        out = {m for m in self.members if any(e.producer == name for e in self.inputs(m))}
        return out | ({RECORDER} if self.logs(name) else set())

    def neighbours(self, name: str) -> set[str]:
        """The nodes `name` exchanges messages with: its producers and readers; the recorder reads all that log."""
        if name == RECORDER:
            return {m for m in self.members if self.logs(m)}
        return {e.producer for e in self.inputs(name)} | self.readers(name)

    def keys(self) -> set[tuple[str, str]]:
        """(producer, topic) of every key a node may be blocked on, but the recorder's logs."""
        return {(e.producer, e.topic) for m in self.members for e in self.inputs(m)}
