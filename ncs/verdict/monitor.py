"""The run's bookkeeping: reads every role's frame each tick and counts how often each of the
paper's guarantees broke, out of how many cases, and when the paper's assumptions about the
channel broke (a packet lost, a delay past gamma: ncs.network.delay, ncs.network.loss).

Pure like the roles: the same class runs in `ncs sim`, behind the recorder of a distributed run
and in `ncs analyze` (replaying a recording), so all three count the same. The trace digest
covers, for every delivered packet, its mode slot, sent tick, bits and delivered tick, in
delivery order. Which packet each reception is, and which were lost, the monitor knows from a
shadow of the channel (the same class fed the same sensor frames, so it loses and delays exactly
the packets the channel does); a reception that differs from it stops the run.
`ncs.verdict.report.checks` turns the counts into the run's checks.
"""

from __future__ import annotations

import hashlib
import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import cast

from ncs.paper import cite
from ncs.roles.channel import ChannelRole
from ncs.roles.frames import ControllerFrame, Packet, PlantFrame, SensorFrame
from ncs.roles.network import PENDING, LoopPort
from ncs.scheme import cycle, state_bound
from ncs.scheme.design import ChannelMode, Design
from ncs.scheme.mode_kinds import Limits
from ncs.scheme.no_return import point_of_no_return
from ncs.verdict import guarantees
from ncs.verdict.counts import Case, ModeStats, Subject, Tally

__all__ = ["ModeStats", "Monitor"]  # ModeStats: the mode's figures and its rows' tallies (ncs.verdict.counts)

DeliveryListener = Callable[[int, float], None]  # (mode slot, t_c - t_s) of each delivered packet


@dataclass(frozen=True, kw_only=True)
class Violation:
    """One case that broke a guarantee: at `tick`, `scope` ("mode 1", or "plant" and the state)
    measured `value` against `limit`; `kind` is the mode's kind (or "plant"), which picks the label."""

    tick: int
    scope: str
    kind: str
    guarantee: guarantees.Guarantee
    value: float
    limit: float


@dataclass(frozen=True, kw_only=True)
class AssumptionBroken:
    """A packet of `scope` ("mode 1") that broke the paper's channel assumption at `tick`: the tick
    its sensor gave it up at, D + 1 ticks after it left, when it was `lost` or is delivered later."""

    tick: int
    slot: int
    scope: str
    sent: int  # the tick it left at
    lost: bool
    delivered: int | None  # the tick it is delivered at (None: lost)
    delay: float | None  # its t_c - t_s (None: lost)
    gamma: float
    decoded: float | None  # the t_s the decoder takes from its bits and t_c (Algorithm 2); None: lost, or not told
    t_s: float
    dropped: str = ""  # a shared network's reason for dropping it ("full buffer", ...)

    @property
    def message(self) -> str:
        if self.lost:
            why = f" by the network ({self.dropped})" if self.dropped else ""
            return f"{self.scope}: the packet sent at tick {self.sent} was lost{why} (assumption: no packet is lost)"
        if self.delivered is None:
            return (f"{self.scope}: the packet sent at tick {self.sent} is still in the network at tick {self.tick}, "
                    f"its t_c - t_s past gamma = {self.gamma:g} s (assumption {cite('gammma')})")
        decoded = "" if self.decoded is None else (f"; the decoder will take t_s = {self.t_s:.6g} s for "
                                                   f"{self.decoded:.6g} s")
        return (f"{self.scope}: the packet sent at tick {self.sent} arrives at tick {self.delivered}, "
                f"t_c - t_s = {self.delay:.6g} s past gamma = {self.gamma:g} s (assumption {cite('gammma')}){decoded}")


ViolationListener = Callable[[Violation | AssumptionBroken], None]


@dataclass(frozen=True)
class Divergence:
    """The first tick the run diverged (ncs.scheme.no_return, ncs.scheme.state_bound): a channel
    mode's |z| past its point of no return, or a state beyond the run's state bound or not finite."""

    tick: int
    what: str  # "x1 = ...", "mode 1 |z(t_c+)| = ...": what went past, and its value
    beyond: str  # the rule it went past, with the bound at that tick


