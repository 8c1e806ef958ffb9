"""Channel shaper role: bounded delays on the tick grid, payload bits forwarded alone.

A packet sent at tick k is delivered at tick k + d with d in {1 ... D}, so Delta = d dt and the
bound t_c - t_s <= gamma holds exactly for the encoded t_s (D from `Scenario.max_delay_ticks`).
At tick k the channel emits what is due at k + 1 (lookahead 1); the controller takes t_c from
the tick it receives at, never from the channel.

What happens to each packet is the channel's laws' to decide (ncs.network.channel): its delay law
(`channel.delay`: the paper's channel, the adversarial one, a trace, or a user's) and its loss law
(`channel.loss`), applied in `channel.order`. Past the paper's assumptions (docs/channel.md) a
delay may pass gamma, and a lost packet is never delivered: its mode's sensor gives it up D + 1
ticks after it left (ncs.scheme.acks).
"""

from __future__ import annotations

from collections.abc import Mapping

from ncs.network.channel import laws
from ncs.network.laws import Fate
from ncs.roles.dataflow import Plain
from ncs.roles.frames import ChannelFrame, Delivery, Packet, SensorFrame
from ncs.scheme.design import Design


class ChannelRole(Plain):
    name = "channel"

    def __init__(self, design: Design) -> None:
        self._laws = laws(design)
        self._header = design.header_bits
        self._most = design.scenario.max_delay_ticks
        self._ticks = design.scenario.ticks
        self._due: dict[int, list[tuple[Packet, int]]] = {}  # by delivery tick: (packet, tick sent)
        self._last: dict[int, tuple[int, int | None]] = {}  # per slot, its latest packet: (tick sent, due or None: lost)
        self._recent: list[tuple[int, int]] = []  # (slot, tick due) of the packets delivered at the last two ticks
        self.bits = 0  # payload bits carried, mode header included

    def step(self, tick: int, inputs: Mapping[str, object]) -> ChannelFrame:
        sensor = inputs["sensor"]
        assert isinstance(sensor, SensorFrame)
        for p in sensor.packets:
            self.carry(tick, p)
        arriving = self.arrivals(tick + 1)
        if self._recent or arriving:  # most ticks: nothing arrives
            self._recent = [(s, due) for s, due in self._recent if due >= tick] + [(p.slot, tick + 1) for p, _ in arriving]
        return ChannelFrame(tuple(Delivery(p.slot, p.bits) for p, _ in arriving))

    def carry(self, tick: int, packet: Packet) -> int | None:
        """Take a packet sent at `tick`: the tick it is due at, or None when the channel loses it.
        Every law is asked about every packet, lost or not, so the delays drawn do not depend on the losses."""
        fate = Fate(tick)
        for law in self._laws:
            fate = law.apply(packet, fate)
        at, lost = tick + fate.delay, fate.lost
        if not lost:
            self._due.setdefault(at, []).append((packet, tick))
        due = None if lost else at
        self._last[packet.slot] = (tick, due)
        self.bits += len(packet.bits) + self._header
        return due

    def arrivals(self, tick: int) -> list[tuple[Packet, int]]:
        """The packets delivered at `tick`, in the order they were sent, each with the tick it was sent at."""
        return self._due.pop(tick, [])

    def quiet_through(self, promise: tuple[int, ...], blocked: int) -> int:
        """The last tick through which the sensor's frames certainly hold no packet, from its
        promise per channel mode (ncs.roles.promises): a tick, or `blocked` for a mode whose
        packet is in flight, which cannot send again before the tick after its delivery, or after
        the tick its sensor gives it up at (D + 1 ticks after it left: lost, or late). Either ends at
        any delivery to the mode: a free mode's z moves (a packet given up arrives late), a blocked
        mode may take it for its own (same bits: ncs.scheme.acks); one delivered at the last tick
        stepped or the next may be too recent for the promise to know of it."""
        due_first: dict[int, int] = {}  # per slot, the earliest tick a packet of it is due at
        queued = [(p.slot, tick) for tick, arriving in self._due.items() for p, _ in arriving]
        for slot, tick in queued + self._recent:
            due_first[slot] = min(due_first.get(slot, tick), tick)

        def quiet(slot: int, promised: int) -> int:
            cap = due_first.get(slot, promised if promised != blocked else self._ticks)
            if promised != blocked:
                return min(promised, cap)
            sent, due = self._last.get(slot, (-1, -1))
            if due is None:  # lost: its sensor gives it up D + 1 ticks after it left
                return min(sent + self._most, cap)
            if not any(p.slot == slot and at == sent for p, at in self._due.get(due, ())):
                return -1  # delivered at a tick already passed: no promise
            return min(due, sent + self._most, cap)

        return min((quiet(slot, promised) for slot, promised in enumerate(promise)), default=-1)

    def close(self) -> None:
        pass
