"""Many loops on one network in `ncs sim` (ncs.runtime.local.simulate_network, docs/network.md):
each loop its own roles, guarantees and summary, one shared network in place of their channels,
every measured delay held against the derived bound, delays past gamma and drops counted per
loop as broken assumptions, and a single loop without [network] exactly as before."""

from __future__ import annotations

import json
import re
from fractions import Fraction
from pathlib import Path

import pytest

from ncs import api
from ncs.errors import ScenarioError
from ncs.plants.model import design_for
from ncs.roles.frames import ControllerFrame, PlantFrame
from ncs.roles.sensor import SensorRole
from ncs.runtime.local import simulate_network

from support import SCENARIOS, ncs

EIGHT = "pendulum-8-link"
SHORT = "duration=1"


def _run(name: str, *sets: str) -> api.LoopsRun:
    return api.simulate_network(api.load(name, list(sets)))


def test_eight_pendulums_on_a_link_each_hold_their_guarantees_within_the_derived_bound() -> None:
    run = _run(EIGHT, SHORT)
    s = run.summary
    assert run.ok and len(s.loops) == 8 and [r.seed for r in s.loops] == list(range(1, 9))
    assert s.network is not None and s.network.kind == "link"
    assert 0 < s.network.delay_max <= s.network.delay_bound
    # 8 packets of 288 bits (8 payload bits in whole bytes + 280 of UDP/IPv4/PPP) at 250 kbit/s
    assert s.network.delay_bound == pytest.approx(8 * 288 / 250_000, rel=1e-12)
    for r in s.loops:
        network = [c for c in r.checks if c.scope == "network"]
        assert len(network) == 1 and network[0].held and network[0].of == r.delivered
        assert r.assumptions_held and r.ok
    assert s.digest == _run(EIGHT, SHORT).summary.digest  # deterministic
    assert s.digest != _run(EIGHT, SHORT, "seed=2").summary.digest


def test_ncs_sim_prints_a_summary_per_loop_and_the_network() -> None:
    out = json.loads(ncs("sim", EIGHT, "--json", "--set", SHORT).stdout)
    assert out["ok"] and len(out["loops"]) == 8 and out["digest"] == _run(EIGHT, SHORT).summary.digest
    assert {"delay_max", "delay_bound", "bound", "delays_past_gamma", "dropped", "utilization",
            "per_loop"} <= set(out["network"])
    assert all(p["delays_past_gamma"] == 0 and p["delay_max"] <= p["delay_bound"] for p in out["network"]["per_loop"])
    text = ncs("sim", EIGHT, "--set", SHORT).stdout
    assert "8 loops on one shared link network" in text and "own packet L_0/(C - rho_b)" in text


def test_a_cut_capacity_counts_delays_past_gamma_per_loop_as_broken_assumptions() -> None:
    """At 6 kbit/s one 288-bit packet takes 48 ms and eight of them 0.384 s, past gamma = 0.1 s:
    delays pass gamma, each counted in its loop, every broken check only after that; and while
    every assumption held no delay passed the derived bound."""
    s = _run(EIGHT, "network.capacity=6000").summary
    assert s.network is not None and not s.ok and not s.assumptions_held
    per_loop = [p.delays_past_gamma for p in s.network.per_loop]
    assert sum(per_loop) == s.network.delays_past_gamma > 0
    assert per_loop == [sum(m.delays_over_gamma for m in r.modes) for r in s.loops]
    for r in s.loops:
        assert all(c.violations_assumed == 0 for c in r.broken), [c.name for c in r.broken]
        bound = next(c for c in r.checks if c.scope == "network")
        assert bound.violations_assumed == 0


