"""The network kinds many loops can share: each a class of the registry `NETWORKS` (`network.kind`:
a built-in name or a user's "module:Class", docs/plugins.md), which makes the model a run steps
(a `SharedNetwork`: ncs.network.base) and the delay bound the fixed point takes (ncs.network.fixed_point).
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

from ncs import plugins
from ncs.errors import ScenarioError
from ncs.network import ns3
from ncs.network.base import DelayBound, Flow, SharedNetwork, Time, unbounded
from ncs.network.can import Can, can_bound
from ncs.network.link import AFTER_GIVE_UP, FRAMINGS, Link, LinkSpec, link_bound
from ncs.network.tdma import Tdma, TdmaSpec, tdma_bound
from ncs.scenario import NETWORK_KINDS, Network


def link_spec(net: Network, framing_name: str | None = None) -> LinkSpec:
    """The link (or a TDMA medium) the [network] table describes (`framing_name`: the framing a
    model imposes, ns-3's, in place of network.framing)."""
    framing = FRAMINGS[framing_name or net.framing or "none"]
    overhead = net.overhead if net.overhead is not None else framing.overhead
    bg = net.background
    return LinkSpec(capacity=Fraction(net.capacity or 0), overhead=overhead, whole_bytes=framing.whole_bytes,
                    propagation=Fraction(net.propagation), queue=net.queue, buffer=net.buffer,
                    background_rate=Fraction(bg.rate) if bg else Fraction(0), background_size=bg.size if bg else 0)


def tdma_spec(net: Network, loops: int) -> TdmaSpec:
    """The TDMA cycle for `loops` loops: network.slots slots, by default one per loop."""
    return TdmaSpec(link=link_spec(net), slot=Fraction(net.slot or 0), slots=net.slots or loops)


class NetworkModel(plugins.PlugIn):
    """A kind of shared network: subclass it, give it a `Params` model (ncs.Params) if it takes
    parameters ([network.params]), and define `model` and `bound`. `self.net` is the [network] table."""

    def __init__(self, net: Network, params: plugins.Params) -> None:
        self.net = net
        self.params = params

    def model(self, loops: int, dt: float, seed: int) -> SharedNetwork:
        """The network a run of `loops` loops steps, on the tick grid `dt` s (`seed`: its random phase)."""
        raise NotImplementedError

    def bound(self, flows: list[Flow], i: int) -> DelayBound:
        """Flow `i`'s worst-case delay among `flows`, with its terms."""
        raise NotImplementedError

    def bound_after_give_up(self, flows: list[Flow], i: int, spacing: Sequence[Time]) -> DelayBound:
        """Flow `i`'s worst-case delay among `flows` once packets are given up, so that a flow may have
        several packets in the network at once, at least `spacing` [j] apart for flow j ((D + 1) dt:
        docs/network.md, "After a give-up"). By default none is derived: the analysis rests on one
        packet per flow (a FIFO link overrides it)."""
        return unbounded(flows[i].loop, AFTER_GIVE_UP, self.bound(flows, i).analysis)

    @property
    def uses_periods(self) -> bool:
        """Whether the bound looks at the flows' inter-arrival times (a priority analysis does; FIFO
        and TDMA do not): without it, flows of equal bits share one bound."""
        return False


class Ideal(NetworkModel):
    """Each loop on its own channel: no shared network to model or bound."""

    def model(self, loops: int, dt: float, seed: int) -> SharedNetwork:
        raise ScenarioError('network.kind = "ideal": each loop has its own channel; no shared network to model')

    def bound(self, flows: list[Flow], i: int) -> DelayBound:
        raise ScenarioError('network.kind = "ideal": each loop has its own channel; no shared network to bound')


class LinkNetwork(NetworkModel):
    """One shared link: a FIFO or priority queue, a buffer, background traffic (ncs.network.link)."""

    def __init__(self, net: Network, params: plugins.Params) -> None:
        super().__init__(net, params)
        self._spec = link_spec(net)

    @property
    def uses_periods(self) -> bool:
        return self.net.queue == "priority"

    def model(self, loops: int, dt: float, seed: int) -> SharedNetwork:
        return Link(self._spec, dt, seed)

    def bound(self, flows: list[Flow], i: int) -> DelayBound:
        return link_bound(self._spec, flows, i)

    def bound_after_give_up(self, flows: list[Flow], i: int, spacing: Sequence[Time]) -> DelayBound:
        return link_bound(self._spec, flows, i, spacing)


class CanNetwork(NetworkModel):
    """A CAN 2.0A bus at network.capacity bit/s (ncs.network.can)."""

    @property
    def uses_periods(self) -> bool:
        return True

    def model(self, loops: int, dt: float, seed: int) -> SharedNetwork:
        return Can(Fraction(self.net.capacity or 0), dt)

    def bound(self, flows: list[Flow], i: int) -> DelayBound:
        return can_bound(Fraction(self.net.capacity or 0), flows, i)


class TdmaNetwork(NetworkModel):
    """A slot per loop in a fixed cycle (ncs.network.tdma)."""

    def model(self, loops: int, dt: float, seed: int) -> SharedNetwork:
        return Tdma(tdma_spec(self.net, loops), dt)

    def bound(self, flows: list[Flow], i: int) -> DelayBound:
        return tdma_bound(tdma_spec(self.net, len({f.loop for f in flows})), flows, i)


class Ns3Network(NetworkModel):
    """The network as ns-3 simulates it (ncs.network.ns3, the extra ncs[ns3]): `model = "p2p"`, one
    point-to-point link with a FIFO queue disc, bounded as a FIFO link of ns-3's framing; `"wifi"`,
    802.11a ad hoc, which has no worst-case delay (random backoff, collisions, retries)."""

    def __init__(self, net: Network, params: plugins.Params) -> None:
        super().__init__(net, params)
        self._wifi = net.model == "wifi"
        if self._wifi:
            self._spec = LinkSpec(capacity=Fraction(net.capacity or 0), overhead=ns3.WIFI_FRAMING, whole_bytes=True)
        else:
            self._spec = link_spec(net, "udp-ipv4-ppp-ns3")

    def model(self, loops: int, dt: float, seed: int) -> SharedNetwork:
        # the scenario's own mistakes first, whether or not the extra is installed
        ns3.bps(self._spec.capacity)
        if self._wifi:
            ns3.wifi_rate(self._spec.capacity)
        ns3.require()  # ns-3 itself is imported at the first step
        if self._wifi:
            return ns3.Ns3Wifi(self._spec, dt, seed, loops)
        return ns3.Ns3P2p(self._spec, dt, seed, loops)

    def bound(self, flows: list[Flow], i: int) -> DelayBound:
        if self._wifi:
            return unbounded(flows[i].loop, "802.11's random backoff, collisions and retries have no worst case",
                             ns3.WIFI_ANALYSIS)
        return link_bound(self._spec, flows, i)


NETWORKS = plugins.Registry("network.kind", NetworkModel, plugins.NETWORKS, NETWORK_KINDS, {
    "ideal": Ideal, "link": LinkNetwork, "can": CanNetwork, "tdma": TdmaNetwork, "ns3": Ns3Network})


def network_model(net: Network) -> NetworkModel:
    """The [network] table's kind, found (a plug-in imported only when allowed), its params validated."""
    cls, params = NETWORKS.resolve(net.kind, net.params)
    return cls(net, params)
