"""One shared link: a transmitter of `capacity` bit/s behind a FIFO or priority queue of `buffer`
packets, then `propagation` seconds of wire; optional background traffic (docs/network.md).

A packet of p payload bits occupies the link for L/C seconds, L = p (in whole bytes when the
framing sends bytes) + the framing's overhead. A packet offered while the buffer holds `buffer`
packets (waiting or in transmission) is dropped: "full buffer". Background traffic is a constant
rate of packets of `size` bits, `size/rate` apart, at a phase drawn from the seed; it is queued
with the loops' packets (last in a priority queue) and dropped alike when the buffer is full.

Acknowledgements travel back on the link's reverse direction (full duplex): an empty frame of
the framing's overhead bits leaves the receiver when the packet arrives, through its own FIFO at
the same capacity, and reaches the sensor `propagation` later. Only acknowledgements use the
reverse direction, at most one per loop in flight.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Literal, cast

from ncs.network import priority
from ncs.network.base import DelayBound, Delivered, Dropped, Flow, Offer, SharedNetwork, Term, Time, unbounded
from ncs.network.server import Job, Server

FIFO_ANALYSIS = "FIFO, one packet in flight per loop: propagation + (sigma_b + sum_j L_j)/(C - rho_b)"
FIFO_ANALYSIS_GIVE_UP = ("FIFO after a give-up: propagation + (sigma_b + sum_j n_j L_j)/(C - rho_b), n_j packets of "
                         "loop j given up (D + 1) dt apart, L_j its largest packet offered so far")
PRIORITY_ANALYSIS = "static priority, non-preemptive (ncs.network.priority)"
# the premises of the fixed-priority and TDMA analyses (one packet per flow, its minimum inter-arrival)
# end when a mode gives a packet up and sends again at once: ncs derives no bound past that
AFTER_GIVE_UP = ("after a give-up: the analysis rests on one packet per loop and its minimum inter-arrival, "
                 "which a mode sending again at once breaks; no bound is derived past it")
BACKGROUND_LAST = 2**62  # the background's place in a priority queue: after every loop


@dataclass(frozen=True)
class Framing:
    """What a packet carries besides its payload: `overhead` bits, the payload in whole bytes or not."""

    overhead: int
    whole_bytes: bool
    what: str


FRAMINGS = {
    "none": Framing(0, False, "payload bits alone"),
    # UDP header 8 B, IPv4 header 20 B (no options), PPP in HDLC-like framing (RFC 1662): flag 1,
    # address 1, control 1, protocol 2, FCS 2 = 7 B
    "udp-ipv4-ppp": Framing((8 + 20 + 7) * 8, True, "UDP 8 B + IPv4 20 B + PPP/HDLC 7 B"),
    # what ns-3's point-to-point device sends (ncs.network.ns3): its PppHeader is PPP's 2-byte protocol
    # field alone, without RFC 1662's flag, address, control and FCS
    "udp-ipv4-ppp-ns3": Framing((8 + 20 + 2) * 8, True, "UDP 8 B + IPv4 20 B + PPP protocol 2 B (ns-3's p2p)"),
    # IEEE 802.15.4 at 2.4 GHz: PHY preamble 4 + SFD 1 + PHR 1 = 6 B; MAC frame control 2, sequence 1,
    # PAN id 2 (compressed), short destination and source addresses 2 + 2, FCS 2 = 11 B (a full
    # 127-byte frame then takes 4.256 ms at 250 kbit/s)
    "802.15.4": Framing((6 + 11) * 8, True, "802.15.4 PHY 6 B + MAC 11 B (short addresses)"),
}


@dataclass(frozen=True, kw_only=True)
class LinkSpec:
    capacity: Fraction  # bit/s
    overhead: int = 0  # bits per packet besides the payload
    whole_bytes: bool = False  # the payload is sent in whole bytes
    propagation: Fraction = Fraction(0)  # s
    queue: Literal["fifo", "priority"] = "fifo"
    buffer: int | None = None  # packets waiting or in transmission; None: unbounded
    background_rate: Fraction = Fraction(0)  # bit/s
    background_size: int = 0  # bits per background packet, framing included

    def wire_bits(self, payload: int) -> int:
        """L: the bits a packet of `payload` bits puts on the link."""
        return (8 * math.ceil(payload / 8) if self.whole_bytes else payload) + self.overhead

    def seconds(self, bits: int) -> Time:
        return bits / self.capacity

    @property
    def background_burst(self) -> int:
        """sigma_b (bits): the background's arrival curve is size + rate t, one packet at once."""
        return self.background_size if self.background_rate else 0


class Link(SharedNetwork):
    def __init__(self, spec: LinkSpec, dt: float, seed: int = 0) -> None:
        super().__init__(dt)
        self.spec = spec
        self._server = Server()
        self._reverse_free = Fraction(0)  # when the reverse direction finishes its latest acknowledgement
        self._order = 0
        self.background_dropped = 0
        self._next_background: Time | None = None
        if spec.background_rate:
            gap = Fraction(spec.background_size) / spec.background_rate
            self._gap = gap
            self._next_background = gap * Fraction(random.Random(f"{seed}:background").random())

    def _job(self, order_key: int, arrival: Time, bits: int, tag: object) -> Job:
        self._order += 1
        order = (order_key, arrival, self._order) if self.spec.queue == "priority" else (arrival, self._order)
        return Job(order, arrival, self.spec.seconds(bits), tag)

    def _full(self, at: Time) -> bool:
        return self.spec.buffer is not None and self._server.held(at) >= self.spec.buffer

    def airtime(self, bits: int) -> Time:
        return self.spec.seconds(self.spec.wire_bits(bits))

    def _accept(self, tick: int, offer: Offer) -> Dropped | None:
        at = self.at(tick)
        if self._full(at):
            return Dropped(offer=offer, sent=tick, reason="full buffer")
        self._server.add(self._job(offer.priority, at, self.spec.wire_bits(offer.bits), (offer, tick)))
        return None

    def _advance(self, before: Time) -> list[Delivered]:
        started = []
        while self._next_background is not None and self._next_background < before:
            at = self._next_background  # a background packet: the queue as it stands then, for the buffer
            started += self._server.run(at)
            if self._full(at):
                self.background_dropped += 1
            else:
                self._server.add(self._job(BACKGROUND_LAST, at, self.spec.background_size, None))
            self._next_background = at + self._gap
        done = []
        for d in started + self._server.run(before):
            if d.job.tag is None:
                continue  # background
            offer, sent = cast("tuple[Offer, int]", d.job.tag)
            arrival = d.end + self.spec.propagation
            self._reverse_free = max(self._reverse_free, arrival) + self.spec.seconds(self.spec.overhead)
            done.append(self.delivered(offer, sent, arrival, ack=self._reverse_free + self.spec.propagation))
        return done


