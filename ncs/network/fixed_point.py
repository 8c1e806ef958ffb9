"""The gamma a shared network lets a design promise, and how many identical loops fit (docs/network.md).

Each loop's packet size g grows with its gamma (the scheme's design: ncs.scheme.schemes), and the
network's worst-case delay grows with the packet sizes, so the delay bound is a function of gamma:
bound(gamma). A design is sound on the network when every packet's delivery tick is within its
gamma: d(bound(gamma)) <= D(gamma) = Scenario.max_delay_ticks, d the tick rule of ncs.network.base.
The fixed point is the smallest gamma on the tick grid (gamma = m dt) for which that holds. It is
searched upward from the smallest gamma the scenario admits (D >= 1) to the run's duration (a delay
longer than the run is never seen) or to the first gamma the scheme cannot design for.

The loops are `network.loops` copies of the scenario's loop: one gamma for all, every loop's bound
checked. A flow's minimum inter-arrival (what the priority analyses need) is, while every
assumption holds: for an event-triggered mode, floor(tau/dt) ticks with tau the shortest
inter-event time of Lemma le:mine (a packet leaves within a tick after its t_s); for a periodic
mode its period; and never below two ticks (one packet in flight: it is delivered a tick after it
left at the earliest, and the mode sends again a tick after its delivery).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

from ncs.errors import ScenarioError
from ncs.network.base import DelayBound, Flow, SharedNetwork
from ncs.network.models import network_model
from ncs.numeric.ticks import TOLERANCE, in_ticks
from ncs.scenario import MAX_LOOPS, Network, Scenario, apply_overrides, from_dict
from ncs.scheme import design as design_module
from ncs.scheme.mode_kinds import ChannelMode

MIN_INTERARRIVAL_TICKS = 2


def model(net: Network, loops: int, dt: float, seed: int) -> SharedNetwork:
    """The network model the [network] table describes, for `loops` loops (`seed`: the background's phase)."""
    return network_model(net).model(loops, dt, seed)


def bounds(net: Network, flows: list[Flow], spacing: Sequence[Fraction] | None = None) -> list[DelayBound]:
    """Every flow's bound on the network `net` describes, in the order of `flows`. `spacing`: None
    while no packet has been given up; else per flow the shortest time between two of its packets
    in the network at once, (D + 1) dt (the kind's `bound_after_give_up`: a FIFO link's window then
    grows, ncs.network.link.link_bound; the other analyses rest on one packet per flow and derive
    no bound past a give-up)."""
    kind = network_model(net)

    def analyse(i: int) -> DelayBound:
        return kind.bound(flows, i) if spacing is None else kind.bound_after_give_up(flows, i, spacing)

    if kind.uses_periods:
        return [analyse(i) for i in range(len(flows))]
    first: dict[tuple[int, Fraction | None], DelayBound] = {}  # FIFO and TDMA: alike flows have alike bounds
    out = []
    for i, f in enumerate(flows):
        key = (f.bits, None if spacing is None else spacing[i])
        known = first[key] if key in first else first.setdefault(key, analyse(i))
        out.append(DelayBound(loop=f.loop, terms=known.terms, why=known.why, analysis=known.analysis))
    return out


def uses_periods(net: Network) -> bool:
    """Whether the bound looks at the flows' inter-arrival times (FIFO and TDMA bounds do not)."""
    return network_model(net).uses_periods


def min_interarrival(cm: ChannelMode, dt: float) -> int:
    """A flow's minimum inter-arrival in ticks (module docstring)."""
    period = cm.schedule()
    if period:
        return max(MIN_INTERARRIVAL_TICKS, period)
    tau = cm.limits().inter_event
    ticks = math.floor(tau / dt - TOLERANCE) if math.isfinite(tau) else MIN_INTERARRIVAL_TICKS
    return max(MIN_INTERARRIVAL_TICKS, ticks)


@dataclass(frozen=True, kw_only=True)
class Traffic:
    """One loop's flows at a gamma: per channel mode, its packet's bits and minimum inter-arrival."""

    gamma: float
    D: int  # Scenario.max_delay_ticks at that gamma
    bits: tuple[int, ...]
    periods: tuple[int, ...]  # ticks


def traffic_of(sc: Scenario, modes: Sequence[ChannelMode], header: int) -> Traffic:
    """A loop's flows at its design: per channel mode its longest packet in a run of the scenario's
    duration (g for a fixed-size code; ChannelMode.longest) + the mode header bits, the minimum inter-arrival."""
    return Traffic(gamma=sc.channel.gamma, D=sc.max_delay_ticks,
                   bits=tuple(cm.longest(sc.duration) + header for cm in modes),
                   periods=tuple(min_interarrival(cm, sc.dt) for cm in modes))


def flows_of(net: Network, traffic: Traffic, loops: int, dt: float) -> list[Flow]:
    """`loops` copies of one loop's flows (`loop_flows`)."""
    return loop_flows(net, [traffic] * loops, dt)


def loop_flows(net: Network, traffics: Sequence[Traffic], dt: float) -> list[Flow]:
    """Every loop's flows, loop n's mode s at priority priority(n) x modes + s (ncs.roles.network)."""
    return [Flow(loop=n, bits=bits, priority=net.priority(n) * len(t.bits) + s, period=period * Fraction(dt))
            for n, t in enumerate(traffics) for s, (bits, period) in enumerate(zip(t.bits, t.periods))]


class Designs:
    """The scenario's loop designed at every gamma m dt tried, each once (the plant is decomposed once)."""

    def __init__(self, sc: Scenario, most_gamma: float | None = None) -> None:
        self.sc = sc
        self._base = design_module.build(sc)
        self._data = sc.model_dump()
        self._found: dict[int, Traffic | str] = {}
        self.first = 1 + (1 if sc.scheme.localize else 0)  # the smallest m with D >= 1
        # a delay longer than the run is never seen: gamma up to the duration, or `most_gamma`
        self.last = max(self.first, in_ticks(sc.duration if most_gamma is None else most_gamma, sc.dt, "down"))

    def at(self, m: int) -> Traffic | str:
        """The loop's traffic at gamma = m dt, or why the scenario admits no design there."""
        if m not in self._found:
            self._found[m] = self._design(m)
        return self._found[m]

    def _design(self, m: int) -> Traffic | str:
        gamma = m * self.sc.dt
        try:
            sc = from_dict(apply_overrides(_copy(self._data), [f"channel.gamma={gamma!r}"]), self.sc.name)
            modes = design_module.redesigned(self._base, sc)
        except ScenarioError as exc:
            return str(exc)
        return traffic_of(sc, modes, self._base.header_bits)


def _copy(data: dict[str, object]) -> dict[str, object]:
    return {k: _copy(v) if isinstance(v, dict) else v for k, v in data.items()}


@dataclass(frozen=True, kw_only=True)
class FixedPoint:
    """The smallest gamma whose design's packets the network delivers within gamma, or why none."""

    loops: int
    gamma: float | None  # None: no fixed point
    D: int | None  # max_delay_ticks at gamma
    bounds: tuple[DelayBound, ...]  # every loop's bound at gamma (at the last gamma tried if none)
    bits: tuple[int, ...]  # one loop's packet bits per channel mode at gamma
    why: str = ""

    @property
    def found(self) -> bool:
        return self.gamma is not None

    @property
    def worst(self) -> DelayBound:
        return max(self.bounds, key=lambda b: b.seconds)


def fixed_point(sc: Scenario, loops: int | None = None, designs: Designs | None = None) -> FixedPoint:
    """The fixed point of gamma on the network of `sc` for `loops` copies of its loop (default
    network.loops); a `FixedPoint` whose `why` says why none exists."""
    net = sc.network
    if net.kind == "ideal":
        raise ScenarioError('network.kind = "ideal": each loop has its own channel; no shared network to bound')
    n = net.loops if loops is None else loops
    if net.kind == "tdma" and net.slots is not None and n > net.slots:
        raise ScenarioError(f"network.slots = {net.slots}: {n} loops need {n} slots")
    designs = designs or Designs(sc)
    dt = sc.dt
    analysed: dict[tuple[tuple[int, ...], tuple[int, ...]], tuple[list[DelayBound], int | None]] = {}
    needs_periods = uses_periods(net)
    last: tuple[Traffic, list[DelayBound]] | None = None
    stop = ""
    for m in range(designs.first, designs.last + 1):
        traffic = designs.at(m)
        if isinstance(traffic, str):
            stop = f"the scheme admits no design at gamma = {m * dt:g} s ({traffic})"
            break
        key = (traffic.bits, traffic.periods if needs_periods else ())
        if key not in analysed:  # the bound depends on the traffic only, which changes at few gammas
            found = bounds(net, flows_of(net, traffic, n, dt))
            ticks = [b.ticks(dt) for b in found]
            analysed[key] = found, None if None in ticks else max(t for t in ticks if t is not None)
        found, worst = analysed[key]
        if worst is not None and worst <= traffic.D:
            return FixedPoint(loops=n, gamma=traffic.gamma, D=traffic.D, bounds=tuple(found), bits=traffic.bits)
        last = (traffic, found)
    if last is None:
        return FixedPoint(loops=n, gamma=None, D=None, bounds=(), bits=(), why=stop)
    traffic, found = last
    failing = max(found, key=lambda b: b.seconds)
    at = (f"{failing.seconds:.6g} s (d = {failing.ticks(dt)} ticks) > D dt = {traffic.D * dt:g} s"
          if failing.finite else f"no finite bound: {failing.why}")
    upto = stop or f"the largest gamma tried, {designs.last * dt:g} s"
    why = (f"no gamma from {designs.first * dt:g} s up to {traffic.gamma:g} s ({upto}) covers the bound it gives: "
           f"at gamma = {traffic.gamma:g} s loop {failing.loop}'s bound is {at}")
    return FixedPoint(loops=n, gamma=None, D=traffic.D, bounds=tuple(found), bits=traffic.bits, why=why)


def _within(b: DelayBound, D: int, dt: float) -> bool:
    ticks = b.ticks(dt)
    return ticks is not None and ticks <= D


@dataclass(frozen=True, kw_only=True)
class Capacity:
    scheme: str
    max_loops: int  # 0: not even one loop
    point: FixedPoint | None  # the fixed point at max_loops
    beyond: FixedPoint  # at max_loops + 1, which has none (or the cap)


def capacity(sc: Scenario, most: int = MAX_LOOPS, most_gamma: float | None = None) -> Capacity:
    """The largest number of copies of the loop for which a fixed point gamma <= `most_gamma`
    (default: the scenario's channel.gamma, the delay the user designs for) exists, up to `most`
    loops. More loops never lower a bound, so it is found by doubling, then bisection."""
    net = sc.network
    if net.kind == "tdma" and net.slots is not None:
        most = min(most, net.slots)
    designs = Designs(sc, sc.channel.gamma if most_gamma is None else most_gamma)
    points: dict[int, FixedPoint] = {}

    def point(n: int) -> FixedPoint:
        if n not in points:
            points[n] = fixed_point(sc, n, designs)
        return points[n]

    lo, hi = 0, 1  # point(lo) exists (lo = 0 trivially), point(hi) is to be tried
    while hi <= most and point(hi).found:
        lo, hi = hi, min(2 * hi, most + 1) if hi < most else most + 1
    hi = min(hi, most + 1)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if point(mid).found else (lo, mid)
    if hi <= most:
        beyond = point(hi)
    elif net.kind == "tdma" and net.slots is not None and hi > net.slots:  # the cycle is full: no design
        beyond = FixedPoint(loops=hi, gamma=None, D=None, bounds=(), bits=(),
                            why=f"network.slots = {net.slots}: {hi} loops need {hi} slots")
    else:  # the search's own cap: not shown failing
        beyond = point(lo)
    return Capacity(scheme=sc.scheme.kind, max_loops=lo, point=point(lo) if lo else None, beyond=beyond)
