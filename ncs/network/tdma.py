"""TDMA: a cycle of `slots` slots of `slot` seconds each; loop i sends only in slot i (docs/network.md).

Loop i's slot begins at i slot + m cycle (cycle = slots x slot). A packet waits for the next
beginning of its loop's slot (one offered at that instant goes in it), is sent in it at the
link's `capacity` (it must fit: L/C <= slot, else it is dropped as "too large") and arrives
`propagation` later; a second packet of the same loop waits for the following cycle. The
acknowledgement is assumed to reach the sensor at the delivery, through a side channel (the
cycle's beacon, which a TDMA schedule needs anyway); the schedule itself leaves no slot for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

from ncs.network.base import DelayBound, Delivered, Dropped, Flow, Offer, SharedNetwork, Term, Time, unbounded
from ncs.network.link import LinkSpec

ANALYSIS = "TDMA schedule: one cycle of waiting + own transmission + propagation"


@dataclass(frozen=True, kw_only=True)
class TdmaSpec:
    link: LinkSpec  # capacity, overhead, framing, propagation of the medium
    slot: Fraction  # s
    slots: int

    @property
    def cycle(self) -> Time:
        return self.slot * self.slots

    def fits(self, payload: int) -> bool:
        return self.link.seconds(self.link.wire_bits(payload)) <= self.slot


class Tdma(SharedNetwork):
    def __init__(self, spec: TdmaSpec, dt: float) -> None:
        super().__init__(dt)
        self.spec = spec
        self._next_free: dict[int, Time] = {}  # per loop: the earliest start its next packet may take
        self._done: list[Delivered] = []

    def airtime(self, bits: int) -> Time:
        return self.spec.link.seconds(self.spec.link.wire_bits(bits))

    def _accept(self, tick: int, offer: Offer) -> Dropped | None:
        spec = self.spec
        if not 0 <= offer.loop < spec.slots:
            raise ValueError(f"loop {offer.loop}: the TDMA cycle has slots for loops 0 to {spec.slots - 1}")
        if not spec.fits(offer.bits):
            return Dropped(offer=offer, sent=tick, reason="too large")
        at = max(self.at(tick), self._next_free.get(offer.loop, Fraction(0)))
        phase = offer.loop * spec.slot
        start = phase + math.ceil((at - phase) / spec.cycle) * spec.cycle
        self._next_free[offer.loop] = start + spec.cycle
        arrival = start + spec.link.seconds(spec.link.wire_bits(offer.bits)) + spec.link.propagation
        self._done.append(self.delivered(offer, tick, arrival))  # decided now: the schedule is fixed
        return None

    def _advance(self, before: Time) -> list[Delivered]:
        done, self._done = self._done, []
        return done


def tdma_bound(spec: TdmaSpec, flows: list[Flow], i: int) -> DelayBound:
    """Flow i's worst-case delay: up to one cycle before its slot begins, then its own frame."""
    me = flows[i]
    if not spec.fits(me.bits):
        return unbounded(me.loop, f"a packet of {spec.link.wire_bits(me.bits)} bits does not fit a slot of "
                         f"{float(spec.slot):g} s at {float(spec.link.capacity):g} bit/s", ANALYSIS)
    return DelayBound(loop=me.loop, analysis=ANALYSIS, terms=(
        Term("waiting for the slot (up to one cycle)", spec.cycle),
        Term(f"own packet L_{me.loop}/C", spec.link.seconds(spec.link.wire_bits(me.bits))),
        Term("propagation", spec.link.propagation)))
