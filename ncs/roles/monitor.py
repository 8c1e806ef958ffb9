"""The run's bookkeeping: reads every role's frame each tick and counts how often each of the
paper's guarantees broke, out of how many cases.

Pure like the roles: the same class runs in `ncs sim`, behind the recorder of a distributed run
and in `ncs analyze` (replaying a recording), so all three count the same. The trace digest
covers, for every delivered packet, its mode slot, sent tick, bits and delivered tick, in
delivery order. `ncs.record.report.checks` turns the counts into the run's checks.
"""

from __future__ import annotations

import hashlib
import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import cast

from ncs.roles import guarantees
from ncs.roles.frames import ControllerFrame, PlantFrame, SensorFrame
from ncs.scheme import state_bound
from ncs.scheme.design import Design

# Roundoff allowances of two counted comparisons, far below any real violation: t_c = k dt and
# the encoded t_s are each rounded, so a delay of exactly gamma can come out an ulp above it; a
# located t_s is found to the last bit of dt, so two of them can lie a hair closer than le:mine.
DELAY_SLACK = 1 + 1e-12
INTER_EVENT_SLACK = 1 - 1e-9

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


ViolationListener = Callable[[Violation], None]


@dataclass
class ModeStats:
    packets: int = 0
    bits: int = 0
    g_min: int = 0
    g_max: int = 0
    receptions: int = 0
    delivered: int = 0
    max_abs_z: float = 0.0
    z_over: int = 0  # ticks with |z| above Limits.z
    max_post_ratio: float = 0.0  # max |z(t_c+)|/(rho0 J)
    post_over: int = 0  # receptions with |z(t_c+)| > rho0 J
    min_inter_event: float = math.inf
    short_intervals: int = 0  # inter-event times below Limits.inter_event
    max_delay: float = 0.0  # max t_c - t_s over deliveries (s)
    late: int = 0  # deliveries with t_c - t_s > gamma
    delay_ticks: dict[int, int] = field(default_factory=dict)  # histogram of t_c - sent tick
    last_t_s: float | None = None
    overflows: int = 0  # periodic baseline: samples with |z(t_s)| beyond the quantizer's range
    max_stamp_error: float = 0.0  # max |t_s - q(t_s)| over deliveries, for a kind held to it (no-timing)
    stamp_over: int = 0  # deliveries with |t_s - q(t_s)| above Limits.stamp

    @property
    def intervals(self) -> int:
        """Inter-event times: N packets span N - 1 of them."""
        return max(self.packets - 1, 0)


@dataclass(frozen=True)
class Divergence:
    """The first tick a state left the run's state bound or stopped being finite."""

    tick: int
    state: int  # its index in x
    value: float
    bound: float  # the bound at that tick