def _decoded(cm: ChannelMode, memory: int, bits: str, t_c: float) -> float | None:
    """The t_s the mode's decoder finds (Algorithm 2); None for a scheme that does not say (a user's may not)."""
    try:
        return cm.decoded_time_after(memory, bits, t_c)
    except NotImplementedError:
        return None


def _limits(design: Design, cm: ChannelMode) -> Limits:
    """A mode's bounds, with the cycle from t_s (ncs.scheme.cycle) for a kind the table holds to it."""
    lim = cm.limits()
    if guarantees.CYCLE not in guarantees.for_kind(cm.guarantee_kind):
        return lim
    bound, why = cycle.held_to(design, cm)
    return replace(lim, cycle=bound, cycle_off=why)


class Disagreement(RuntimeError):
    """The frames of tick `tick` disagree with the run's own channel, which the monitor replays:
    frames that no run of this design makes (a recording altered, or replayed against a changed
    delay trace)."""

    def __init__(self, tick: int, message: str) -> None:
        super().__init__(message)
        self.tick = tick


@dataclass
class NetworkStats:
    """A loop's packets on a shared network against the delay bound derived for them."""

    delivered: int = 0
    over_bound: int = 0  # deliveries with a delay past the derived bound
    assumed: int = 0  # of those, the ones while every assumption held
    unbounded: int = 0  # deliveries held to no finite bound (none derived for them: docs/network.md)
    bound_max: float = 0.0  # s, the largest finite bound a delivery was held to
    delay_max: float = 0.0  # s, the longest delay (from the tick it left to its arrival)