def test_a_delay_past_gamma_and_its_recovery_packets_stay_within_the_bound_of_the_packets_offered(
        tmp_path: Path) -> None:
    """Eight periodic pendulums (T = 0.12 s, R = 6 bits) on a FIFO link of 23.1 kbit/s with 280 bits of
    overhead per packet, payload in bits: all sample at once, so the last of eight 286-bit packets
    arrives 8 x 286/23100 = 99.05 ms after it left, d = 20 ticks > D = 19: loop 7's packets pass
    gamma at every sample, each given up and followed by a 7-bit recovery packet. Its delay is then
    (7 x 286 + 287)/23100 = 99.09 ms, past the bound of the design's packets (99.05 ms); the bound of
    the packets offered so far (docs/network.md, "After a give-up": sojourns stay below the give-up
    time (D + 1) dt = 0.1 s, so one packet per loop) holds every delay, reached exactly."""
    path = tmp_path / "p8.toml"
    path.write_text((SCENARIOS / f"{EIGHT}.toml").read_text().replace('framing = "udp-ipv4-ppp"', "overhead = 280"))
    s = _run(str(path), 'scheme.kind="periodic"', "scheme.period=0.12", "scheme.bits=6", "network.capacity=23100").summary
    net = s.network
    assert net is not None and net.unbounded == 0
    assert [p.delays_past_gamma for p in net.per_loop] == [0] * 7 + [net.delays_past_gamma] and net.delays_past_gamma > 30
    late = s.loops[7]
    assert not late.assumptions_held and all(r.assumptions_held for r in s.loops[:7])
    assert all(c.violations_assumed == 0 for c in late.broken)  # whatever broke, broke after the assumption did
    assert late.modes[0].g_max > late.modes[0].g_min == 6  # recovery packets, longer than g
    assert net.design_bound == pytest.approx(8 * 286 / 23100, rel=1e-12) and net.design_bound < net.delay_max
    assert net.delay_bound == pytest.approx((7 * 286 + 287) / 23100, rel=1e-12) and net.delay_max <= net.delay_bound
    for r, p in zip(s.loops, net.per_loop):
        check = next(c for c in r.checks if c.scope == "network")
        assert check.held and check.of == r.delivered and p.over_bound == 0 and p.delay_max <= p.delay_bound


def test_after_a_give_up_a_window_too_wide_for_the_link_is_no_bound_counted_apart() -> None:
    """At 8 kbit/s the design's bound for eight loops is 0.288 s, past the give-up time 0.1 s: once a
    packet is given up, each loop may have a packet every 0.1 s in the FIFO, 8 x 288 bits / 0.1 s >
    8 kbit/s, and no window bounds the queue; the deliveries after it are held to no bound, and said so."""
    s = _run(EIGHT, "network.capacity=8000").summary
    assert s.network is not None and s.network.delays_past_gamma > 0 and s.network.unbounded > 0
    assert s.network.delay_bound == float("inf") and s.network.design_bound == pytest.approx(0.288, rel=1e-12)
    checks = [next(c for c in r.checks if c.scope == "network") for r in s.loops]
    assert all(c.held for c in checks)
    assert any("with no finite bound, not held to one" in c.detail for c in checks)


def test_a_full_buffer_is_a_drop_counted_per_loop() -> None:
    s = _run(EIGHT, "network.capacity=6000", "network.buffer=2").summary
    assert s.network is not None and s.network.dropped.get("full buffer", 0) > 0
    # a loop counts a drop when its sensor gives the packet up, D + 1 ticks after it left (as a
    # loss): one packet of its one mode dropped in the run's last D + 1 ticks is the network's alone
    for r, p in zip(s.loops, s.network.per_loop):
        assert 0 <= p.dropped.get("full buffer", 0) - sum(m.lost for m in r.modes) <= len(r.modes)
    assert sum(p.dropped.get("full buffer", 0) for p in s.network.per_loop) == s.network.dropped["full buffer"]


