"""The shared-network role: every loop's channel replaced by one network (ncs.network, docs/network.md).

Each tick it takes the packets every loop's sensor sent at that tick, offers them to the
network model (`SharedNetwork.step`: loop, payload bits with the mode header, priority) and
emits, per loop, the deliveries due at the next tick: the channel's lookahead of one, so each
loop's controller reads it exactly as it reads its own channel's frame. A loop's mode s offers
at priority `network.priority(loop) x modes + s`, the flows `ncs.network.fixed_point` bounds.

What it records, per loop and packet (`LoopPort`): the tick it was delivered at with its exact
delay, or why it was dropped; each loop's monitor reads its fates there instead of replaying a
channel of its own (the network is shared: no loop alone could replay it). It also says when
each acknowledgement reaches the sensor (`Delivered.acked`, the model's reverse path): the
sensor learns of a delivery at the tick after it at the earliest (ncs.roles.dataflow), and a
later acknowledgement holds its mode until then (`SensorRole.hold`). A model that learns of an
acknowledgement only as it arrives (ns-3: `Delivered.acked` None) holds the mode one tick past
each step's horizon until a step's `acked` says when it came: the same holds as if it had been
known at the delivery, never a promise of what the model has not decided yet.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import TYPE_CHECKING

from ncs.network.base import DelayBound, Delivered, Offer, SharedNetwork, Step
from ncs.roles.frames import ChannelFrame, Delivery, Packet, SensorFrame

if TYPE_CHECKING:
    from ncs.scenario import Network
    from ncs.scheme.design import Design

PENDING = "pending"  # a packet still in the network: delivery tick not known yet


@dataclass(frozen=True)
class Fate:
    """A packet's end in the network: delivered at `tick` after `delay` s and acknowledged at `acked`,
    or `dropped` (the reason)."""

    tick: int | None = None
    delay: Fraction | None = None
    acked: int | None = None  # the tick its acknowledgement reaches the sensor
    dropped: str = ""


@dataclass(frozen=True)
class Hold:
    """Mode `slot` of a loop waits for the acknowledgement of its packet sent at `sent` until `until`."""

    slot: int
    sent: int
    until: int


@dataclass
class LoopPort:
    """One loop's view of the shared network: the fate of each of its packets, by (slot, sent tick),
    and the packets delivered at each tick in delivery order. What its monitor reads (ncs.roles.monitor)."""

    bounds: tuple[DelayBound, ...]  # per channel mode, the worst-case delay derived for its flow
    fates: dict[tuple[int, int], Fate] = field(default_factory=dict)
    due: dict[int, list[tuple[Packet, int]]] = field(default_factory=dict)
    in_network: dict[tuple[int, int], Packet] = field(default_factory=dict)
    airtime: Fraction = Fraction(0)  # s the network spent transmitting the loop's packets
    delivered: int = 0
    drops: dict[str, int] = field(default_factory=dict)  # by reason

    def carry(self, tick: int, packet: Packet) -> int | str | None:
        """The tick `packet` sent at `tick` is due at, None when it was dropped, PENDING while unknown."""
        fate = self.fates.get((packet.slot, tick))
        if fate is None:
            return PENDING
        return None if fate.dropped else fate.tick

    def arrivals(self, tick: int) -> list[tuple[Packet, int]]:
        """The packets delivered at `tick`, in delivery order, each with the tick it was sent at."""
        return self.due.pop(tick, [])

    def fate(self, slot: int, sent: int) -> Fate | None:
        return self.fates.get((slot, sent))


class NetworkRole:
    """The shared network of `len(ports)` loops; `modes[i]` channel modes in loop i,
    `headers[i]` its mode-header bits, `priorities[i]` its network priority. `on_step` (a
    recorder's `network`) hears every tick's step once the role has booked it."""

    name = "network"

    def __init__(self, network: SharedNetwork, ports: Sequence[LoopPort], modes: Sequence[int],
                 headers: Sequence[int], priorities: Sequence[int],
                 on_step: Callable[[int, Step, NetworkRole], None] | None = None) -> None:
        self.network = network
        self.ports = list(ports)
        self._modes = list(modes)
        self._headers = list(headers)
        self._priorities = list(priorities)
        self._on_step = on_step
        self._unacked: dict[tuple[int, int, int], int] = {}  # (loop, slot, sent) -> delivery tick, ack unknown
        self.queue = 0  # packets in the network at the last step, its offers included (delivered ones too)
        self.queue_max = 0  # the most packets in the network at once (offered, not yet delivered)

    def slot(self, offer: Offer) -> int:
        """The channel mode of its loop an offer is a packet of (its priority is the flow's)."""
        return offer.priority - self._priorities[offer.loop] * self._modes[offer.loop]

    @property
    def airtime(self) -> Fraction:
        """s the network spent transmitting every loop's packets delivered so far."""
        return sum((p.airtime for p in self.ports), Fraction(0))

    def step(self, tick: int, sensors: Sequence[SensorFrame]) -> tuple[list[ChannelFrame], list[list[Hold]]]:
        """Offer every loop's packets sent at `tick`; per loop its frame (deliveries due at tick + 1)
        and the holds of its modes whose acknowledgement comes later than the tick after delivery."""
        offers = []
        for loop, frame in enumerate(sensors):
            port = self.ports[loop]
            for p in frame.packets:
                port.in_network[(p.slot, tick)] = p
                offers.append(Offer(loop, len(p.bits) + self._headers[loop],
                                    self._priorities[loop] * self._modes[loop] + p.slot))
        self.queue = sum(len(p.in_network) for p in self.ports)
        self.queue_max = max(self.queue_max, self.queue)
        step = self.network.step(tick, offers)
        for d in step.dropped:
            slot = self.slot(d.offer)
            port = self.ports[d.offer.loop]
            port.in_network.pop((slot, d.sent))
            port.fates[(slot, d.sent)] = Fate(dropped=d.reason)
            port.drops[d.reason] = port.drops.get(d.reason, 0) + 1
        frames: list[list[Delivery]] = [[] for _ in self.ports]
        holds: list[list[Hold]] = [[] for _ in self.ports]
        for done in step.delivered:
            self._deliver(done, frames, holds)
        self._acknowledge(tick, step, holds)
        if self._on_step is not None:
            self._on_step(tick, step, self)
        return [ChannelFrame(tuple(f)) for f in frames], holds

    def _deliver(self, d: Delivered, frames: list[list[Delivery]], holds: list[list[Hold]]) -> None:
        loop = d.offer.loop
        port = self.ports[loop]
        slot = self.slot(d.offer)
        packet = port.in_network.pop((slot, d.sent))
        port.fates[(slot, d.sent)] = Fate(tick=d.tick, delay=d.delay, acked=d.acked)
        port.due.setdefault(d.tick, []).append((packet, d.sent))
        port.airtime += self.network.airtime(d.offer.bits)
        port.delivered += 1
        frames[loop].append(Delivery(slot, packet.bits))
        if d.acked is None:
            self._unacked[(loop, slot, d.sent)] = d.tick
        elif d.acked > d.tick + 1:  # the sensor reads the delivery at tick + 1 (ncs.roles.dataflow)
            holds[loop].append(Hold(slot, d.sent, d.acked))

    def _acknowledge(self, tick: int, step: Step, holds: list[list[Hold]]) -> None:
        """The acknowledgements `step` says came back, and a hold to tick + 2 for each still out: the
        model has run to tick + 1, so one not back by then reaches the sensor at tick + 2 or later."""
        for a in step.acked:
            loop, slot = a.offer.loop, self.slot(a.offer)
            delivered = self._unacked.pop((loop, slot, a.sent))
            acked = max(delivered, a.tick)
            fate = self.ports[loop].fates[(slot, a.sent)]
            self.ports[loop].fates[(slot, a.sent)] = Fate(tick=fate.tick, delay=fate.delay, acked=acked)
            if acked > delivered + 1:
                holds[loop].append(Hold(slot, a.sent, acked))
        for loop, slot, sent in self._unacked:
            holds[loop].append(Hold(slot, sent, tick + 2))

    def close(self) -> None:
        self.network.close()


def shared_role(net: Network, designs: Sequence[Design], bounds: Sequence[DelayBound], network: SharedNetwork,
                on_step: Callable[[int, Step, NetworkRole], None] | None = None) -> NetworkRole:
    """The network role of `designs`' loops on `net` through `network` (its model, or a recording's
    steps replayed): loop i's port holds its modes' bounds, in order in `bounds` (loop by loop, mode by mode)."""
    ports = [LoopPort(bounds=b) for b in per_loop(bounds, designs)]
    return NetworkRole(network, ports, [len(d.channel_modes) for d in designs], [d.header_bits for d in designs],
                       [net.priority(n) for n in range(len(designs))], on_step)


def per_loop(bounds: Sequence[DelayBound], designs: Sequence[Design]) -> list[tuple[DelayBound, ...]]:
    """Every flow's bound, loop by loop and mode by mode, as each loop's modes' (none: none)."""
    found, first = [], 0
    for d in designs if bounds else ():
        found.append(tuple(bounds[first:first + len(d.channel_modes)]))
        first += len(d.channel_modes)
    return found
