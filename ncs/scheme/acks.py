"""What the sensor does when an acknowledgement never comes (docs/channel.md, "When a packet is lost").

The paper's sensor learns of a reception through the control input and sends again only after it
(eq. eq:ets). On a lossy channel that acknowledgement may never come, and the sensor would wait
forever. The policy, for every scheme:

* Time-out. A delivery within gamma is acknowledged at most D + 1 ticks after its packet left
  (D the channel's longest draw, one tick for the acknowledgement), so a packet not acknowledged
  by then is given up: lost, or later than the design allows. The mode is free again at that tick
  and the trigger decides as usual; |z| has grown past J meanwhile, so an event-triggered mode
  sends at once (a retransmission, of fresh content: t_s is now and the sign is z's now).
* The controller does nothing new: it cannot tell a lost packet from no event (it sees bits and
  t_c alone), and it decodes a packet given up that arrives after all like any other (its t_s
  mis-resolved when t_c - t_s > gamma), which the run counts and records.
* Which packet an acknowledgement is for. Only a packet given up can arrive while its mode has
  another in flight; then the sensor cannot know from the mode's number alone which one arrived.
  It finds out from the controller's x^ (Assumption xhatassump!: the sensor knows x^): the packets
  that arrived are those whose jumps, from its own x^, give the controller's to the bit. When a
  packet given up may be among them the sensor takes x^ from the controller's frame. Two packets
  with the same bits jump alike, so the match can take one for the other; x^ is right either way,
  and the channel's reading of the sensor's promises (ChannelRole.quiet_through) ends them at every
  delivery to a free mode, so the windows stay sound.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from typing import NamedTuple

KEPT = 8  # packets given up a mode remembers (newest first): a later one may still arrive
MOST_TRIALS = 4096  # assignments of packets to acknowledgements tried before the policy stops guessing


class Sent(NamedTuple):
    bits: str
    tick: int  # the tick it left at


Jumped = Callable[[Sequence[tuple[int, str]]], tuple[float, ...]]  # (slot, bits) deliveries -> x^ after their jumps


class AckPolicy:
    """Per channel mode: the packet in flight, the tick the sensor gives up on it, and the packets
    given up that may still arrive. Pure bookkeeping; the sensor asks and tells it."""

    def __init__(self, modes: int, timeout: int) -> None:
        self.timeout = timeout  # ticks after a packet left at which an acknowledgement is overdue
        self.in_flight: list[Sent | None] = [None] * modes
        self._given_up: list[list[Sent]] = [[] for _ in range(modes)]

    def sent(self, slot: int, bits: str, tick: int) -> None:
        self.in_flight[slot] = Sent(bits, tick)

    def acknowledge(self, slot: int) -> str:
        """The mode's packet in flight is acknowledged: its bits, for the jump the controller made."""
        sent = self.in_flight[slot]
        if sent is None:
            raise RuntimeError(f"acknowledgement for mode slot {slot}, which has no packet in flight")
        self.in_flight[slot] = None
        return sent.bits

    def expire(self, tick: int) -> list[int]:
        """Give up the packets whose acknowledgement is overdue at `tick` (after this tick's
        acknowledgements); the slots of those given up."""
        out = []
        for slot, sent in enumerate(self.in_flight):
            if sent is not None and tick - sent.tick >= self.timeout:
                self.in_flight[slot] = None
                self._given_up[slot] = [sent, *self._given_up[slot][:KEPT - 1]]
                out.append(slot)
        return out

    def plain(self, received: Sequence[int]) -> bool:
        """True when every acknowledgement is for its mode's packet in flight, for certain: no
        packet given up could be among them (the paper's case; every run without loss or late packets)."""
        return all(self.in_flight[s] is not None and not self._given_up[s] for s in received) \
            and len(set(received)) == len(received)

    def resolve(self, received: Sequence[int], jumped: Jumped,
                controller_xhat: tuple[float, ...]) -> list[tuple[int, str]]:
        """Settle acknowledgements that may be for packets given up: the first assignment of a
        known packet to each acknowledgement whose jumps reproduce the controller's x^ (its packet
        in flight tried first); the packets found are no longer in flight or awaited. When none
        matches (a packet given up too long ago) nothing in flight counts as acknowledged: at worst
        the sensor gives it up later and sends again. Returns the (slot, bits) found, [] for none."""
        choices = [self._candidates(s) for s in received]
        for pick in itertools.islice(itertools.product(*choices), MOST_TRIALS):
            if len(set(map(id, pick))) < len(pick):
                continue  # one packet cannot arrive twice
            if jumped([(s, p.bits) for s, p in zip(received, pick)]) == controller_xhat:
                for s, p in zip(received, pick):
                    if p is self.in_flight[s]:
                        self.in_flight[s] = None
                    else:
                        self._given_up[s].remove(p)
                return [(s, p.bits) for s, p in zip(received, pick)]
        return []

    def _candidates(self, slot: int) -> list[Sent]:
        sent = self.in_flight[slot]
        return ([] if sent is None else [sent]) + self._given_up[slot]
