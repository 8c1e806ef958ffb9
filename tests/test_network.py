"""Shared networks (ncs.network): every derived bound holds against the model's own per-packet
delays, the CAN analysis matches a case worked by hand, the TDMA bound is tight, the gamma fixed
point is a fixed point, and bad [network] keys are refused by name."""

from __future__ import annotations

import random
from fractions import Fraction

import pytest

from ncs import scenario
from ncs.errors import ScenarioError
from ncs.network import can, fixed_point, link, tdma
from ncs.network.base import Delivered, Flow, Offer, SharedNetwork

DT = 0.005
MS = Fraction(1, 1000)


def drive(net: SharedNetwork, flows: list[Flow], ticks: int, seed: int | None) -> list[Delivered]:
    """Each flow offers a packet as soon as it may: one in flight (again the tick after its delivery
    and its acknowledgement), at least its period after the last; with a seed, after a random
    extra wait of 0-3 ticks (seed None: the densest pattern, every flow at once from tick 0)."""
    rng = random.Random(seed)
    period = [round(f.period / Fraction(DT)) for f in flows]
    free = [0 if seed is None else rng.randrange(4) for _ in flows]
    last = [-(10**9)] * len(flows)
    out = []
    for k in range(ticks):
        offers = []
        for i, f in enumerate(flows):
            if free[i] is not None and k >= max(free[i], last[i] + period[i]):
                offers.append(Offer(f.loop, f.bits, f.priority))
                last[i], free[i] = k, None  # type: ignore[call-overload]
        step = net.step(k, offers)
        assert not step.dropped
        for d in step.delivered:
            i = d.offer.loop
            free[i] = max(d.tick + 1, d.acked) + (0 if seed is None else rng.randrange(4))
            out.append(d)
    return out


def flows_for(bits: list[int], priorities: list[int] | None = None, period_ticks: int = 2) -> list[Flow]:
    return [Flow(loop=i, bits=b, priority=(priorities or list(range(len(bits))))[i], period=period_ticks * Fraction(DT))
            for i, b in enumerate(bits)]


@pytest.mark.parametrize("framing", ["none", "udp-ipv4-ppp", "802.15.4"])
@pytest.mark.parametrize("loops", [1, 3, 12])
@pytest.mark.parametrize("seed", [None, 1, 2])
def test_fifo_link_bound_never_below_a_delay(framing: str, loops: int, seed: int | None) -> None:
    f = link.FRAMINGS[framing]
    spec = link.LinkSpec(capacity=Fraction(250_000), overhead=f.overhead, whole_bytes=f.whole_bytes,
                         propagation=Fraction(1, 1000), buffer=loops)
    bits = [1 + (7 * i * i + 3) % 60 for i in range(loops)]  # payloads of 1 to 60 bits
    flows = flows_for(bits)
    delays = drive(link.Link(spec, DT), flows, 400, seed)
    assert len(delays) > 20
    for d in delays:
        bound = link.link_bound(spec, flows, d.offer.loop)
        assert d.delay <= bound.exact, (d, bound)
    if seed is None and loops > 1:  # all at once at tick 0: the last packet out meets the bound exactly
        first = [d for d in delays if d.sent == 0]
        assert max(d.delay for d in first) == link.link_bound(spec, flows, 0).exact


def test_fifo_bound_after_give_ups_holds_with_the_window_of_packets_given_up() -> None:
    """Give-ups on a FIFO link (docs/network.md, "After a give-up"): flow 0 gives its packet up 2
    ticks after it left (G_0 = 10 ms) and sends again, 20 bits longer (a recovery packet); flows 1-5
    give up after 40 ticks. At 20 kbit/s, 600 bits of packets take 30 ms > G_0, so flow 0 piles up
    packets in the FIFO. By hand, with L_0 = 120 bits (its longest), L_j = 100 (rate 120/0.01 +
    5 x 100/0.2 = 14.5 kbit/s < 20): n_0 = 1, S = (120 + 500)/20000 = 31 ms; n_0 = 1 + floor(31/10) = 4,
    S = 49 ms; n_0 = 5, 55 ms; n_0 = 6, 61 ms; n_0 = 7, 67 ms; n_0 = 7: S* = 67 ms, n_j = 1 (67 ms <
    0.2 s). Every delay is within it, and past the one-packet bound."""
    spec = link.LinkSpec(capacity=Fraction(20_000))
    ticks = [2, 40, 40, 40, 40, 40]
    spacing = [t * Fraction(DT) for t in ticks]
    longest = [120, 100, 100, 100, 100, 100]
    flows = flows_for(longest)
    assert link.fifo_window([spec.wire_bits(b) for b in longest], spacing, spec.capacity, 0) == [7, 1, 1, 1, 1, 1]
    bound = link.link_bound(spec, flows, 1, spacing)
    assert bound.exact == Fraction(67, 1000)
    net, free, out = link.Link(spec, DT), [0] * 6, []
    in_flight: dict[int, int] = {}  # flow -> the tick its packet left
    for k in range(400):
        offers = []
        for i in range(6):
            if i in in_flight and k >= in_flight[i] + ticks[i]:
                del in_flight[i]  # given up: sent again at once, as a recovery packet
                free[i] = k
            if i not in in_flight and k >= free[i]:
                offers.append(Offer(i, longest[i] if k and i == 0 else 100))
                in_flight[i] = k
        for d in net.step(k, offers).delivered:
            out.append(d)
            if in_flight.get(d.offer.loop) == d.sent:
                del in_flight[d.offer.loop]
                free[d.offer.loop] = max(d.tick + 1, d.acked)
    assert max(d.delay for d in out) <= bound.exact
    assert max(d.delay for d in out) > link.link_bound(spec, flows, 1).exact  # the window mattered
    assert not link.link_bound(spec, flows, 0, [Fraction(1, 1000)] * 6).finite  # 600 bits a ms: none


