"""The laws of one loop's channel, composed in the declared order (`channel.order`, docs/plugins.md).

What composes: the one delay law (`channel.delay`) and the one loss law (`channel.loss`), in
either order; each is asked about every packet, and a later one sees the earlier one's decision in
the packet's `Fate`. What does not: a second law of the same point (the scenario has one of each),
and a shared network ([network], ncs.network.fixed_point), which replaces the channel's laws by its
queue (a loss law beside one is refused: ncs.runtime.local).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ncs.network import delay, loss
from ncs.network.laws import ChannelLaw

if TYPE_CHECKING:
    from ncs.scheme.design import Design


def laws(design: Design) -> tuple[ChannelLaw, ...]:
    """The channel's laws in `channel.order`, each found (a plug-in imported only when allowed) and
    its parameters validated: the errors a scenario's laws can give, given before a role runs."""
    made: dict[str, ChannelLaw] = {"delay": delay.law(design), "loss": loss.law(design)}
    return tuple(made[name] for name in design.scenario.channel.order)
