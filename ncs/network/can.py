"""CAN 2.0A: a bus at `bitrate`, frames arbitrated by identifier, non-preemptive (docs/network.md).

A frame of s data bytes (0..8) takes 47 + 8 s bits (11-bit identifier, control, CRC, ACK, end of
frame and the 3-bit interframe space) plus at most floor((34 + 8 s - 1)/4) stuff bits: the 34 + 8 s
bits from the start of frame to the CRC are stuffed, one bit after every four equal ones in the
worst case (Davis et al. 2007, eq. 1). Every frame is taken at that worst-case length (the model
does not look at the bits). A payload of p bits goes as ceil(p/64) frames (at least one): 8 bytes
each, the last one ceil((p - 64 (n - 1))/8) bytes; all are queued at once under the loop's
identifier, re-arbitrate at every frame's end, and the packet is delivered when its last frame is.

Identifiers: each loop's priority, smaller wins; two loops may not share one (the bus would
collide). The acknowledgement is the frame's own ACK slot: the sender learns at the end of the
last frame that it was received, so the acknowledgement reaches the sensor at the delivery.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import cast

from ncs.network import priority
from ncs.network.base import DelayBound, Delivered, Dropped, Flow, Offer, SharedNetwork, Term, unbounded
from ncs.network.server import Job, Server

ANALYSIS = "CAN, fixed priority non-preemptive (Tindell et al. 1994; Davis et al. 2007)"
MAX_DATA_BYTES = 8


def frame_bits(data_bytes: int) -> int:
    """A CAN 2.0A frame of `data_bytes` on the bus, worst-case stuffing and interframe space included."""
    if not 0 <= data_bytes <= MAX_DATA_BYTES:
        raise ValueError(f"a CAN frame carries 0 to 8 data bytes, not {data_bytes}")
    return 47 + 8 * data_bytes + (34 + 8 * data_bytes - 1) // 4


def frames(payload: int) -> list[int]:
    """The frames (bits on the bus each) a payload of `payload` bits is sent as."""
    n = max(1, math.ceil(payload / (8 * MAX_DATA_BYTES)))
    last = math.ceil((payload - 8 * MAX_DATA_BYTES * (n - 1)) / 8)
    return [frame_bits(MAX_DATA_BYTES)] * (n - 1) + [frame_bits(last)]


class Can(SharedNetwork):
    def __init__(self, bitrate: Fraction, dt: float) -> None:
        super().__init__(dt)
        self.bit = 1 / Fraction(bitrate)
        self._bus = Server()
        self._order = 0

    def airtime(self, bits: int) -> Fraction:
        return sum(frames(bits)) * self.bit

    def _accept(self, tick: int, offer: Offer) -> Dropped | None:
        at = self.at(tick)
        parts = frames(offer.bits)
        for n, bits in enumerate(parts):
            self._order += 1
            last = n == len(parts) - 1
            self._bus.add(Job((offer.priority, self._order), at, bits * self.bit, (offer, tick) if last else None))
        return None

    def _advance(self, before: Fraction) -> list[Delivered]:
        out = []
        for d in self._bus.run(before):
            if d.job.tag is not None:
                offer, sent = cast("tuple[Offer, int]", d.job.tag)
                out.append(self.delivered(offer, sent, d.end))
        return out


def can_bound(bitrate: Fraction, flows: list[Flow], i: int) -> DelayBound:
    """Flow i's worst-case response time on the bus (ncs.network.priority with tau = one bit time)."""
    bit = 1 / Fraction(bitrate)
    tasks = []
    for f in flows:
        parts = frames(f.bits)
        tasks.append(priority.Task(priority=f.priority, cost=sum(parts) * bit, last=parts[-1] * bit,
                                   frame=max(parts) * bit, period=f.period))
    me = flows[i]
    response = priority.response_time(tasks, i, bit)
    if response is None:
        return unbounded(me.loop, "the loops of higher or equal priority use the bus fully (utilization >= 1)", ANALYSIS)
    return DelayBound(loop=me.loop, terms=(Term("worst-case response time R", response),), analysis=ANALYSIS)
