"""The in-memory transport: every role in one process, frames passed by reference."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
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


def due(ticks: int, clock: Clock | None) -> Iterable[int]:
    """Ticks 0 .. ticks-1, each once `clock` says it is due (None: at once, virtual time)."""
    return range(ticks) if clock is None else _paced(ticks, clock)


def _paced(ticks: int, clock: Clock) -> Iterator[int]:
    clock.start()
    for tick in range(ticks):
        clock.step(tick)
        yield tick


def run(roles: Mapping[str, Role], ticks: int, observe: Observer, clock: Clock | None = None) -> None:
    """Step every role through ticks 0 .. ticks-1 in dataflow order, each tick once `clock` says it
    is due (None: virtual time, as fast as it computes); `observe` sees each tick's frames.

    One dict holds each role's latest frame: stepping in ORDER, that is exactly the frame of tick
    k - L for every input with lookahead L (None before the first), so no per-role inputs are built."""
    run_each([roles], ticks, [observe], clock)


def run_each(loops: Sequence[Mapping[str, Role]], ticks: int, observe: Sequence[Observer],
             clock: Clock | None = None) -> None:
    """Many loops each on its own channel, ticks 0 .. ticks-1 on `clock` (as `run`): per tick every
    loop's roles in dataflow order (as `run` steps one), loop after loop; `observe[i]` sees loop i's frames."""
    plans = [[(name, roles[name].step) for name in ORDER] for roles in loops]
    latest: list[dict[str, object]] = [dict.fromkeys(ORDER) for _ in loops]
    for tick in due(ticks, clock):
        for plan, frames, seen in zip(plans, latest, observe):
            for name, step in plan:
                frames[name] = step(tick, frames)
            seen(tick, dict(frames))


def run_shared(loops: Sequence[Mapping[str, Role]], network: NetworkRole, ticks: int,
               observe: Sequence[Observer], clock: Clock | None = None) -> None:
    """Many loops on one shared network, ticks 0 .. ticks-1 on `clock` (as `run`): per tick every
    loop's plant, sensor and controller in dataflow order, then the network with every loop's
    packets of the tick in place of each loop's channel (the same lookahead of one); `observe[i]` sees loop i's frames.
    A later acknowledgement holds its sensor's mode (ncs.roles.network)."""
    own = [name for name in ORDER if name != "channel"]
    plans = [[(name, roles[name].step) for name in own] for roles in loops]
    sensors = [cast(SensorRole, roles["sensor"]) for roles in loops]
    latest: list[dict[str, object]] = [dict.fromkeys(ORDER) for _ in loops]
    for tick in due(ticks, clock):
        for plan, frames in zip(plans, latest):
            for name, step in plan:
                frames[name] = step(tick, frames)
        delivered, holds = network.step(tick, [cast(SensorFrame, frames["sensor"]) for frames in latest])
        for frames, channel, sensor, held, seen in zip(latest, delivered, sensors, holds, observe):
            frames["channel"] = channel
            for h in held:
                sensor.hold(h.slot, h.sent, h.until)
            seen(tick, dict(frames))