def test_a_drop_on_the_network_is_a_loss_whose_next_packet_recovers() -> None:
    """A packet the shared network drops is given up as a loss, so its loop's next packet is a recovery
    packet (ncs.scheme.recovery, longer than the paper's g bits), and every reception, delivered within
    gamma, leaves |z(t_c+)| <= rho0 J; with the paper's packet only, a loop's reception does not."""
    sets = ("network.capacity=20000", "network.buffer=2", "duration=20")
    s = _run(EIGHT, *sets).summary
    assert s.network is not None and s.network.dropped.get("full buffer", 0) > 0 and s.network.delays_past_gamma == 0
    hit = [r.modes[0] for r in s.loops if r.modes[0].lost]
    assert hit and all(m.g_max > m.g_min for m in hit)  # a recovery packet sent after each loop's loss
    assert all(r.modes[0].max_post_ratio <= 1 for r in s.loops) and all(r.diverged_at is None for r in s.loops)
    paper = _run(EIGHT, *sets, "scheme.recovery=false").summary
    assert all(r.modes[0].g_max == r.modes[0].g_min for r in paper.loops)
    assert any(r.modes[0].max_post_ratio > 1 for r in paper.loops)


def test_an_acknowledgement_that_comes_later_holds_the_mode() -> None:
    """The network says the acknowledgement of the packet sent at tick 0 reaches the sensor at
    tick 9: the mode sends again only then, though the controller received it at tick 1 and |z|
    stays above J."""
    design = design_for(api.load("pendulum"))
    far = (0.0, 0.0, 0.0, 0.5)  # far from x^ = 0: the unstable mode's |z| is past J at every tick
    zero = (0.0,) * 4

    def sends(hold: bool) -> list[int]:
        sensor, ticks = SensorRole(design), []
        for k in range(12):
            received = (0,) if k == 2 else ()  # delivered at tick 1: the sensor reads it at 2
            frame = sensor.step(k, {"plant": PlantFrame(far, zero), "controller": ControllerFrame((0.0,), received, zero)})
            if frame.packets:
                ticks.append(k)
                if hold and k == 0:
                    sensor.hold(0, 0, 9)
        return ticks

    assert sends(hold=False)[:2] == [0, 2]
    assert sends(hold=True)[:2] == [0, 9]


def test_the_network_port_records_each_packets_fate_and_its_acknowledgement() -> None:
    r = simulate_network(design_for(api.load(EIGHT, [SHORT, "network.propagation=0.004"])))
    assert r.network is not None
    fates = [f for port in r.network.ports for f in port.fates.values()]
    assert fates and all(f.tick is not None and f.acked is not None and f.delay is not None for f in fates)
    # the acknowledgement comes back over the link: the propagation twice, at least
    assert all(f.acked * Fraction(5, 1000) >= f.delay + Fraction(4, 1000) for f in fates)  # type: ignore[operator]


@pytest.mark.parametrize(("sets", "message"), [
    (["network.loops=0"], "network.loops = 0: must be a whole number >= 1"),
    (['network.kind="tdma"', "network.slot=0.001", "network.slots=4"], "network.loops = 8: 8 loops need 8 slots"),
    (["channel.loss=0.1"], "channel.loss: with network.kind = \"link\" the network drops packets by its own rules"),
    (["network.capacity=0"], "network.capacity = 0: must be a finite number > 0"),
    (["network.capacity=-250000"], "network.capacity = -250000: must be a finite number > 0"),
    (["network.buffer=0"], "network.buffer = 0: must be a whole number >= 1"),
    (['network.kind="can"', "network.priorities=[3, 1, 2, 3, 4, 5, 6, 7]"],
     "network.priorities = [3, 1, 2, 3, 4, 5, 6, 7]: 3 given twice"),
])
def test_bad_input_is_one_line_naming_the_key(sets: list[str], message: str) -> None:
    done = ncs("sim", EIGHT, *[a for s in sets for a in ("--set", s)], check=False)
    assert done.returncode == 2 and message in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


# ncs up of many loops: tests/test_up_network.py; recording them: tests/test_loops_record.py


def test_copies_of_a_loop_without_a_shared_network_run_each_on_its_own_channel() -> None:
    s = _run("pendulum", "network.loops=3", SHORT).summary
    one = api.simulate(api.load("pendulum", [SHORT])).summary
    assert s.network is None and len(s.loops) == 3 and s.loops[0].digest == one.digest
    assert [r.seed for r in s.loops] == [1, 2, 3]


