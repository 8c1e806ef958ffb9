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
later acknowledgement holds its mode until then (`SensorRole.hold`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction

from ncs.network.base import DelayBound, Delivered, Offer, SharedNetwork
from ncs.roles.frames import ChannelFrame, Delivery, Packet, SensorFrame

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
    `headers[i]` its mode-header bits, `priorities[i]` its network priority."""

    name = "network"

    def __init__(self, network: SharedNetwork, ports: Sequence[LoopPort], modes: Sequence[int],
                 headers: Sequence[int], priorities: Sequence[int]) -> None:
        self.network = network
        self.ports = list(ports)
        self._modes = list(modes)
        self._headers = list(headers)
        self._priorities = list(priorities)
        self.queue_max = 0  # the most packets in the network at once (offered, not yet delivered)
        self._stepped = -1  # the last tick stepped
        self._last: list[dict[int, int]] = [{} for _ in self.ports]  # per loop and slot, its latest packet's tick sent
        # per loop, (slot, tick due) of the packets delivered at the last tick stepped or the next
        self._recent: list[list[tuple[int, int]]] = [[] for _ in self.ports]
        self._queued = 0  # the loops' packets in the network now
        # what every tick without an offer, a packet in the network or a recent delivery returns
        self._idle: tuple[list[ChannelFrame], list[list[Hold]]] = ([ChannelFrame(())] * len(self.ports),
                                                                   [[] for _ in self.ports])

    def step(self, tick: int, sensors: Sequence[SensorFrame]) -> tuple[list[ChannelFrame], list[list[Hold]]]:
        """Offer every loop's packets sent at `tick`; per loop its frame (deliveries due at tick + 1)
        and the holds of its modes whose acknowledgement comes later than the tick after delivery
        (both the caller's to read, not to change)."""
        if not self._queued and not any(f.packets for f in sensors) and not any(self._recent):
            # nothing in the network and nothing offered: the model, stepped at some ticks only
            # (SharedNetwork.step), decides nothing now; most ticks of a run are such ticks
            self._stepped = tick
            return self._idle
        offers = []
        for loop, frame in enumerate(sensors):
            port = self.ports[loop]
            for p in frame.packets:
                port.in_network[(p.slot, tick)] = p
                self._last[loop][p.slot] = tick
                offers.append(Offer(loop, len(p.bits) + self._headers[loop],
                                    self._priorities[loop] * self._modes[loop] + p.slot))
        self._queued += len(offers)
        self.queue_max = max(self.queue_max, self._queued)
        step = self.network.step(tick, offers)
        self._queued -= len(step.dropped) + len(step.delivered)
        for d in step.dropped:
            slot = d.offer.priority - self._priorities[d.offer.loop] * self._modes[d.offer.loop]
            port = self.ports[d.offer.loop]
            port.in_network.pop((slot, d.sent))
            port.fates[(slot, d.sent)] = Fate(dropped=d.reason)
            port.drops[d.reason] = port.drops.get(d.reason, 0) + 1
        frames: list[list[Delivery]] = [[] for _ in self.ports]
        holds: list[list[Hold]] = [[] for _ in self.ports]
        self._recent = [[(s, due) for s, due in recent if due >= tick] for recent in self._recent]
        for done in step.delivered:
            self._deliver(done, frames, holds)
        self._stepped = tick
        return [ChannelFrame(tuple(f)) for f in frames], holds

    def _deliver(self, d: Delivered, frames: list[list[Delivery]], holds: list[list[Hold]]) -> None:
        loop = d.offer.loop
        port = self.ports[loop]
        slot = d.offer.priority - self._priorities[loop] * self._modes[loop]
        packet = port.in_network.pop((slot, d.sent))
        port.fates[(slot, d.sent)] = Fate(tick=d.tick, delay=d.delay, acked=d.acked)
        port.due.setdefault(d.tick, []).append((packet, d.sent))
        port.airtime += self.network.airtime(d.offer.bits)
        port.delivered += 1
        frames[loop].append(Delivery(slot, packet.bits))
        self._recent[loop].append((slot, d.tick))
        if d.acked > d.tick + 1:  # the sensor reads the delivery at tick + 1 (ncs.roles.dataflow)
            holds[loop].append(Hold(slot, d.sent, d.acked))

    def quiet_through(self, loop: int, promise: tuple[int, ...], blocked: int, most: int) -> int:
        """The last tick through which loop `loop`'s sensor frames certainly hold no packet, from its
        promise per channel mode (ncs.roles.promises), as `ChannelRole.quiet_through` reads it, with
        what the queue has decided only: the model decides a delivery one tick ahead, so after tick t
        a packet still in the network arrives at t + 2 at the earliest, and no later decision is
        assumed. A blocked mode (its packet in flight) is quiet through its delivery, but no later
        than its give-up tick (`most` = the loop's D after it left); a packet of the mode still in the
        network, or delivered too recently for the promise to know of it, ends the mode's promise
        there (its delivery moves z). `ncs up`'s network node resolves each loop's windows with it."""
        port, horizon = self.ports[loop], self._stepped + 2
        due_first: dict[int, int] = {}  # per slot, the earliest tick a packet of it is (or may be) due at
        for slot, due in [(slot, horizon) for slot, _ in port.in_network] + self._recent[loop]:
            due_first[slot] = min(due_first.get(slot, due), due)

        def quiet(slot: int, promised: int) -> int:
            first = due_first.get(slot)
            if promised == blocked:
                sent = self._last[loop].get(slot, -1)
                fate = port.fates.get((slot, sent))
                if fate is not None and not fate.dropped:
                    return -1  # delivered already: the promise does not know of it yet
                promised = sent + most  # dropped (given up D + 1 ticks after it left), or still queued
            return promised if first is None else min(promised, first)

        return min((quiet(slot, promised) for slot, promised in enumerate(promise)), default=-1)

    def close(self) -> None:
        pass
