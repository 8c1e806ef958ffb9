"""Loss laws: whether the channel loses each packet (docs/channel.md, docs/plugins.md).

The paper's channel loses none. `channel.loss = P` loses each packet independently with
probability P; `{ kind = "gilbert", p, r, k, h }` in bursts from the two-state Gilbert-Elliott chain;
a user's law is `{ kind = "module:Class", params = {..} }`, a subclass of `LossLaw` with its own
`Params`. A law draws from its own random stream, once per packet in the order the channel sees
packets, so a run without loss draws exactly the delays it drew before. A lost packet is never
delivered; its mode's sensor gives it up D + 1 ticks after it left (ncs.scheme.acks).
"""

from __future__ import annotations

import random
from typing import TYPE_CHECKING

from ncs import plugins
from ncs.network.laws import ChannelLaw, Fate, Sent
from ncs.scenario import LOSS_KINDS, GilbertLoss, PluginLaw

if TYPE_CHECKING:
    from ncs.scheme.design import Design


class LossLaw(ChannelLaw):
    """A loss law: subclass it, give it a `Params` model (ncs.Params) if it takes parameters, and
    define `lost`. `fate` is what the laws before it in `channel.order` decided (its `delay` in
    ticks once the delay law ran); `self.rng` is its random stream."""

    key = "channel.loss"

    def lost(self, packet: Sent, fate: Fate) -> bool:
        """Whether the channel loses `packet`, whose `fate` so far the laws before this one decided."""
        raise NotImplementedError

    def apply(self, packet: Sent, fate: Fate) -> Fate:
        """`fate` (the laws before this one's verdict on `packet`) lost too if this law loses it."""
        lost = self.lost(packet, fate)  # asked for every packet: its stream does not hang on the others
        return Fate(fate.sent, fate.delay, fate.lost or bool(lost))


class Independent(LossLaw):
    """Each packet lost with probability P = channel.loss, independently (none drawn for P = 0)."""

    def lost(self, packet: Sent, fate: Fate) -> bool:
        p = self.design.scenario.channel.loss
        return bool(p) and self.rng.random() < p  # type: ignore[operator]


class GilbertElliott:
    """The two-state Gilbert-Elliott loss chain, one step per packet (Gilbert 1960, Elliott 1963;
    named as in Hasslinger and Hohlfeld 2008): in the good state G a packet is delivered with
    probability k, in the bad state B with probability h; after each packet the state moves
    G -> B with probability p and B -> G with probability r. It starts in G."""

    def __init__(self, loss: GilbertLoss, rng: random.Random) -> None:
        self._loss, self._rng = loss, rng
        self.bad = False

    def __call__(self) -> bool:
        loss, rng = self._loss, self._rng
        lost = rng.random() >= (loss.h if self.bad else loss.k)
        self.bad = rng.random() < (1 - loss.r if self.bad else loss.p)
        return lost


class Gilbert(LossLaw):
    """channel.loss = { kind = "gilbert", p, r, k, h }: the chain above, stepped once per packet."""

    def __init__(self, design: Design, params: plugins.Params, rng: random.Random) -> None:
        super().__init__(design, params, rng)
        loss = design.scenario.channel.loss
        assert isinstance(loss, GilbertLoss)
        self._chain = GilbertElliott(loss, rng)

    def lost(self, packet: Sent, fate: Fate) -> bool:
        return self._chain()


LOSSES = plugins.Registry("channel.loss.kind", LossLaw, plugins.LOSSES, LOSS_KINDS,
                          {"independent": Independent, "gilbert": Gilbert})


def law(design: Design) -> LossLaw:
    """The scenario's loss law (`channel.loss`), its stream seeded from the scenario's seed."""
    sc = design.scenario
    given = sc.channel.loss
    kind, params = (given.kind, given.params) if isinstance(given, PluginLaw) else \
        ("gilbert" if isinstance(given, GilbertLoss) else "independent", None)
    cls, checked = LOSSES.resolve(kind, params)
    return cls(design, checked, random.Random(f"{sc.seed}:loss"))