def link_bound(spec: LinkSpec, flows: list[Flow], i: int, spacing: Sequence[Time] | None = None) -> DelayBound:
    """The worst-case delay of flow i's packets (docs/network.md, "A FIFO link" and "After a give-up").

    `spacing`: None while each flow has at most one packet in the link (no packet given up yet);
    else, per flow, the shortest time between two of its packets that are in the link at once
    (a packet is given up, and its mode sends again, (D + 1) dt after it left at the earliest):
    the window of packets per flow then grows with the sojourn itself (`fifo_window`)."""
    me = flows[i]
    C, rho = spec.capacity, spec.background_rate
    if rho >= C:
        return unbounded(me.loop, f"background rate {float(rho):g} bit/s >= capacity {float(C):g} bit/s", FIFO_ANALYSIS)
    prop = Term("propagation", spec.propagation)
    if spec.queue == "priority":
        if spacing is not None:
            return unbounded(me.loop, AFTER_GIVE_UP, PRIORITY_ANALYSIS)
        return _priority_bound(spec, flows, i, prop)
    rate = C - rho
    wire = [spec.wire_bits(f.bits) for f in flows]
    counts = [1] * len(flows) if spacing is None else fifo_window(wire, spacing, rate, spec.background_burst)
    if counts is None:
        assert spacing is not None
        return unbounded(me.loop, "after a give-up: the loops' packets, one every (D + 1) dt per loop at most, "
                         f"take {float(sum(w / g for w, g in zip(wire, spacing))):g} bit/s of the link's "
                         f"{float(rate):g}: no window bounds the queue", FIFO_ANALYSIS_GIVE_UP)
    others = sum(n * w for j, (n, w) in enumerate(zip(counts, wire)) if j != i)
    each = "one packet" if spacing is None else f"up to {max(counts)} packets"
    own = "own packet" if counts[i] == 1 else f"own packet and {counts[i] - 1} of its own given up,"
    terms = [Term(f"{own} L_{me.loop}/(C - rho_b)", counts[i] * wire[i] / rate),
             Term(f"{each} of each of the {len(flows) - 1} other loops", others / rate)]
    if spec.background_burst:
        terms.append(Term("one background packet sigma_b/(C - rho_b)", spec.background_burst / rate))
    return DelayBound(loop=me.loop, terms=(prop, *terms),
                      analysis=FIFO_ANALYSIS if spacing is None else FIFO_ANALYSIS_GIVE_UP)


def fifo_window(wire: Sequence[int], spacing: Sequence[Time], rate: Time, burst: int) -> list[int] | None:
    """Per flow, the most of its packets in a FIFO link at once once packets may be given up, or
    None when no finite window exists (docs/network.md, "After a give-up").

    Flow j's packets in the link at one instant were all offered within the last S (S the longest
    sojourn in the link) and, each sent while the one before was still in the link, i.e. after
    giving it up, at least spacing_j apart: at most n_j(S) = 1 + floor(S/spacing_j) of them. So
    S <= (sigma_b + sum_j n_j(S) L_j)/(C - rho_b), and the least S solving it bounds every sojourn
    (the first packet to exceed it would have found only packets within it ahead). n_j(S) >
    S/spacing_j, so no finite S solves it when sum_j L_j/spacing_j >= C - rho_b; below, the
    iteration from n_j = 1 only grows and is bounded, so it stops."""
    if sum(w / g for w, g in zip(wire, spacing)) >= rate:
        return None
    counts = [1] * len(wire)
    while True:
        sojourn = (burst + sum(n * w for n, w in zip(counts, wire))) / rate
        grown = [1 + math.floor(sojourn / g) for g in spacing]
        if grown == counts:
            return counts
        counts = grown


def _priority_bound(spec: LinkSpec, flows: list[Flow], i: int, prop: Term) -> DelayBound:
    """A priority queue: the non-preemptive fixed-priority response time; the background, last in
    the queue, only blocks, by one of its packets at most."""
    tasks = []
    for f in flows:
        cost = spec.seconds(spec.wire_bits(f.bits))
        tasks.append(priority.Task(priority=f.priority, cost=cost, last=cost, frame=cost, period=f.period))
    me = flows[i]
    response = priority.response_time(tasks, i, Fraction(0), extra_blocking=spec.seconds(spec.background_burst))
    if response is None:
        return unbounded(me.loop, "the loops of higher or equal priority use the link fully (utilization >= 1)",
                         PRIORITY_ANALYSIS)
    return DelayBound(loop=me.loop, terms=(prop, Term("response time (blocking + interference + own)", response)),
                      analysis=PRIORITY_ANALYSIS)