class Monitor:
    """`on_violation` hears every case the counts add and every assumption broken (the recorder's
    warnings, as they happen). `network`: the loop's port of a shared network (ncs.roles.network),
    which says each packet's fate, in place of a shadow channel of its own."""

    def __init__(self, design: Design, on_delivery: DeliveryListener | None = None,
                 on_violation: ViolationListener | None = None, network: LoopPort | None = None) -> None:
        self._modes = design.channel_modes
        self._dt = design.dt
        self._header = design.header_bits
        self.limits = [_limits(design, cm) for cm in self._modes]
        self._z_limits = [lim.z for lim in self.limits]
        self._subjects = [Subject(cm, lim) for cm, lim in zip(self._modes, self.limits)]
        self.stats = [ModeStats(rows={g.key: g.tally(m) for g in guarantees.for_kind(cm.guarantee_kind)
                                      if g.measure is not None})
                      for cm, m in zip(self._modes, self._subjects)]
        # per slot and event, the rows that count a case at it, with their tallies
        self._rows: list[dict[str, list[tuple[guarantees.Guarantee, Tally]]]] = [
            {} for _ in self._modes]
        for slot, cm in enumerate(self._modes):
            for g in guarantees.for_kind(cm.guarantee_kind):
                if g.measure is not None:
                    self._rows[slot].setdefault(g.event, []).append((g, self.stats[slot].rows[g.key]))
        self._on_tick = [rows.get("tick", []) for rows in self._rows]
        n = design.scenario.plant.n
        self.max_abs_x = [0.0] * n
        self.final_x: tuple[float, ...] = tuple(design.scenario.plant.x0)
        localize = design.scenario.scheme.localize
        self.no_return = [point_of_no_return(cm, self._dt, localize) for cm in self._modes]
        # the state is held to the bound every |z| short of its point of no return implies
        self.state_bound = state_bound.implied(design, [lim if nr is None else max(lim, nr.tick)
                                                        for lim, nr in zip(self._z_limits, self.no_return)])
        # a mode with the recovery packet comes back from any |z| (ncs.scheme.recovery): the rule is not for it
        self._z_sure = [math.inf if nr is None or cm.recovery is not None else nr.tick
                        for nr, cm in zip(self.no_return, self._modes)]
        self.diverged: Divergence | None = None
        self._gone = False  # a mode went past its point of no return: every tick from then on is diverged
        self.diverged_ticks = 0  # ticks diverged: past a point of no return, a state beyond the bound, or not finite
        self.ticks = 0
        # the shadow: which packet each reception is
        self._channel: ChannelRole | LoopPort = network if network is not None else ChannelRole(design)
        self.shared = network
        self.network = NetworkStats()
        self._open: dict[int, list[tuple[Packet, int]]] = {}  # packets in the network, by their give-up tick
        self._most = design.scenario.max_delay_ticks
        self._gamma = design.scenario.channel.gamma
        self._breaks: dict[int, list[AssumptionBroken]] = {}  # by the tick each is known at
        self._given_up: list[int] = [-1] * len(self._modes)  # per slot: the tick its latest packet is given up at
        self.broken_at: int | None = None  # the first tick an assumption broke at
        self.diverged_assumed = 0  # diverged ticks while every assumption held
        self._digest = hashlib.sha256()
        self._on_delivery = on_delivery
        self._on_violation = on_violation
        self._memory = [0] * len(self._modes)  # per slot, the controller's decoder memory (ChannelMode.remember)
        self._state_names = design.scenario.plant.names
        self.delivered = 0

    def observe(self, tick: int, frames: Mapping[str, object]) -> None:
        plant = cast(PlantFrame, frames["plant"])
        sensor = cast(SensorFrame, frames["sensor"])
        ctrl = cast(ControllerFrame, frames["controller"])
        self.ticks = tick + 1
        if tick in self._breaks:
            self._assumptions(self._breaks.pop(tick))
        if tick in self._open:
            self._settle(tick, self._open.pop(tick))
        x = self.final_x = plant.x
        self.max_abs_x = list(map(max, self.max_abs_x, map(abs, x)))
        bound = min(self.state_bound.at(tick * self._dt), sys.float_info.max)  # inf and NaN are beyond it
        beyond = not sum(map(abs, x)) <= bound and self._beyond(tick, x, bound)  # most ticks: all within
        for slot, z in enumerate(sensor.z):
            self._count(slot, self._on_tick[slot], Case(tick, z=z))
            if abs(z) > self._z_sure[slot]:
                self._past_return(tick, slot, "|z|", abs(z), self._z_sure[slot])
        if sensor.z_post or sensor.packets or ctrl.received:  # most ticks: nothing happened
            self._events(tick, sensor, ctrl)
        if beyond or self._gone:
            self.diverged_ticks += 1
            if self.broken_at is None:
                self.diverged_assumed += 1

    def _beyond(self, tick: int, x: tuple[float, ...], bound: float) -> bool:
        """Whether a state is beyond the bound (or not finite), told to the listener once the run has not
        gone past a point of no return already."""
        out = next((j for j, v in enumerate(x) if not abs(v) <= bound), None)
        if out is None:
            return False
        if self._gone:
            return True
        if self.diverged is None:
            self.diverged = Divergence(tick, f"{self._state_names[out]} = {x[out]:.6g}",
                                       f"{self.state_bound.describe()} = {bound:.6g}")
        if self._on_violation is not None:
            self._on_violation(Violation(tick=tick, scope=f"plant, {self._state_names[out]}", kind="plant",
                                         guarantee=guarantees.DIVERGED, value=abs(x[out]), limit=bound))
        return True

    def _past_return(self, tick: int, slot: int, what: str, size: float, limit: float) -> None:
        """A channel mode's |z| (or |z(t_c+)|) past its point of no return: diverged from this tick on."""
        if self._gone:
            return
        self._gone = True
        scope = f"mode {self._modes[slot].mode.index + 1}"
        if self.diverged is None:
            self.diverged = Divergence(tick, f"{scope} {what} = {size:.6g}", f"its point of no return {limit:.6g}")
        if self._on_violation is not None:
            self._on_violation(Violation(tick=tick, scope=scope, kind="plant", guarantee=guarantees.DIVERGED,
                                         value=size, limit=limit))

    def _events(self, tick: int, sensor: SensorFrame, ctrl: ControllerFrame) -> None:
        for s, z_post in sensor.z_post:
            self._reception(tick, s, z_post)
        for p in sensor.packets:
            self._sent(tick, p.slot, p.t_s, p.bits, sensor.z[p.slot])
            self._carried(tick, p)
        if ctrl.received:
            arrived = self._channel.arrivals(tick)
            if tuple(p.slot for p, _ in arrived) != ctrl.received:
                raise Disagreement(tick, f"the controller received mode slots {ctrl.received} at tick {tick}, where "
                                         f"the channel delivers {tuple(p.slot for p, _ in arrived)}")
            for p, sent in arrived:
                self._delivered(p, sent, tick)
                if self.shared is not None:
                    self._against_bound(tick, p, sent, self.shared)

    def _carried(self, tick: int, p: Packet) -> None:
        """The packet's fate in the shadow channel: a retransmission when its mode's previous packet was
        given up at this tick; an assumption broken, known when the sensor gives the packet up, when it is
        lost or is delivered after that."""
        st = self.stats[p.slot]
        if self._given_up[p.slot] == tick:
            st.retransmissions += 1
        due = self._channel.carry(tick, p)
        given_up = tick + self._most + 1
        if due == PENDING:  # still in a shared network: settled at its give-up tick
            self._given_up[p.slot] = -1
            self._open.setdefault(given_up, []).append((p, tick))
            return
        assert not isinstance(due, str)
        if due is not None and due < given_up:
            self._given_up[p.slot] = -1
            return
        self._given_up[p.slot] = given_up
        cm = self._modes[p.slot]
        delay = None if due is None else due * self._dt - p.t_s
        self._breaks.setdefault(given_up, []).append(AssumptionBroken(
            tick=given_up, slot=p.slot, scope=f"mode {cm.mode.index + 1}", sent=tick, lost=due is None, delivered=due,
            delay=delay, gamma=self._gamma, t_s=p.t_s, decoded=None if due is None else
            _decoded(cm, self._memory[p.slot], p.bits, due * self._dt), dropped=self._dropped(p.slot, tick)))

    def _dropped(self, slot: int, sent: int) -> str:
        """Why a shared network dropped the packet of `slot` sent at `sent` ("" on a loop's own channel)."""
        fate = None if self.shared is None else self.shared.fate(slot, sent)
        return "" if fate is None else fate.dropped

    def _settle(self, tick: int, packets: list[tuple[Packet, int]]) -> None:
        """The packets of a shared network whose sensor gives them up at `tick`: an assumption
        broken unless delivered in time (dropped, delivered at `tick` or later, or still queued)."""
        assert self.shared is not None
        for p, sent in packets:
            fate = self.shared.fate(p.slot, sent)
            if fate is not None and fate.tick is not None and fate.tick < tick:
                continue
            self._given_up[p.slot] = tick
            cm = self._modes[p.slot]
            due = None if fate is None else fate.tick
            lost = fate is not None and bool(fate.dropped)
            self._assumptions([AssumptionBroken(
                tick=tick, slot=p.slot, scope=f"mode {cm.mode.index + 1}", sent=sent, lost=lost, delivered=due,
                delay=None if due is None else due * self._dt - p.t_s, gamma=self._gamma, t_s=p.t_s,
                decoded=None if due is None else _decoded(cm, self._memory[p.slot], p.bits, due * self._dt),
                dropped=fate.dropped if fate is not None else "")])

    def _against_bound(self, tick: int, p: Packet, sent: int, port: LoopPort) -> None:
        """A delivered packet's exact delay against the bound derived for its flow (guarantees.NETWORK_DELAY)."""
        fate = port.fate(p.slot, sent)
        assert fate is not None and fate.delay is not None
        bound = port.bounds[p.slot] if fate.bound is None else fate.bound  # the one fixed at its offer
        net = self.network
        net.delivered += 1
        net.delay_max = max(net.delay_max, float(fate.delay))
        if not bound.finite:  # nothing to hold it to (the check says so)
            net.unbounded += 1
            return
        net.bound_max = max(net.bound_max, bound.seconds)
        if fate.delay <= bound.exact:
            return
        net.over_bound += 1
        if self.broken_at is None:
            net.assumed += 1
        if self._on_violation is not None:
            self._on_violation(Violation(tick=tick, scope="network", kind="network", guarantee=guarantees.NETWORK_DELAY,
                                         value=float(fate.delay), limit=bound.seconds))

    def _assumptions(self, broken: list[AssumptionBroken]) -> None:
        for b in broken:
            st = self.stats[b.slot]
            if b.lost:
                st.lost += 1
            else:
                st.delays_over_gamma += 1
            if self.broken_at is None:
                self.broken_at = b.tick
            if self._on_violation is not None:
                self._on_violation(b)

    def _count(self, slot: int, rows: list[tuple[guarantees.Guarantee, Tally]], case: Case) -> None:
        """Every row of `rows` (a mode's rows of one event) held against `case`: its worst value, a case
        counted, and a violation where the value breaks the row's bound (unless the mode is not held to it)."""
        subject = self._subjects[slot]
        for g, t in rows:
            value = g.measure(subject, case)  # type: ignore[misc]  # only rows with a measure are here
            if value is None:
                continue
            t.cases += 1
            t.worst = g.compare.worse(t.worst, value)
            if t.off:
                continue
            limit = t.limit if g.bound is None else g.bound(subject, case)
            broken = g.compare.broken(value, limit)
            if broken is not None:
                t.violations += 1
                self._violated(case.tick, slot, g, t, *broken)

    def _violated(self, tick: int, slot: int, g: guarantees.Guarantee, t: Tally, value: float, limit: float) -> None:
        if self.broken_at is None:
            t.assumed += 1
        if self._on_violation is not None:
            cm = self._modes[slot]
            self._on_violation(Violation(tick=tick, scope=f"mode {cm.mode.index + 1}", kind=cm.guarantee_kind,
                                         guarantee=g, value=value, limit=limit))

    def _sent(self, tick: int, slot: int, t_s: float, bits: str, z: complex | float) -> None:
        st = self.stats[slot]
        g = len(bits) + self._header
        st.g_min = g if st.packets == 0 else min(st.g_min, g)
        st.g_max = max(st.g_max, g)
        st.packets += 1
        st.bits += g
        gap = None if st.last_t_s is None else t_s - st.last_t_s
        self._count(slot, self._rows[slot].get("sent", []), Case(tick, z=z, gap=gap, t_s=t_s, bits=bits))
        st.last_t_s = t_s

    def _reception(self, tick: int, slot: int, z_post: float) -> None:
        self.stats[slot].receptions += 1
        self._count(slot, self._rows[slot].get("reception", []), Case(tick, z_post=z_post))
        no_return = self.no_return[slot]
        if no_return is not None and self._modes[slot].recovery is None and abs(z_post) > no_return.post:
            self._past_return(tick, slot, "|z(t_c+)|", abs(z_post), no_return.post)

    def _delivered(self, p: Packet, sent: int, tick: int) -> None:
        slot, bits, t_s = p
        st = self.stats[slot]
        t_c = tick * self._dt
        delay = t_c - t_s
        st.delivered += 1
        self._count(slot, self._rows[slot].get("delivery", []),
                    Case(tick, t=t_c, delay=delay, t_s=t_s, bits=bits, memory=self._memory[slot]))
        st.delay_ticks[tick - sent] = st.delay_ticks.get(tick - sent, 0) + 1
        self._memory[slot] = self._modes[slot].remember(self._memory[slot], bits, tick)
        self.delivered += 1
        self._digest.update(f"{slot},{sent},{bits},{tick}\n".encode())
        if self._on_delivery is not None:
            self._on_delivery(slot, delay)

    @property
    def digest(self) -> str:
        return self._digest.hexdigest()[:16]
