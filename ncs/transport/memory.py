"""The in-memory transport: every role in one process, frames passed by reference."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Protocol, cast

from ncs.roles.dataflow import ORDER, Role
from ncs.roles.frames import SensorFrame
from ncs.roles.network import NetworkRole
from ncs.roles.sensor import SensorRole

Observer = Callable[[int, dict[str, object]], None]


class Clock(Protocol):
    """When each tick may start (ncs.runtime.clock: virtual, paced, realtime)."""

    def start(self) -> None: ...
    def step(self, tick: int) -> None: ...


def run(roles: Mapping[str, Role], ticks: int, observe: Observer, clock: Clock | None = None) -> None:
    """Step every role through ticks 0 .. ticks-1 in dataflow order, each tick once `clock` says it
    is due (None: virtual time, as fast as it computes); `observe` sees each tick's frames.

    One dict holds each role's latest frame: stepping in ORDER, that is exactly the frame of tick
    k - L for every input with lookahead L (None before the first), so no per-role inputs are built."""
    plan = [(name, roles[name].step) for name in ORDER]
    latest: dict[str, object] = dict.fromkeys(ORDER)
    if clock is not None:
        clock.start()
    for tick in range(ticks):
        if clock is not None:
            clock.step(tick)
        for name, step in plan:
            latest[name] = step(tick, latest)
        observe(tick, dict(latest))


def run_shared(loops: Sequence[Mapping[str, Role]], network: NetworkRole, ticks: int,
               observe: Sequence[Observer]) -> None:
    """Many loops on one shared network, ticks 0 .. ticks-1: per tick every loop's plant, sensor
    and controller in dataflow order, then the network with every loop's packets of the tick in
    place of each loop's channel (the same lookahead of one); `observe[i]` sees loop i's frames.
    A later acknowledgement holds its sensor's mode (ncs.roles.network)."""
    own = [name for name in ORDER if name != "channel"]
    plans = [[(name, roles[name].step) for name in own] for roles in loops]
    sensors = [cast(SensorRole, roles["sensor"]) for roles in loops]
    latest: list[dict[str, object]] = [dict.fromkeys(ORDER) for _ in loops]
    for tick in range(ticks):
        for plan, frames in zip(plans, latest):
            for name, step in plan:
                frames[name] = step(tick, frames)
        delivered, holds = network.step(tick, [cast(SensorFrame, frames["sensor"]) for frames in latest])
        for frames, channel, sensor, held, seen in zip(latest, delivered, sensors, holds, observe):
            frames["channel"] = channel
            for h in held:
                sensor.hold(h.slot, h.sent, h.until)
            seen(tick, dict(frames))
