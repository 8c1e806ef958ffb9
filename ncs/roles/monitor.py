"""The run's bookkeeping: reads every role's frame each tick and checks the paper's guarantees.

Pure like the roles: the same class runs in `ncs sim` and behind the recorder of a distributed
run, so both report the same numbers. The trace digest covers, for every delivered packet, its
mode slot, sent tick, bits and delivered tick, in delivery order.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import cast

from ncs.roles.frames import ControllerFrame, PlantFrame, SensorFrame
from ncs.scheme.design import ChannelMode, Design


@dataclass
class ModeStats:
    packets: int = 0
    bits: int = 0
    g_min: int = 0
    g_max: int = 0
    receptions: int = 0
    max_abs_z: float = 0.0
    max_post_ratio: float = 0.0  # max |z(t_c+)|/(rho0 J)
    post_over: int = 0  # receptions with |z(t_c+)| > rho0 J
    min_inter_event: float = math.inf
    max_delay: float = 0.0  # max t_c - t_s over deliveries (s)
    delay_ticks: dict[int, int] = field(default_factory=dict)  # histogram of t_c - sent tick
    last_t_s: float | None = None
    overflows: int = 0  # periodic baseline: samples with |z(t_s)| beyond the quantizer's range


class Monitor:
    def __init__(self, design: Design) -> None:
        self._design = design
        self._modes = design.channel_modes
        self._dt = design.dt
        self._header = design.header_bits
        self.stats = [ModeStats() for _ in self._modes]
        n = design.scenario.plant.n
        self.max_abs_x = [0.0] * n
        self.final_x: tuple[float, ...] = tuple(design.scenario.plant.x0)
        self.ticks = 0
        self._pending: list[tuple[int, float, str] | None] = [None] * len(self._modes)
        self._digest = hashlib.sha256()
        self.delivered = 0

    def observe(self, tick: int, frames: Mapping[str, object]) -> None:
        plant = cast(PlantFrame, frames["plant"])
        sensor = cast(SensorFrame, frames["sensor"])
        ctrl = cast(ControllerFrame, frames["controller"])
        self.ticks = tick + 1
        x = self.final_x = plant.x
        self.max_abs_x = list(map(max, self.max_abs_x, map(abs, x)))
        stats = self.stats
        for st, z in zip(stats, sensor.z):
            if abs(z) > st.max_abs_z:
                st.max_abs_z = abs(z)
        if sensor.z_post or sensor.packets or ctrl.received:  # most ticks: nothing happened
            self._events(tick, sensor, ctrl)

    def _events(self, tick: int, sensor: SensorFrame, ctrl: ControllerFrame) -> None:
        stats = self.stats
        for s, z_post in sensor.z_post:
            self._reception(stats[s], self._modes[s], z_post)
        for p in sensor.packets:
            self._sent(stats[p.slot], tick, p.t_s, p.bits)
            q = self._modes[p.slot].quantizer
            if q is not None and abs(sensor.z[p.slot]) > q.range(tick // self._modes[p.slot].period):
                stats[p.slot].overflows += 1
            self._pending[p.slot] = (tick, p.t_s, p.bits)
        for s in ctrl.received:
            self._delivered(s, tick)

    def _sent(self, st: ModeStats, tick: int, t_s: float, bits: str) -> None:
        g = len(bits) + self._header
        st.g_min = g if st.packets == 0 else min(st.g_min, g)
        st.g_max = max(st.g_max, g)
        st.packets += 1
        st.bits += g
        if st.last_t_s is not None:
            st.min_inter_event = min(st.min_inter_event, t_s - st.last_t_s)
        st.last_t_s = t_s

    def _reception(self, st: ModeStats, cm: ChannelMode, z_post: float) -> None:
        ratio = abs(z_post) / (cm.rho0 * cm.J)
        st.receptions += 1
        st.max_post_ratio = max(st.max_post_ratio, ratio)
        if ratio > 1:
            st.post_over += 1

    def _delivered(self, slot: int, tick: int) -> None:
        pending = self._pending[slot]
        if pending is None:
            raise RuntimeError(f"a delivery for mode slot {slot} at tick {tick} that was never sent")
        sent, t_s, bits = pending
        self._pending[slot] = None
        st = self.stats[slot]
        st.max_delay = max(st.max_delay, tick * self._dt - t_s)
        st.delay_ticks[tick - sent] = st.delay_ticks.get(tick - sent, 0) + 1
        self.delivered += 1
        self._digest.update(f"{slot},{sent},{bits},{tick}\n".encode())

    @property
    def digest(self) -> str:
        return self._digest.hexdigest()[:16]