class Monitor:
    """`on_violation` hears every case the counts add (the recorder's warnings, as they happen)."""

    def __init__(self, design: Design, on_delivery: DeliveryListener | None = None,
                 on_violation: ViolationListener | None = None) -> None:
        self._modes = design.channel_modes
        self._dt = design.dt
        self._header = design.header_bits
        self.limits = [cm.limits() for cm in self._modes]
        self._z_limits = [lim.z for lim in self.limits]
        self.stats = [ModeStats() for _ in self._modes]
        n = design.scenario.plant.n
        self.max_abs_x = [0.0] * n
        self.final_x: tuple[float, ...] = tuple(design.scenario.plant.x0)
        self.state_bound = state_bound.implied(design, self._z_limits)
        self.diverged: Divergence | None = None
        self.diverged_ticks = 0  # ticks with a state beyond the bound, or not finite
        self.ticks = 0
        self._pending: list[tuple[int, float, str] | None] = [None] * len(self._modes)
        self._digest = hashlib.sha256()
        self._on_delivery = on_delivery
        self._on_violation = on_violation
        self._rules = [guarantees.counted(cm.guarantee_kind) for cm in self._modes]
        self._ranged = [guarantees.QUANTIZER_RANGE.key in rules for rules in self._rules]
        self._stamped = [guarantees.STAMP.key in rules for rules in self._rules]
        self._state_names = design.scenario.plant.names
        self.delivered = 0

    def observe(self, tick: int, frames: Mapping[str, object]) -> None:
        plant = cast(PlantFrame, frames["plant"])
        sensor = cast(SensorFrame, frames["sensor"])
        ctrl = cast(ControllerFrame, frames["controller"])
        self.ticks = tick + 1
        x = self.final_x = plant.x
        self.max_abs_x = list(map(max, self.max_abs_x, map(abs, x)))
        bound = min(self.state_bound.at(tick * self._dt), sys.float_info.max)  # inf and NaN are beyond it
        if not sum(map(abs, x)) <= bound:  # most ticks: every |x_j| is within it, their sum too
            self._beyond(tick, x, bound)
        for slot, (st, z, bound) in enumerate(zip(self.stats, sensor.z, self._z_limits)):
            size = abs(z)
            if size > st.max_abs_z:
                st.max_abs_z = size
            if size > bound:
                st.z_over += 1
                self._violated(tick, slot, "z_over", size, bound)
        if sensor.z_post or sensor.packets or ctrl.received:  # most ticks: nothing happened
            self._events(tick, sensor, ctrl)

    def _beyond(self, tick: int, x: tuple[float, ...], bound: float) -> None:
        out = next((j for j, v in enumerate(x) if not abs(v) <= bound), None)
        if out is None:
            return
        self.diverged_ticks += 1
        if self.diverged is None:
            self.diverged = Divergence(tick, out, x[out], bound)
        if self._on_violation is not None:
            self._on_violation(Violation(tick=tick, scope=f"plant, {self._state_names[out]}", kind="plant",
                                         guarantee=guarantees.DIVERGED, value=abs(x[out]), limit=bound))

    def _events(self, tick: int, sensor: SensorFrame, ctrl: ControllerFrame) -> None:
        stats = self.stats
        for s, z_post in sensor.z_post:
            self._reception(tick, s, z_post)
        for p in sensor.packets:
            self._sent(tick, p.slot, p.t_s, p.bits)
            if self._ranged[p.slot]:  # its samples are held to the quantizer's range too
                size, limit = abs(sensor.z[p.slot]), self._modes[p.slot].range(tick)
                if size > limit:
                    stats[p.slot].overflows += 1
                    self._violated(tick, p.slot, "overflows", size, limit)
            self._pending[p.slot] = (tick, p.t_s, p.bits)
        for s in ctrl.received:
            self._delivered(s, tick)

    def _violated(self, tick: int, slot: int, key: str, value: float, limit: float) -> None:
        if self._on_violation is not None:
            cm = self._modes[slot]
            self._on_violation(Violation(tick=tick, scope=f"mode {cm.mode.index + 1}", kind=cm.guarantee_kind,
                                         guarantee=self._rules[slot][key], value=value, limit=limit))

    def _sent(self, tick: int, slot: int, t_s: float, bits: str) -> None:
        st, lim = self.stats[slot], self.limits[slot]
        g = len(bits) + self._header
        st.g_min = g if st.packets == 0 else min(st.g_min, g)
        st.g_max = max(st.g_max, g)
        st.packets += 1
        st.bits += g
        if st.last_t_s is not None:
            gap = t_s - st.last_t_s
            st.min_inter_event = min(st.min_inter_event, gap)
            if gap < lim.inter_event * INTER_EVENT_SLACK:
                st.short_intervals += 1
                self._violated(tick, slot, "short_intervals", gap, lim.inter_event)
        st.last_t_s = t_s

    def _reception(self, tick: int, slot: int, z_post: float) -> None:
        st, lim = self.stats[slot], self.limits[slot]
        ratio = abs(z_post) / lim.post
        st.receptions += 1
        st.max_post_ratio = max(st.max_post_ratio, ratio)
        if ratio > 1:
            st.post_over += 1
            self._violated(tick, slot, "post_over", abs(z_post), lim.post)

    def _delivered(self, slot: int, tick: int) -> None:
        pending = self._pending[slot]
        if pending is None:
            raise RuntimeError(f"a delivery for mode slot {slot} at tick {tick} that was never sent")
        sent, t_s, bits = pending
        self._pending[slot] = None
        st = self.stats[slot]
        delay = tick * self._dt - t_s
        st.delivered += 1
        st.max_delay = max(st.max_delay, delay)
        if delay > self.limits[slot].delay * DELAY_SLACK:
            st.late += 1
            self._violated(tick, slot, "late", delay, self.limits[slot].delay)
        st.delay_ticks[tick - sent] = st.delay_ticks.get(tick - sent, 0) + 1
        if self._stamped[slot]:
            self._stamp(tick, slot, t_s, bits)
        self.delivered += 1
        self._digest.update(f"{slot},{sent},{bits},{tick}\n".encode())
        if self._on_delivery is not None:
            self._on_delivery(slot, delay)

    def _stamp(self, tick: int, slot: int, t_s: float, bits: str) -> None:
        """How far the decoder's q(t_s) is from the t_s the sensor encoded, against the kind's resolution."""
        st, limit = self.stats[slot], self.limits[slot].stamp
        error = abs(t_s - self._modes[slot].decoded_time(bits, tick * self._dt))
        st.max_stamp_error = max(st.max_stamp_error, error)
        if error > limit * DELAY_SLACK:
            st.stamp_over += 1
            self._violated(tick, slot, guarantees.STAMP.key, error, limit)

    @property
    def digest(self) -> str:
        return self._digest.hexdigest()[:16]