@pytest.mark.parametrize("queue", ["fifo", "priority"])
@pytest.mark.parametrize("seed", [None, 3])
def test_link_with_background_bound_holds(queue: str, seed: int | None) -> None:
    spec = link.LinkSpec(capacity=Fraction(100_000), overhead=64, propagation=Fraction(0), queue=queue,  # type: ignore[arg-type]
                         background_rate=Fraction(30_000), background_size=900)
    flows = flows_for([16, 40, 8, 100, 24], priorities=[4, 0, 3, 1, 2])
    delays = drive(link.Link(spec, DT, seed=7), flows, 600, seed)
    for d in delays:
        assert d.delay <= link.link_bound(spec, flows, d.offer.loop).exact


def test_full_buffer_drops() -> None:
    spec = link.LinkSpec(capacity=Fraction(1000), buffer=2)
    step = link.Link(spec, DT).step(0, [Offer(i, 8) for i in range(3)])
    assert [d.reason for d in step.dropped] == ["full buffer"]


def test_can_frames_carry_their_overhead() -> None:
    assert [can.frame_bits(s) for s in (0, 1, 8)] == [55, 65, 135]  # 47 + 8 s + floor((34 + 8 s - 1)/4)
    assert can.frames(1) == [65] and can.frames(64) == [135] and can.frames(65) == [135, 65]


def test_can_response_times_of_the_davis_example() -> None:
    """Davis, Burns, Bril, Lukkien (2007), Section 3: three messages of 7 data bytes at 125 kbit/s,
    each frame 47 + 56 + floor(89/4) = 125 bits = 1 ms (tau = 8 us), T_A = 2.5 ms, T_B = T_C = 3.5 ms.

    A: B = 1 (a lower frame), w = 1, R = 1 + 1 = 2 ms.
    B: B = 1; w = 1 + ceil((w + tau)/2.5) 1 = 2, R(0) = 2 + 1 = 3; busy period t = 1 + ceil(t/2.5)
       + ceil(t/3.5): 3, 4, 5, 5 -> Q = 2; w(1) = 1 + 1 + ceil((w + tau)/2.5): 3, 4, 4 ->
       R(1) = 4 - 3.5 + 1 = 1.5; R = 3 ms.
    C: B = 0; w = ceil((w + tau)/2.5) + ceil((w + tau)/3.5) = 2, R(0) = 3; busy period t =
       ceil(t/2.5) + 2 ceil(t/3.5): 3, 4, 6, 7, 7 -> Q = 2; w(1) = 1 + ceil((w + tau)/2.5) +
       ceil((w + tau)/3.5): 3, 4, 5, 6, 6 -> R(1) = 6 - 3.5 + 1 = 3.5; R = 3.5 ms, not the 3 ms
       of the first instance alone (the flaw of the 1994 analysis that paper corrects)."""
    periods = [Fraction(5, 2), Fraction(7, 2), Fraction(7, 2)]
    flows = [Flow(loop=i, bits=56, priority=i, period=T * MS) for i, T in enumerate(periods)]
    assert [can.can_bound(Fraction(125_000), flows, i).exact for i in range(3)] == [2 * MS, 3 * MS, Fraction(7, 2) * MS]


@pytest.mark.parametrize("loops", [2, 4, 7])
@pytest.mark.parametrize("seed", [None, 5, 6])
def test_can_response_time_never_below_a_delay(loops: int, seed: int | None) -> None:
    order = list(range(loops))
    random.Random(loops).shuffle(order)  # identifiers in a loop order of their own
    bits = [1 + (13 * i + 5) % 90 for i in range(loops)]  # 1 to 90 bits: one or two frames
    flows = flows_for(bits, priorities=order, period_ticks=3)
    bitrate = Fraction(125_000)
    bounds = [can.can_bound(bitrate, flows, i) for i in range(loops)]
    assert all(b.finite for b in bounds)
    delays = drive(can.Can(bitrate, DT), flows, 500, seed)
    assert len(delays) > 50
    for d in delays:
        assert d.delay <= bounds[d.offer.loop].exact


