"""Delay laws: the whole ticks d >= 1 the channel holds each packet for (docs/channel.md, docs/plugins.md).

A packet sent at tick k is delivered at k + d, so Delta = d dt; the paper's channel keeps d within
D = `Scenario.max_delay_ticks` (t_c - t_s <= gamma for the encoded t_s). The built-in laws, by
`channel.delay`: "uniform" (1 ... D, or up to `delay.max` past gamma), "max" (always D), "fixed"
(`channel.fixed`), "adversarial" and "trace"; a user's law is `{ kind = "module:Class", params = {..} }`,
a subclass of `DelayLaw` with its own `Params`.

`"adversarial"` is the worst channel the paper allows (eq. gammma: any delay up to gamma, from no
distribution): it sees each packet, t_s included, runs the decoder for every admissible d and picks
the d that leaves the largest timing error |t_s - q(t_c)|, the longest such d on a tie, since the
reception error grows with the delay (proof of Lemma lemmasu). `"trace"` replays a trace's delays
in order, cycled (read at design: ncs.scheme.trace).
"""

from __future__ import annotations

import functools
import random
from collections.abc import Callable
from typing import TYPE_CHECKING

from ncs import plugins
from ncs.errors import ScenarioError
from ncs.network.laws import ChannelLaw, Fate, Sent
from ncs.numeric.ticks import in_ticks
from ncs.scenario import DELAY_KINDS, PluginLaw, UniformDelay

if TYPE_CHECKING:
    from ncs.scheme.design import Design


class DelayLaw(ChannelLaw):
    """A delay law: subclass it, give it a `Params` model (ncs.Params) if it takes parameters, and
    define `delay`. `self.design` is the run's design (`self.design.scenario.dt`, `.max_delay_ticks`),
    `self.params` its validated parameters, `self.rng` its random stream."""

    key = "channel.delay"

    def delay(self, tick: int, packet: Sent) -> int:
        """The whole ticks d >= 1 that `packet`, sent at `tick`, takes."""
        raise NotImplementedError

    def apply(self, packet: Sent, fate: Fate) -> Fate:
        """`fate` (the laws before this one's verdict on `packet`) with this law's delay, checked whole."""
        d = self.delay(fate.sent, packet)
        if type(d) is not int or d < 1:
            raise ScenarioError(f"{self.key} = {type(self).__name__}: gave d = {d!r} for a packet sent at tick "
                                f"{fate.sent}; a delay law gives whole ticks d >= 1 (an int)")
        return Fate(fate.sent, fate.delay + d, fate.lost)


class Uniform(DelayLaw):
    """d uniform in {1 ... D}, or in {1 ... max/dt} for `channel.delay = { kind = "uniform", max = S }`."""

    def __init__(self, design: Design, params: plugins.Params, rng: random.Random) -> None:
        super().__init__(design, params, rng)
        sc = design.scenario
        delay = sc.channel.delay
        self._most = sc.delay_ticks(delay.max) if isinstance(delay, UniformDelay) else sc.max_delay_ticks

    def delay(self, tick: int, packet: Sent) -> int:
        most = self._most
        return 1 + min(int(self.rng.random() * most), most - 1)


class Longest(DelayLaw):
    """d = D, the longest delay gamma allows."""

    def delay(self, tick: int, packet: Sent) -> int:
        return self.design.scenario.max_delay_ticks


class Fixed(DelayLaw):
    """d = channel.fixed / dt."""

    def __init__(self, design: Design, params: plugins.Params, rng: random.Random) -> None:
        super().__init__(design, params, rng)
        sc = design.scenario
        self._d = in_ticks(sc.channel.fixed, sc.dt)  # type: ignore[arg-type]

    def delay(self, tick: int, packet: Sent) -> int:
        return self._d


def worst_delay(decode: Callable[[str, float], float], packet: Sent, tick: int, dt: float, most: int) -> int:
    """The d in 1..most maximizing (|t_s - q(t_c)|, d) for t_c = (tick + d) dt, q = decode(bits, t_c):
    the decoder's largest timing error, the longest delay among equals."""
    return max(range(1, most + 1), key=lambda d: (abs(packet.t_s - decode(packet.bits, (tick + d) * dt)), d))


class Adversarial(DelayLaw):
    """The d up to D that leaves the decoder's largest timing error (the module's docstring)."""

    def __init__(self, design: Design, params: plugins.Params, rng: random.Random) -> None:
        super().__init__(design, params, rng)
        # q(t_s) as the decoder finds it; for a kind with memory, that memory is 0 here: only a kind
        # whose q does not depend on t_c has one (no-timing), and for it every d ranks alike
        self._decoders = [functools.partial(cm.decoded_time_after, 0) for cm in design.channel_modes]

    def delay(self, tick: int, packet: Sent) -> int:
        sc = self.design.scenario
        return worst_delay(self._decoders[packet.slot], packet, tick, sc.dt, sc.max_delay_ticks)


class Trace(DelayLaw):
    """The trace's delays (ticks) in order, one per packet, from its start again after its end."""

    def __init__(self, design: Design, params: plugins.Params, rng: random.Random) -> None:
        super().__init__(design, params, rng)
        self._drawn = 0

    def delay(self, tick: int, packet: Sent) -> int:
        trace = self.design.delay_trace
        d = trace[self._drawn % len(trace)]
        self._drawn += 1
        return d


DELAYS = plugins.Registry("channel.delay.kind", DelayLaw, plugins.DELAYS, DELAY_KINDS, {
    "uniform": Uniform, "max": Longest, "fixed": Fixed, "adversarial": Adversarial, "trace": Trace})


def law(design: Design) -> DelayLaw:
    """The scenario's delay law (`channel.delay`), its stream seeded from the scenario's seed."""
    sc = design.scenario
    given = sc.channel.delay
    kind, params = (given.kind, given.params) if isinstance(given, PluginLaw) else \
        ("uniform" if isinstance(given, UniformDelay) else given, None)
    cls, checked = DELAYS.resolve(kind, params)
    return cls(design, checked, random.Random(f"{sc.seed}:channel"))
