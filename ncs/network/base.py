"""The interface of a shared network, the rule a delay becomes ticks by, and a bound with its terms.

A network is stepped once per tick, in tick order, with the packets the loops offer at that tick
(`Offer`: loop, payload bits, priority). It answers with the packets it drops now (a full buffer:
`Dropped`) and the packets it delivers at the next tick (`Delivered`), the channel's lookahead of
one tick (ncs.roles.channel): a packet is never delivered at the tick it is offered at, so what is
due at tick k + 1 depends on offers up to tick k only.

Delays are exact: every instant is a `Fraction` of a second, tick k at k dt. A packet that leaves
at tick k and arrives at k dt + delta is delivered at the first tick at or after its arrival, and
at least one tick after it left: d = max(1, ceil(delta/dt)), so Delta = d dt as for every channel
of ncs. Rounding up keeps the model causal (no packet is decoded before it arrives); a run's
t_c - t_s <= gamma then asks d <= Scenario.max_delay_ticks, which `fixed_point` checks in ticks.

Each loop here is one flow: a loop with several channel modes offers one flow per mode, each with
at most one packet in flight (the sensor waits for the acknowledgement, ncs.scheme.acks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Literal

Time = Fraction  # seconds, exact


@dataclass(frozen=True)
class Offer:
    """A packet a loop offers at a tick: its payload bits (mode header included) and its priority
    (smaller first: a CAN identifier, a priority queue's class; FIFO ignores it)."""

    loop: int
    bits: int
    priority: int = 0


@dataclass(frozen=True, kw_only=True)
class Delivered:
    offer: Offer
    sent: int  # the tick it was offered at
    tick: int  # the tick it is delivered at: sent + d, d >= 1
    delay: Time  # seconds from the tick it left to its arrival, exact
    # the tick its acknowledgement reaches the sensor (the model's reverse path); None: still on its
    # way back (a model that learns it only as it happens, ns-3): a later step's `acked` says when
    acked: int | None


DropReason = Literal["full buffer", "too large"]


@dataclass(frozen=True, kw_only=True)
class Dropped:
    offer: Offer
    sent: int
    reason: DropReason


@dataclass(frozen=True, kw_only=True)
class Acked:
    """The acknowledgement of a packet delivered with `acked = None`: the tick it reaches the sensor."""

    offer: Offer
    sent: int
    tick: int


@dataclass(frozen=True, kw_only=True)
class Step:
    """What one tick's step decides: the packets delivered at the next tick, the offers dropped now,
    and the acknowledgements of earlier deliveries that have come back by the next tick."""

    delivered: tuple[Delivered, ...] = ()
    dropped: tuple[Dropped, ...] = ()
    acked: tuple[Acked, ...] = ()


class SharedNetwork:
    """A network many loops share; subclasses model the queue (link, can, tdma)."""

    def __init__(self, dt: float) -> None:
        self.dt = Fraction(dt)  # the float dt, exactly
        self._due: dict[int, list[Delivered]] = {}
        self._tick = -1

    def at(self, tick: int) -> Time:
        """The instant of tick `tick`: k dt, exact."""
        return tick * self.dt

    def step(self, tick: int, offers: tuple[Offer, ...] | list[Offer] = ()) -> Step:
        """Take the packets offered at `tick` (ticks in increasing order, every tick or some): the
        offers dropped now, and the packets delivered at `tick + 1`."""
        if tick <= self._tick:
            raise ValueError(f"tick {tick}: a network is stepped in increasing tick order (last {self._tick})")
        self._tick = tick
        self._book(self._advance(self.at(tick)))  # the queue as it stands at tick dt
        dropped = [d for offer in offers if (d := self._accept(tick, offer)) is not None]
        self._book(self._advance(self.at(tick + 1)))
        return Step(delivered=tuple(self._due.pop(tick + 1, ())), dropped=tuple(dropped), acked=self.acks())

    def acks(self) -> tuple[Acked, ...]:
        """The acknowledgements of deliveries made with `acked = None` that came back since the last
        step (models that know every acknowledgement at its delivery have none)."""
        return ()

    def close(self) -> None:
        """Let go of what the model holds outside Python (ns-3's simulator); nothing by default."""

    def _book(self, done: list[Delivered]) -> None:
        for d in done:
            self._due.setdefault(d.tick, []).append(d)

    def delivered(self, offer: Offer, sent: int, arrival: Time, ack: Time | None = None) -> Delivered:
        """The delivery of a packet sent at tick `sent` that arrives at `arrival` (its
        acknowledgement at `ack`, by default at the delivery tick)."""
        tick = delivery_tick(sent, arrival, self.dt)
        acked = tick if ack is None else max(tick, math.ceil(ack / self.dt))
        return Delivered(offer=offer, sent=sent, tick=tick, delay=arrival - self.at(sent), acked=acked)

    def airtime(self, bits: int) -> Time:
        """How long a packet of `bits` payload bits occupies the medium (its framing included)."""
        raise NotImplementedError

    def _accept(self, tick: int, offer: Offer) -> Dropped | None:
        """Queue a packet offered at `tick`; a `Dropped` when the model refuses it."""
        raise NotImplementedError

    def _advance(self, before: Time) -> list[Delivered]:
        """Run the queue on through every transmission that starts before `before` (every offer
        made before it is known by then: offers come at ticks). The deliveries decided, any order."""
        raise NotImplementedError


def delivery_tick(sent: int, arrival: Time, dt: Time) -> int:
    """The tick a packet that left at tick `sent` and arrives at `arrival` is delivered at: the first
    tick at or after its arrival, at least one after `sent` (the minimum delay is one tick)."""
    return max(sent + 1, math.ceil(arrival / dt))


def delay_ticks(delay: Time, dt: Time) -> int:
    """d of a delay: max(1, ceil(delay/dt)), the ticks `delivery_tick` gives a packet sent on a tick."""
    return max(1, math.ceil(delay / dt))


@dataclass(frozen=True, kw_only=True)
class Flow:
    """One loop's traffic as a bound sees it: at most one packet of `bits` payload in flight,
    offered at least `period` apart (the minimum inter-arrival; docs/network.md), at `priority`."""

    loop: int
    bits: int
    priority: int = 0
    period: Time = Fraction(0)


@dataclass(frozen=True)
class Term:
    name: str
    seconds: Time


@dataclass(frozen=True, kw_only=True)
class DelayBound:
    """A worst-case delay of one loop's packets, the sum of its terms (inf: no bound: `why`)."""

    loop: int
    terms: tuple[Term, ...] = field(default=())
    why: str = ""  # set when there is no finite bound
    analysis: str = ""  # where the bound comes from (docs/network.md)

    @property
    def finite(self) -> bool:
        return not self.why

    @property
    def seconds(self) -> float:
        return float(self.exact) if self.finite else math.inf

    @property
    def exact(self) -> Time:
        if not self.finite:
            raise ValueError(f"loop {self.loop}: no finite bound ({self.why})")
        return sum((t.seconds for t in self.terms), Fraction(0))

    def ticks(self, dt: float) -> int | None:
        """d of the bound (`delay_ticks`), None without one."""
        return delay_ticks(self.exact, Fraction(dt)) if self.finite else None

    def to_dict(self) -> dict[str, object]:
        return {"loop": self.loop, "seconds": self.seconds if self.finite else "inf", "analysis": self.analysis,
                "terms": [{"name": t.name, "seconds": float(t.seconds)} for t in self.terms],
                **({"why": self.why} if self.why else {})}


def unbounded(loop: int, why: str, analysis: str) -> DelayBound:
    return DelayBound(loop=loop, why=why, analysis=analysis)