def test_tdma_bound_is_tight() -> None:
    """A packet offered a tick after its slot began waits the cycle less that tick: the bound is
    the supremum, reached to within one tick."""
    spec = tdma.TdmaSpec(link=link.LinkSpec(capacity=Fraction(250_000), overhead=136, whole_bytes=True),
                         slot=Fraction(1, 100), slots=4)
    flows = flows_for([6, 6, 6, 6])
    net = tdma.Tdma(spec, DT)
    worst = Fraction(0)
    for k in range(200):  # loop k % 4 offers at every tick in turn, one packet in flight each
        step = net.step(k, [Offer(k % 4, 6)] if k % 8 < 4 else [])
        worst = max([worst] + [d.delay for d in step.delivered])
    bound = tdma.tdma_bound(spec, flows, 0).exact
    assert bound - Fraction(DT) <= worst <= bound


def _pendulum(*sets: str) -> scenario.Scenario:
    return scenario.load("pendulum", list(sets))[0]


LINK = ('network.kind="link"', "network.capacity=250000", 'network.framing="udp-ipv4-ppp"')


def test_fixed_point_is_the_smallest_gamma_covering_its_bound() -> None:
    sc = _pendulum(*LINK, "network.loops=40")
    point = fixed_point.fixed_point(sc)
    assert point.found and point.gamma is not None and point.D is not None
    assert all(b.ticks(sc.dt) <= point.D for b in point.bounds)  # type: ignore[operator]
    designs = fixed_point.Designs(sc)
    m = round(point.gamma / sc.dt)
    assert m > designs.first  # a gamma below it is tried, and fails
    below = designs.at(m - 1)
    assert isinstance(below, fixed_point.Traffic)
    worst = max(b.ticks(sc.dt) for b in fixed_point.bounds(sc.network, fixed_point.flows_of(sc.network, below, 40, sc.dt)))
    assert worst > below.D  # type: ignore[operator]


def test_no_fixed_point_says_why() -> None:
    point = fixed_point.fixed_point(_pendulum(*LINK, "duration=0.2"), loops=2000)
    assert not point.found and "no gamma from 0.01 s up to 0.2 s" in point.why


@pytest.mark.parametrize("scheme", [(), ('scheme.kind="no-timing"',),
                                    ('scheme.kind="periodic"', "scheme.period=0.12", "scheme.bits=6")])
def test_capacity_is_the_last_loop_count_with_a_fixed_point(scheme: tuple[str, ...]) -> None:
    sc = _pendulum(*LINK, *scheme)
    cap = fixed_point.capacity(sc)
    assert cap.max_loops > 1 and cap.point is not None and cap.point.found
    assert cap.point.loops == cap.max_loops and cap.beyond.loops == cap.max_loops + 1 and not cap.beyond.found


def test_tdma_capacity_is_its_slots_and_one_more_loop_has_no_slot() -> None:
    """A cycle of 4 slots of 10 ms carries 4 pendulums (their bound 40 ms + one packet is within
    gamma = 0.1 s); a fifth has no slot: no design, not the search's cap."""
    sc = _pendulum('network.kind="tdma"', "network.capacity=250000", "network.slot=0.01", "network.slots=4")
    cap = fixed_point.capacity(sc)
    assert cap.max_loops == 4 and cap.point is not None and cap.point.found
    assert cap.beyond.loops == 5 and not cap.beyond.found and "network.slots = 4: 5 loops need 5 slots" in cap.beyond.why


@pytest.mark.parametrize(("sets", "message"), [
    (('network.kind="link"', "network.capacity=0"), "network.capacity = 0: must be a finite number > 0"),
    (('network.kind="link"', "network.capacity=1e5", "network.buffer=0"), "network.buffer = 0: must be a whole number >= 1"),
    (('network.kind="can"', "network.capacity=5e5", "network.loops=3", "network.priorities=[1, 2, 1]"),
     "network.priorities = [1, 2, 1]: 1 given twice"),
    (('network.kind="tdma"', "network.capacity=1e5", "network.slot=0.001", "network.loops=5", "network.slots=4"),
     "network.loops = 5: 5 loops need 5 slots"),
    (('network.kind="wlan"',), 'network.kind = \'wlan\': must be one of "ideal", "link", "can", "tdma", "ns3" or "module:Class"'),
    (('network.kind="link"',), 'network.capacity = (not set): kind = "link" needs capacity'),
])
def test_bad_network_keys_are_named(sets: tuple[str, ...], message: str) -> None:
    with pytest.raises(ScenarioError, match=message.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")):
        _pendulum(*sets)


def test_without_a_network_table_each_loop_has_its_own_channel() -> None:
    assert _pendulum().network.kind == "ideal"
    with pytest.raises(ScenarioError, match="ideal"):
        fixed_point.fixed_point(_pendulum())
