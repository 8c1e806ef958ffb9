"""Channel shaper role: bounded delays on the tick grid, payload bits forwarded alone.

A packet sent at tick k is delivered at tick k + d with d in {1 ... D}, so Delta = d dt and the
bound t_c - t_s <= gamma holds exactly for the encoded t_s (D from `Scenario.max_delay_ticks`).
At tick k the channel emits what is due at k + 1 (lookahead 1); the controller takes t_c from
the tick it receives at, never from the channel.

`channel.delay = "adversarial"` is the worst channel the paper allows (eq. gammma: any delay up
to gamma, from no distribution): it sees each packet, t_s included, runs the decoder for every
admissible d and picks the d that leaves the largest timing error |t_s - q(t_c)|, the longest
such d on a tie, since the reception error grows with the delay (proof of Lemma lemmasu).
"""

from __future__ import annotations

import random
from collections.abc import Callable, Mapping

from ncs.numeric.ticks import in_ticks
from ncs.roles.frames import ChannelFrame, Delivery, Packet, SensorFrame
from ncs.scheme.design import Design

DelayLaw = Callable[[int, Packet], int]  # (tick the packet is sent at, the packet) -> d in ticks


def worst_delay(decode: Callable[[str, float], float], packet: Packet, tick: int, dt: float, most: int) -> int:
    """The d in 1..most maximizing (|t_s - q(t_c)|, d) for t_c = (tick + d) dt, q = decode(bits, t_c):
    the decoder's largest timing error, the longest delay among equals."""
    return max(range(1, most + 1), key=lambda d: (abs(packet.t_s - decode(packet.bits, (tick + d) * dt)), d))


def delay_law(design: Design, seed: int) -> DelayLaw:
    """The choice of d (ticks) for the scenario's `channel.delay`."""
    sc = design.scenario
    most = sc.max_delay_ticks
    if sc.channel.delay == "max":
        return lambda tick, packet: most
    if sc.channel.delay == "fixed":
        fixed = in_ticks(sc.channel.fixed, sc.dt)  # type: ignore[arg-type]
        return lambda tick, packet: fixed
    if sc.channel.delay == "adversarial":
        decoders = [cm.decoded_time for cm in design.channel_modes]  # q(t_s) as the decoder finds it
        return lambda tick, packet: worst_delay(decoders[packet.slot], packet, tick, sc.dt, most)
    rng = random.Random(f"{seed}:channel")
    return lambda tick, packet: 1 + min(int(rng.random() * most), most - 1)


class ChannelRole:
    name = "channel"

    def __init__(self, design: Design) -> None:
        self._delay = delay_law(design, design.scenario.seed)
        self._header = design.header_bits
        self._due: dict[int, list[Delivery]] = {}
        self.bits = 0  # payload bits carried, mode header included

    def step(self, tick: int, inputs: Mapping[str, object]) -> ChannelFrame:
        sensor = inputs["sensor"]
        assert isinstance(sensor, SensorFrame)
        for p in sensor.packets:
            self._due.setdefault(tick + self._delay(tick, p), []).append(Delivery(p.slot, p.bits))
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
