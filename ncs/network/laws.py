"""What a channel law sees of a packet and decides for it: the interface delay and loss laws share.

A channel law is a filter on the channel (docs/plugins.md), as HELICS filters are on an endpoint:
the channel hands each packet's `Fate` through its laws in the declared order (`channel.order`,
delay then loss by default), each law returning the fate as it leaves it. Every law is asked about
every packet, lost or not, so what one law draws never depends on another's outcome; a law later in
the order sees what the earlier ones decided (a loss law after the delay sees the packet's delay).
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, Protocol

from ncs import plugins

if TYPE_CHECKING:
    from ncs.scheme.design import Design


class Sent(Protocol):
    """A packet as a channel law sees it (ncs.roles.frames.Packet)."""

    @property
    def slot(self) -> int:
        """Which channel mode sent it."""
        ...

    @property
    def bits(self) -> str:
        """Its payload, '0'/'1' characters."""
        ...

    @property
    def t_s(self) -> float:
        """The triggering time its bits encode (only the adversarial delay reads it)."""
        ...


@dataclass(frozen=True)
class Fate:
    """What the channel's laws decided for a packet so far: its delay in whole ticks (0 before a
    delay law) and whether it is lost."""

    sent: int  # the tick it was sent at
    delay: int = 0
    lost: bool = False


class ChannelLaw(plugins.PlugIn):
    """One law of the channel: built once per run from the design, its validated parameters and its
    own random stream (seeded from the scenario's seed, so a run is reproducible)."""

    key: ClassVar[str]  # the scenario key of its kind, in errors

    def __init__(self, design: Design, params: plugins.Params, rng: random.Random) -> None:
        self.design = design
        self.params = params
        self.rng = rng

    def apply(self, packet: Sent, fate: Fate) -> Fate:
        """The packet's fate after this law."""
        raise NotImplementedError