def test_the_single_loop_runner_refuses_many_loops() -> None:
    with pytest.raises(ScenarioError, match="network: this command runs one loop"):
        api.simulate(api.load(EIGHT, [SHORT]))


def test_theory_prints_the_network_bound_with_its_terms_and_the_fixed_point() -> None:
    out = json.loads(ncs("theory", EIGHT, "--json").stdout)["network"]
    assert out["loops"] == 8 and out["covered"] and out["delay_bound"] == pytest.approx(8 * 288 / 250_000, rel=1e-12)
    terms = out["bounds"][0]["terms"]
    assert [t["name"] for t in terms] == ["propagation", "own packet L_0/(C - rho_b)",
                                          "one packet of each of the 7 other loops"]
    assert sum(t["seconds"] for t in terms) == pytest.approx(out["delay_bound"], rel=1e-12)
    point = out["fixed_point"]
    assert point["gamma"] is not None and point["bound"]["seconds"] <= point["gamma"]
    cut = ncs("theory", EIGHT, "--set", "network.capacity=8000").stdout
    assert "delay bound at gamma = 0.1 s: 0.288 s" in cut and "PAST gamma" in cut and "fixed point: gamma* = " in cut
    assert "one packet of each of the 7 other loops" in cut
    none = ncs("theory", EIGHT, "--set", "network.capacity=100", "--set", "duration=0.5").stdout
    assert "fixed point: none (no gamma from" in none
    assert "network" not in json.loads(ncs("theory", "pendulum", "--json").stdout)


def test_capacity_counts_loops_per_scheme_confirmed_by_runs_and_refused_at_one_more() -> None:
    """A 40 kbit/s link with UDP/IPv4/PPP framing: timing and periodic packets of 6 bits go as one
    byte, 288 bits on the wire, so the count is the largest N with d(N x 288 bits / 40 kbit/s) <= D =
    19 ticks: 13 loops (93.6 ms, 19 ticks), 14 (100.8 ms) is past. A no-timing packet grows with the
    time since the one before: within a run of 0.5 s up to 12 bits (sign and the Exp-Golomb code of
    floor(0.5/w) + 2 = 59 cells), two bytes, 296 bits: 12 loops (88.8 ms, 18 ticks: gamma* = 0.095 s),
    13 (96.2 ms, 20 ticks) is past. Confirmed by runs of 0.5 s; one loop more has no design."""
    out = json.loads(ncs("capacity", "pendulum", "--set", "network.capacity=40000", "--set",
                         'network.framing="udp-ipv4-ppp"', "--duration", "0.5", "--json").stdout)
    rows = {r["scheme"]: r for r in out["rows"]}
    assert set(rows) == {"timing", "no-timing", "periodic"} and out["ok"] and out["duration"] == 0.5
    expected = {"timing": (13, 0.1, "0.1008 s"), "no-timing": (12, 0.095, "0.0962 s"), "periodic": (13, 0.1, "0.1008 s")}
    for kind, r in rows.items():
        most, gamma, past = expected[kind]
        assert {"scheme", "max_loops", "gamma", "R_s_per_loop", "utilization", "ok"} <= set(r)
        assert r["ok"] and r["max_loops"] == most and r["gamma"] == pytest.approx(gamma)
        assert f"{most} loops at gamma = {gamma:g} s: every guarantee held, 0 delays past gamma" in r["confirmed"]
        assert r["beyond"].startswith(f"no design for {most + 1} loops: ") and f"loop 0's bound is {past}" in r["beyond"]


def test_capacity_needs_a_network_and_names_the_key() -> None:
    done = ncs("capacity", "pendulum", check=False)
    assert done.returncode == 2 and "network.capacity: ncs capacity needs a network" in done.stderr, done.stderr


