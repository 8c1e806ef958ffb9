"""network.kind = "ns3" (ncs/network/ns3.py, docs/network.md "ns-3"): refused in one line without
the extra; with it, ns-3's point-to-point link carries the loops in lockstep with the ticks, and
its per-packet delays and the run's digest are the built-in link's with ns-3's framing."""

from __future__ import annotations

import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import pytest

from ncs import api
from ncs.network import ns3
from ncs.record.analysis import analyze_loops
from ncs.runtime.local import NetworkSimResult, simulate_network

from support import leftovers, new_run_id

# issue 34's cross-validation: 4 pendulums, 64 kbit/s, 2 ms of propagation
FOUR = ("network.loops=4", "network.capacity=64000", "network.propagation=0.002")
REFUSE = ("pendulum", "--set", "network.loops=2", "--set", "network.capacity=64000", "--set", "network.kind=ns3")


def test_without_the_extra_a_run_on_ns3_is_refused_in_one_line_naming_it() -> None:
    """Runs whether or not the extra is installed: the modules are hidden from the child."""
    hide = "import sys; sys.modules['ns'] = sys.modules['cppyy'] = None; from ncs.cli.main import entry; entry()"
    done = subprocess.run([sys.executable, "-c", hide, "sim", *REFUSE], check=False, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr
    assert 'network.kind = "ns3"' in lines[0] and "pip install 'ncs[ns3]'" in lines[0]
    # everything else runs as ever without it
    link = subprocess.run([sys.executable, "-c", hide, "sim", *REFUSE[:-1], "network.kind=link", "--set", "duration=0.2"],
                          check=False, capture_output=True, text=True, timeout=120)
    assert link.returncode == 0, link.stderr


@pytest.mark.parametrize("hidden", [False, True])
def test_ncs_up_of_ns3_is_refused_in_one_line_before_any_process_starts(hidden: bool) -> None:
    """ns-3 says when an acknowledgement came only once it has simulated it, and the network
    process's promises do not read that yet: `ncs up` refuses it (exit 2, one line), with the extra
    or without it, and starts no process of the run."""
    run_id = new_run_id("ns3-up")
    hide = "import sys; sys.modules['ns'] = sys.modules['cppyy'] = None; " if hidden else ""
    done = subprocess.run([sys.executable, "-c", hide + "from ncs.cli.main import entry; entry()", "up", *REFUSE,
                           "--run-id", run_id], check=False, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert 'network.kind = "ns3": not under ncs up yet' in lines[0] and "ncs sim" in lines[0]
    assert not leftovers(run_id)


@pytest.mark.parametrize(("sets", "key"), [(("network.model=lte",), "network.model"),
                                           (("network.model=wifi",), "network.capacity"),  # not an 802.11a rate
                                           (("network.framing=udp-ipv4-ppp",), "network.framing"),
                                           (("network.capacity=64000.5",), "network.capacity"),
                                           (("network.kind=link", "network.model=p2p"), "network.model")])
def test_bad_ns3_keys_are_refused_in_one_line(sets: tuple[str, ...], key: str) -> None:
    args = [a for s in sets for a in ("--set", s)]
    done = subprocess.run([sys.executable, "-m", "ncs", "sim", *REFUSE, *args], check=False, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1 and key in done.stderr, done.stderr


def _sim(*sets: str) -> NetworkSimResult:
    return simulate_network(api.design(api.load("pendulum", [*FOUR, *sets])))


def _fates(run: NetworkSimResult) -> dict[tuple[int, int, int], tuple[int | None, Fraction | None, int | None]]:
    assert run.network is not None
    return {(n, slot, sent): (f.tick, f.delay, f.acked)
            for n, port in enumerate(run.network.ports) for (slot, sent), f in port.fates.items()}


def _needs_ns3() -> None:
    pytest.importorskip("ns", reason="the extra ncs[ns3] is not installed (pip install 'ncs[ns3]')")


@pytest.fixture(scope="module")
def ns3_run() -> NetworkSimResult:
    _needs_ns3()
    return _sim("network.kind=ns3")


# issue 34's command; and 8 kbit/s under the worst disturbance, where acknowledgements come back
# ticks after their delivery (ns-3 learns of them only then: the sensor's mode is held meanwhile)
@pytest.mark.parametrize("sets", [(), ("network.capacity=8000", "plant.disturbance.kind=worst")])
def test_ns3_p2p_gives_the_built_in_links_delays_and_digest_with_ns3s_framing(sets: tuple[str, ...]) -> None:
    """Every packet's delivery tick and acknowledgement tick, and the digest, equal the built-in
    FIFO link's with framing "udp-ipv4-ppp-ns3"; each delay to the double's last bit (the link
    reads propagation = 0.002 as the double's exact value, ns-3 as 2 000 000 ns). An
    acknowledgement still on its way back when the run ends is None in ns-3's fates."""
    _needs_ns3()
    ns3, link = _sim("network.kind=ns3", *sets), _sim("network.kind=link", "network.framing=udp-ipv4-ppp-ns3", *sets)
    ours, theirs = _fates(ns3), _fates(link)
    assert ours.keys() == theirs.keys() and len(ours) > 20
    for key, (tick, delay, acked) in ours.items():
        assert tick == theirs[key][0] and acked in (theirs[key][2], None), key
        assert delay is not None and abs(delay - Fraction(theirs[key][1] or 0)) < Fraction(1, 10**15), key
    assert sum(f[2] is None for f in ours.values()) <= 4  # at most one per loop, at the end
    assert ns3.summary.digest == link.summary.digest
    counts = ("delivered", "over_bound", "delays_past_gamma", "dropped")
    for ns3_loop, link_loop in zip(ns3.summary.to_dict()["network"]["per_loop"], link.summary.to_dict()["network"]["per_loop"]):
        assert [ns3_loop[k] for k in counts] == [link_loop[k] for k in counts]
        assert ns3_loop["delay_max"] == pytest.approx(link_loop["delay_max"], rel=1e-12)


def test_ns3s_frame_is_five_bytes_short_of_ppp_in_hdlc_framing(ns3_run: NetworkSimResult) -> None:
    """The quickest packet takes 2 ms + whole bytes at 64 kbit/s in ns-3 (UDP 8 B, IPv4 20 B, a
    2-byte PppHeader and the payload in whole bytes); framing "udp-ipv4-ppp" (RFC 1662: 7 B of
    PPP with flag, address, control and FCS) takes 5 B more."""
    quickest = min(f[1] for f in _fates(ns3_run).values() if f[1] is not None)
    on_wire = (quickest - Fraction(2, 1000)) * 64000 / 8
    assert on_wire.denominator == 1 and on_wire >= 30 + 1
    ppp = _sim("network.kind=link", "network.framing=udp-ipv4-ppp")
    quickest_ppp = min(f[1] for f in _fates(ppp).values() if f[1] is not None)
    assert abs(quickest_ppp - quickest - Fraction(5 * 8, 64000)) < Fraction(1, 10**15)


def test_a_second_ns3_run_in_the_same_process_repeats_the_digest(ns3_run: NetworkSimResult) -> None:
    """ns-3's simulator is one per process: destroyed at the end of a run and built anew, the
    same seeds give the same run; another seed another."""
    assert _sim("network.kind=ns3").summary.digest == ns3_run.summary.digest
    assert _sim("network.kind=ns3", "seed=2").summary.digest != ns3_run.summary.digest


def test_eight_loops_over_ns3_wifi_repeat_their_digest_and_have_no_derived_bound() -> None:
    """802.11a ad hoc at 6 Mbit/s: every delay at least the frame's bits at the data rate (the PHY
    preamble, interframe spaces and backoff come on top), the bound none (random backoff), and a
    second run in the same process the same digest."""
    _needs_ns3()
    wifi = ("network.loops=8", "network.capacity=6000000", "network.kind=ns3", "network.model=wifi", "duration=2")
    first = simulate_network(api.design(api.load("pendulum", list(wifi))))
    assert first.network is not None and first.summary.network is not None
    assert first.summary.network.delay_bound == float("inf") and "no worst case" in first.summary.network.bound["why"]
    fates = [f for port in first.network.ports for f in port.fates.values()]
    assert len(fates) > 20 and all(f.tick is not None for f in fates)
    # the shortest frame: one payload byte + UDP 8 + IPv4 20 + MAC 24 + LLC/SNAP 8 + FCS 4 bytes
    assert min(f.delay for f in fates if f.delay is not None) > Fraction(65 * 8, 6_000_000)
    assert simulate_network(api.design(api.load("pendulum", list(wifi)))).summary.digest == first.summary.digest


def test_ncs_capacity_over_ns3_p2p_counts_and_confirms_the_built_in_links_rows() -> None:
    """The count is analytic (the bound of ns-3's frame), the confirming run goes over ns-3: the
    same rows as over the built-in link with that framing."""
    _needs_ns3()
    net = ["network.capacity=64000", "network.propagation=0.002"]
    ns3 = api.capacity(api.load("pendulum", [*net, "network.kind=ns3"]), ("timing",), duration=1).to_dict()
    link = api.capacity(api.load("pendulum", [*net, "network.kind=link", "network.framing=udp-ipv4-ppp-ns3"]),
                        ("timing",), duration=1).to_dict()
    assert ns3["rows"] == link["rows"] and ns3["rows"][0]["ok"] and ns3["rows"][0]["max_loops"] > 1


def test_an_ns3_run_recorded_is_analyzed_to_its_digest_without_running_ns3(tmp_path: Path,
                                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """The recording holds every step (an acknowledgement still out at its delivery as null); the
    analysis replays them, so it reads the run's digest and builds no simulator."""
    _needs_ns3()
    sc = api.load("pendulum", [*FOUR, "network.capacity=8000", "plant.disturbance.kind=worst", "network.kind=ns3"])
    run = api.simulate_network(sc, record=tmp_path / "run.mcap")

    def refuse(self: ns3.Simulated) -> None:
        raise AssertionError("the analysis built ns-3's simulator")

    monkeypatch.setattr(ns3.Simulated, "_build", refuse)
    assert analyze_loops(tmp_path / "run.mcap").summary.digest == run.summary.digest


def test_a_mode_is_held_at_every_tick_its_acknowledgement_is_still_out_of_ns3() -> None:
    """One packet, then nothing in the network: the ticks between its delivery and its
    acknowledgement (2.4 ticks each way) still step ns-3 and hold the mode to the tick after next;
    a network role that took them for idle ticks (nothing queued, nothing offered) would skip
    ns-3's step and send no hold."""
    _needs_ns3()
    from ncs.network import fixed_point
    from ncs.roles.frames import Packet, SensorFrame
    from ncs.roles.network import Hold, shared_role
    from ncs.runtime.local import loops_of

    design = api.design(api.load("pendulum", [*FOUR, "network.kind=ns3", "network.propagation=0.012"]))
    run, sc = loops_of(design), design.scenario
    role = shared_role(sc.network, run.designs, run.bounds, fixed_point.model(sc.network, len(run.designs), sc.dt, sc.seed))
    quiet = SensorFrame((), (), ())
    try:
        role.step(0, [SensorFrame((Packet(0, "0" * 64, 0.0),), (), ()), *[quiet] * (len(run.designs) - 1)])
        held_while_out = []
        for tick in range(1, 20):
            _, holds = role.step(tick, [quiet] * len(run.designs))
            fate = role.ports[0].fates.get((0, 0))
            if fate is not None and fate.acked is None:
                held_while_out.append(Hold(0, 0, tick + 2) in holds[0])
        fate = role.ports[0].fates[(0, 0)]
    finally:
        role.close()
    assert fate.tick is not None and fate.acked is not None and fate.acked > fate.tick + 1, fate
    assert len(held_while_out) >= 2 and all(held_while_out), held_while_out
