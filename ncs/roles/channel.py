"""Channel shaper role: bounded random delays on the tick grid, payload bits forwarded alone.

A packet sent at tick k is delivered at tick k + d with d in {1 ... D}, so Delta = d dt and the
bound t_c - t_s <= gamma holds exactly for the encoded t_s (D from `Scenario.max_delay_ticks`).
At tick k the channel emits what is due at k + 1 (lookahead 1); the controller takes t_c from
the tick it receives at, never from the channel.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Mapping

from ncs.roles.frames import ChannelFrame, Delivery, SensorFrame
from ncs.scheme.design import Design


def delay_law(design: Design, seed: int) -> Callable[[], int]:
    """The draw of d (ticks) for the scenario's `channel.delay`."""
    sc = design.scenario
    most = sc.max_delay_ticks
    if sc.channel.delay == "max":
        return lambda: most
    if sc.channel.delay == "fixed":
        fixed = round(sc.channel.fixed / sc.dt)  # type: ignore[operator]
        return lambda: fixed
    rng = random.Random(f"{seed}:channel")
    return lambda: 1 + min(int(rng.random() * most), most - 1)


class ChannelRole:
    name = "channel"

    def __init__(self, design: Design) -> None:
        self._draw = delay_law(design, design.scenario.seed)
        self._header = design.header_bits
        self._due: dict[int, list[Delivery]] = {}
        self.bits = 0  # payload bits carried, mode header included

    def step(self, tick: int, inputs: Mapping[str, object]) -> ChannelFrame:
        sensor = inputs["sensor"]
        assert isinstance(sensor, SensorFrame)
        for p in sensor.packets:
            self._due.setdefault(tick + self._draw(), []).append(Delivery(p.slot, p.bits))
            self.bits += len(p.bits) + self._header
        return ChannelFrame(tuple(self._due.pop(tick + 1, ())))

    def quiet_through(self, promise: tuple[int, ...], blocked: int) -> int:
        """The last tick through which the sensor's frames certainly hold no packet, from its
        promise per channel mode (ncs.roles.promises): a tick, or `blocked` for a mode whose
        packet is in flight, which cannot send again before the tick after its delivery."""
        due = {d.slot: tick for tick, ds in self._due.items() for d in ds}
        # a blocked mode no longer due here was delivered at a tick already passed: no promise
        return min((due.get(slot, -1) if quiet == blocked else quiet for slot, quiet in enumerate(promise)),
                   default=-1)

    def close(self) -> None:
        pass