def test_a_capacity_not_confirmed_exits_3() -> None:
    """No design for even one loop (a 2 kbit/s link: one 288-bit packet takes 0.144 s > gamma)."""
    done = ncs("capacity", "pendulum", "--set", "network.capacity=2000", "--set", 'network.framing="udp-ipv4-ppp"',
               "--schemes", "timing", "--no-run", check=False)
    assert done.returncode == 3 and "not confirmed for timing" in done.stderr, done.stderr
    assert re.search(r"^  timing +0 +- ", done.stdout, flags=re.M), done.stdout


def test_without_a_finite_bound_the_network_check_is_skipped_not_broken() -> None:
    """Eight loops on a 20 kbit/s CAN bus at the two-tick inter-arrival: the lowest identifiers'
    level utilization passes 1, so they have no finite bound; their check says so, and holds."""
    s = _run("pendulum", 'network.kind="can"', "network.capacity=20000", "network.loops=8", SHORT).summary
    assert s.network is not None and s.network.delay_bound == float("inf")
    checks = [next(c for c in r.checks if c.scope == "network") for r in s.loops]
    assert any(c.skipped for c in checks) and all(c.held for c in checks)
    assert all(c.skipped or c.of == r.delivered for c, r in zip(checks, s.loops))


MIXED = """name = "mixed"
duration = 1.0
dt = 0.005
seed = 1

[plant]
kind = "linear"
A = [[0, 1, 0, 0], [0, -0.1818, 2.6730, 0], [0, 0, 0, 1], [0, -0.4545, 31.1800, 0]]
B = [[0], [1.8180], [0], [4.5450]]
x0 = [0, 0, 0, 0.1001]
xhat0 = [0, 0, 0, 0.10]
disturbance = { kind = "uniform", bound = 0.2 }

[controller]
K = [[-1.00, -2.04, 20.36, 3.93]]

[network]
kind = "link"
loops = 4
capacity = 50000.0
framing = "802.15.4"

[[loop]]

[[loop]]
seed = 7
disturbance = { bound = 0.1 }

[[loop]]
scheme = { kind = "no-timing" }

[[loop]]
scenario = "sub/scalar.toml"
"""


def _mixed(tmp_path: Path, text: str = MIXED) -> Path:
    (tmp_path / "sub").mkdir(exist_ok=True)
    (tmp_path / "sub" / "scalar.toml").write_text((SCENARIOS / "scalar.toml").read_text())
    path = tmp_path / "mixed.toml"
    path.write_text(text)
    return path


def test_loop_tables_are_loops_of_their_own_on_one_network(tmp_path: Path) -> None:
    """[[loop]] tables: this file's loop, one with its own seed and disturbance, one under the
    no-timing scheme, and the scalar plant of a file named relative to this one."""
    path = _mixed(tmp_path)
    s = api.simulate_network(api.load(path)).summary
    assert s.ok and s.network is not None and 0 < s.network.delay_max <= s.network.delay_bound
    assert [r.seed for r in s.loops] == [1, 7, 3, 4]
    assert [r.M for r in s.loops] == [0.2, 0.1, 0.2, api.load("scalar").plant.disturbance.bound]
    assert s.loops[2].modes[0].kind == "no-timing" and len(s.loops[3].states) == 1
    assert all(r.duration == 1.0 for r in s.loops)
    out = json.loads(ncs("theory", path, "--json").stdout)["network"]
    assert out["fixed_point"]["gamma"] is None and "not sought for [[loop]] tables" in out["fixed_point"]["why"]
    refused = ncs("capacity", path, check=False)
    assert refused.returncode == 2 and "loop: ncs capacity counts copies of one loop" in refused.stderr


