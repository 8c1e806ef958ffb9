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

Which bound each packet is held to (`RunBounds`, docs/network.md "After a give-up"): the one
derived for the flows' packets as the run has offered them so far, each flow at its largest (a
recovery packet after a give-up is longer than the design's g), and, from the first packet given
up on (its loop's time-out, D + 1 ticks after it left, passed undelivered), with the window of
packets a flow can then have in the network at once. The bound is fixed at the packet's offer,
from those sizes and that event alone, never from the queue it meets.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import TYPE_CHECKING

from ncs.network import fixed_point
from ncs.network.base import DelayBound, Delivered, Offer, SharedNetwork, Step
from ncs.roles.frames import ChannelFrame, Delivery, Packet, SensorFrame

if TYPE_CHECKING:
    from ncs.scenario import Network
    from ncs.scheme.design import Design

IDLE = Step()  # the step of a tick with nothing offered and nothing in the network
PENDING = "pending"  # a packet still in the network: delivery tick not known yet


@dataclass(frozen=True)
class Fate:
    """A packet's end in the network: delivered at `tick` after `delay` s and acknowledged at `acked`,
    or `dropped` (the reason)."""

    tick: int | None = None
    delay: Fraction | None = None
    acked: int | None = None  # the tick its acknowledgement reaches the sensor
    dropped: str = ""
    bound: DelayBound | None = None  # the bound it is held to, fixed at its offer (`RunBounds`)


@dataclass(frozen=True)
class Hold:
    """Mode `slot` of a loop waits for the acknowledgement of its packet sent at `sent` until `until`."""

    slot: int
    sent: int
    until: int


@dataclass
class LoopPort:
    """One loop's view of the shared network: the fate of each of its packets, by (slot, sent tick),
    and the packets delivered at each tick in delivery order. What its monitor reads (ncs.verdict.monitor)."""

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


Derive = Callable[[Sequence[int], bool], list[DelayBound]]  # flows' bits, a packet given up -> every flow's bound


class RunBounds:
    """The bound each flow's packets are held to as the run goes (module docstring). Flows in loop
    order, mode by mode; `bits`: each flow's packet at its design; `timeouts`: per loop, the ticks
    after which its sensor gives a packet up (D + 1); `derive`: the network's analysis."""

    def __init__(self, derive: Derive, bits: Sequence[int], modes: Sequence[int], timeouts: Sequence[int]) -> None:
        self._derive = derive
        self.largest = list(bits)  # per flow, its longest packet offered so far (payload and mode header)
        self._first = [0, *itertools.accumulate(modes)][:len(modes)]  # each loop's first flow
        self._timeouts = list(timeouts)
        self.given_up: int | None = None  # the tick the first packet was given up at
        self._deadlines: list[tuple[int, int, int, int]] = []  # (give-up tick, loop, slot, sent), a heap
        self.now = derive(self.largest, False)

    def flow(self, loop: int, slot: int) -> int:
        return self._first[loop] + slot

    def offered(self, tick: int, loop: int, slot: int, bits: int) -> None:
        """A packet offered at `tick`: its flow's largest, and the tick it is given up at if undelivered."""
        f = self.flow(loop, slot)
        if bits > self.largest[f]:
            self.largest[f] = bits
            self.now = self._derive(self.largest, self.given_up is not None)
        heapq.heappush(self._deadlines, (tick + self._timeouts[loop], loop, slot, tick))

    def settle(self, tick: int, fate: Callable[[int, int, int], Fate | None]) -> None:
        """Before the offers of `tick`: the packets whose time-out is at or before it, given up unless
        delivered before it (`fate(loop, slot, sent)`, None while still in the network)."""
        while self.given_up is None and self._deadlines and self._deadlines[0][0] <= tick:
            due, loop, slot, sent = heapq.heappop(self._deadlines)
            f = fate(loop, slot, sent)
            if f is None or f.tick is None or f.tick >= due:
                self.given_up = due
                self.now = self._derive(self.largest, True)
                self._deadlines = []  # from now on the window holds whatever is given up


class NetworkRole:
    """The shared network of `len(ports)` loops; `modes[i]` channel modes in loop i,
    `headers[i]` its mode-header bits, `priorities[i]` its network priority; `bounds`: what each
    packet is held to (None: each port's bounds as derived at the design, for the whole run).
    `on_step` (a recorder's `network`) hears every tick's step once the role has booked it."""

    name = "network"

    def __init__(self, network: SharedNetwork, ports: Sequence[LoopPort], modes: Sequence[int],
                 headers: Sequence[int], priorities: Sequence[int], bounds: RunBounds | None = None,
                 on_step: Callable[[int, Step, NetworkRole], None] | None = None) -> None:
        self.network = network
        self.ports = list(ports)
        self._modes = list(modes)
        self._headers = list(headers)
        self._priorities = list(priorities)
        self.bounds = bounds
        self._held_to: dict[tuple[int, int, int], DelayBound] = {}  # (loop, slot, sent) -> its bound
        self._on_step = on_step
        self._unacked: dict[tuple[int, int, int], int] = {}  # (loop, slot, sent) -> delivery tick, ack unknown
        self.queue = 0  # packets in the network at the last step, its offers included (delivered ones too)
        self.queue_max = 0  # the most packets in the network at once (offered, not yet delivered)
        self._stepped = -1  # the last tick stepped
        self._last: list[dict[int, int]] = [{} for _ in self.ports]  # per loop and slot, its latest packet's tick sent
        # per loop, (slot, tick due) of the packets delivered at the last tick stepped or the next
        self._recent: list[list[tuple[int, int]]] = [[] for _ in self.ports]
        self._queued = 0  # the loops' packets in the network now
        # what every tick without an offer, a packet in the network or a recent delivery returns
        self._idle: tuple[list[ChannelFrame], list[list[Hold]]] = ([ChannelFrame(())] * len(self.ports),
                                                                   [[] for _ in self.ports])

    def slot(self, offer: Offer) -> int:
        """The channel mode of its loop an offer is a packet of (its priority is the flow's)."""
        return offer.priority - self._priorities[offer.loop] * self._modes[offer.loop]

    @property
    def airtime(self) -> Fraction:
        """s the network spent transmitting every loop's packets delivered so far."""
        return sum((p.airtime for p in self.ports), Fraction(0))

    def step(self, tick: int, sensors: Sequence[SensorFrame]) -> tuple[list[ChannelFrame], list[list[Hold]]]:
        """Offer every loop's packets sent at `tick`; per loop its frame (deliveries due at tick + 1)
        and the holds of its modes whose acknowledgement comes later than the tick after delivery
        (both the caller's to read, not to change)."""
        run = self.bounds
        if run is not None:
            run.settle(tick, lambda loop, slot, sent: self.ports[loop].fate(slot, sent))
        if (not self._queued and not self._unacked and not any(f.packets for f in sensors)
                and not any(self._recent)):
            # nothing in the network, no acknowledgement still out and nothing offered: the model,
            # stepped at some ticks only (SharedNetwork.step), decides nothing now; most ticks of a
            # run are such ticks
            self._stepped = tick
            self.queue = 0
            if self._on_step is not None:
                self._on_step(tick, IDLE, self)
            return self._idle
        offers = []
        for loop, frame in enumerate(sensors):
            port = self.ports[loop]
            for p in frame.packets:
                port.in_network[(p.slot, tick)] = p
                self._last[loop][p.slot] = tick
                offers.append(Offer(loop, len(p.bits) + self._headers[loop],
                                    self._priorities[loop] * self._modes[loop] + p.slot))
                if run is not None:
                    run.offered(tick, loop, p.slot, offers[-1].bits)
        if run is not None:  # each offer held to the bound of the sizes offered up to now, its own included
            for o in offers:
                slot = self.slot(o)
                self._held_to[(o.loop, slot, tick)] = run.now[run.flow(o.loop, slot)]
        self._queued += len(offers)
        self.queue = self._queued
        self.queue_max = max(self.queue_max, self._queued)
        step = self.network.step(tick, offers)
        self._queued -= len(step.dropped) + len(step.delivered)
        for d in step.dropped:
            slot = self.slot(d.offer)
            port = self.ports[d.offer.loop]
            port.in_network.pop((slot, d.sent))
            self._held_to.pop((d.offer.loop, slot, d.sent), None)
            port.fates[(slot, d.sent)] = Fate(dropped=d.reason)
            port.drops[d.reason] = port.drops.get(d.reason, 0) + 1
        frames: list[list[Delivery]] = [[] for _ in self.ports]
        holds: list[list[Hold]] = [[] for _ in self.ports]
        self._recent = [[(s, due) for s, due in recent if due >= tick] for recent in self._recent]
        for done in step.delivered:
            self._deliver(done, frames, holds)
        self._acknowledge(tick, step, holds)
        self._stepped = tick
        if self._on_step is not None:
            self._on_step(tick, step, self)
        return [ChannelFrame(tuple(f)) for f in frames], holds

    def _deliver(self, d: Delivered, frames: list[list[Delivery]], holds: list[list[Hold]]) -> None:
        loop = d.offer.loop
        port = self.ports[loop]
        slot = self.slot(d.offer)
        packet = port.in_network.pop((slot, d.sent))
        port.fates[(slot, d.sent)] = Fate(tick=d.tick, delay=d.delay, acked=d.acked,
                                          bound=self._held_to.pop((loop, slot, d.sent), None))
        port.due.setdefault(d.tick, []).append((packet, d.sent))
        port.airtime += self.network.airtime(d.offer.bits)
        port.delivered += 1
        frames[loop].append(Delivery(slot, packet.bits))
        self._recent[loop].append((slot, d.tick))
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
            fates = self.ports[loop].fates
            fates[(slot, a.sent)] = replace(fates[(slot, a.sent)], acked=acked)
            if acked > delivered + 1:
                holds[loop].append(Hold(slot, a.sent, acked))
        for loop, slot, sent in self._unacked:
            holds[loop].append(Hold(slot, sent, tick + 2))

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
        self.network.close()


def shared_role(net: Network, designs: Sequence[Design], bounds: Sequence[DelayBound], network: SharedNetwork,
                on_step: Callable[[int, Step, NetworkRole], None] | None = None) -> NetworkRole:
    """The network role of `designs`' loops on `net` through `network` (its model, or a recording's
    steps replayed): loop i's port holds its modes' bounds, in order in `bounds` (loop by loop, mode by
    mode), and each packet is held to the bound of the run so far (`run_bounds`)."""
    ports = [LoopPort(bounds=b) for b in per_loop(bounds, designs)]
    return NetworkRole(network, ports, [len(d.channel_modes) for d in designs], [d.header_bits for d in designs],
                       [net.priority(n) for n in range(len(designs))], run_bounds(net, designs), on_step)


def run_bounds(net: Network, designs: Sequence[Design]) -> RunBounds:
    """What each packet of the run is held to (`RunBounds`): the network's analysis of the loops'
    flows at the sizes offered so far, and after a give-up with every flow's packets in the network
    at once (D + 1) dt apart at least, D its loop's (ncs.network.fixed_point.bounds)."""
    traffics = [fixed_point.traffic_of(d.scenario, d.channel_modes, d.header_bits) for d in designs]
    flows = fixed_point.loop_flows(net, traffics, designs[0].dt)
    timeouts = [d.scenario.max_delay_ticks + 1 for d in designs]
    spacing = [timeouts[f.loop] * Fraction(designs[0].dt) for f in flows]

    def derive(bits: Sequence[int], given_up: bool) -> list[DelayBound]:
        grown = [replace(f, bits=b) for f, b in zip(flows, bits)]
        return fixed_point.bounds(net, grown, spacing if given_up else None)

    return RunBounds(derive, [f.bits for f in flows], [len(d.channel_modes) for d in designs], timeouts)


def per_loop(bounds: Sequence[DelayBound], designs: Sequence[Design]) -> list[tuple[DelayBound, ...]]:
    """Every flow's bound, loop by loop and mode by mode, as each loop's modes' (none: none)."""
    found, first = [], 0
    for d in designs if bounds else ():
        found.append(tuple(bounds[first:first + len(d.channel_modes)]))
        first += len(d.channel_modes)
    return found