@pytest.mark.parametrize(("old", "new", "message"), [
    ("loops = 4", "loops = 3", "network.loops = 3: 4 [[loop]] tables need network.loops = 4"),
    ('scenario = "sub/scalar.toml"', 'scenario = "nope"', "loop[3].scenario = 'nope': nope: cannot read the scenario"),
    ('scenario = "sub/scalar.toml"', 'scenario = "complex"',
     "loop[3].scenario = 'complex': dt = 0.001 s, not this scenario's dt = 0.005 s"),
    ("seed = 7\n", "seed = 7\nplant = { Q = 1 }\n", "loop[1]: plant.Q: unknown key"),
])
def test_a_bad_loop_table_is_one_line_naming_it(tmp_path: Path, old: str, new: str, message: str) -> None:
    assert old in MIXED
    done = ncs("sim", _mixed(tmp_path, MIXED.replace(old, new, 1)), check=False)
    assert done.returncode == 2 and message in done.stderr and "Traceback" not in done.stderr, done.stderr


def test_no_timing_packets_stay_within_the_longest_the_bound_counts() -> None:
    """A no-timing packet grows with the time since the one before; the design's bound counts the
    longest a run of its duration can send (ncs.scheme.cells.Cells.longest), so no packet of the run
    is longer and the bound each delivery is held to is the design's."""
    s = _run(EIGHT, 'scheme.kind="no-timing"').summary
    assert s.network is not None and s.network.unbounded == 0 and s.network.delays_past_gamma == 0
    assert s.network.delay_bound == s.network.design_bound


def test_sweep_and_compare_take_loops_and_capacity_as_axes(tmp_path: Path) -> None:
    """network.loops=1:8:4 is 1, 3, 6 and 8 loops (a whole-number key's axis is rounded); every run's
    row carries its network's longest delay and derived bound, and a comparison's runs do too."""
    out = tmp_path / "sweep"
    ncs("sweep", EIGHT, "--set", "network.loops=1:8:4", "--set", "network.capacity=20000:250000:2",
        "--set", "duration=0.5", "--no-record", "--out", str(out))
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    assert [(r["network.loops"], r["network.capacity"]) for r in rows] == [
        (n, c) for n in (1.0, 3.0, 6.0, 8.0) for c in (20000.0, 250000.0)]
    for r in rows:
        assert r["loops"] == r["network.loops"] and r["error"] == "" and r["ok"]
        assert 0 <= r["delay_max"] <= r["delay_bound"] == pytest.approx(r["loops"] * 288 / r["network.capacity"])
    compared = tmp_path / "compare"
    ncs("compare", EIGHT, "--set", "network.loops=2:8:2", "--set", "duration=0.5", "--schemes", "timing,no-timing",
        "--disturbance", "scenario", "--out", str(compared))
    runs = json.loads((compared / "compare.json").read_text())["runs"]
    assert sorted((r["scheme.kind"], r["loops"]) for r in runs) == [("no-timing", 2), ("no-timing", 8),
                                                                    ("timing", 2), ("timing", 8)]
    assert all(0 <= r["delay_max"] <= r["delay_bound"] for r in runs)
    refused = ncs("sweep", EIGHT, "--set", "network.loops=1:2:2", "--out", str(tmp_path / "rec"), check=False)
    assert refused.returncode == 2 and "record: a sweep does not record a run of many loops" in refused.stderr


@pytest.mark.parametrize("loops", [2, 5, 8])
@pytest.mark.parametrize("order", ["by loop", "reversed"])
def test_can_bound_never_below_a_measured_delay_of_a_run(loops: int, order: str) -> None:
    """Pendulums on a 125 kbit/s CAN bus, identifiers by loop or reversed: every delivery of every
    loop within the worst-case response time derived for its identifier (a finite bound, checked)."""
    ids = list(range(loops)) if order == "by loop" else list(range(loops))[::-1]
    s = _run("pendulum", 'network.kind="can"', "network.capacity=125000", f"network.loops={loops}",
             f"network.priorities={ids}", "duration=2").summary
    assert s.network is not None and s.network.unbounded == 0 and s.network.delays_past_gamma == 0
    for r, p in zip(s.loops, s.network.per_loop):
        check = next(c for c in r.checks if c.scope == "network")
        assert check.held and not check.skipped and check.of == r.delivered > 0
        assert p.delay_max <= p.delay_bound == p.design_bound < float("inf")
