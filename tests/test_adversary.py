"""The closed-loop adversary and the adversarial channel: the paper's guarantees hold against them."""

from __future__ import annotations

import json
import math
from collections.abc import Callable

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ncs import scenario
from ncs.network import delay as delay_laws
from ncs.network.delay import worst_delay
from ncs.plants.model import design_for
from ncs.roles.frames import ControllerFrame, Packet, PlantFrame, SensorFrame
from ncs.runtime.local import simulate
from ncs.scheme import coding, design

from support import PENDULUM, leftovers, load, new_run_id, sim, started, up_args, wait_for

ADVERSARIAL = 'plant.disturbance.kind="adversarial"'


@pytest.mark.parametrize("gamma", [0.01, 0.05, 0.1, 0.2])
def test_scalar_holds_against_the_adversary_and_it_sends_at_least_what_the_worst_corner_does(gamma: float) -> None:
    common = ("duration=300", f"channel.gamma={gamma}")
    adversarial = sim("scalar.toml", *common, ADVERSARIAL)
    worst = sim("scalar.toml", *common, 'plant.disturbance.kind="worst"')
    (mode,) = adversarial["modes"]
    assert mode["receptions"] > 500
    assert mode["post_over"] == 0 and mode["max_post_ratio"] <= 1  # eq. eq:jump-upp-suffpart
    assert mode["max_abs_z"] <= mode["z_bound"]  # Lemma lem:uperboundz
    assert adversarial["ok"], [c for c in adversarial["checks"] if not c["ok"]]
    assert adversarial["R_s"] >= worst["R_s"]


def test_w_stays_in_the_box_times_the_crossing_and_pushes_the_error_the_decoder_leaves() -> None:
    """Every element of w within +-M; each crossing just after a timing cell's left edge (t_s - q =
    -delta, the largest timing error); through each flight w = M sign(z(t_c+)), the error the jump
    leaves, and for nearly every flight that is the continuous-time rule M sign(z(t_s)) sign(q - t_s).

    (Not for all: w is held over a tick, so the push of the tick the crossing falls in already acts
    from t_s to the send tick, and can decide the sign of the error.)"""
    d = design_for(load("scalar.toml", "duration=60", ADVERSARIAL))
    (cm,) = d.channel_modes
    M, dt = d.scenario.plant.disturbance.bound, d.dt
    delta = coding.timing_error_bound(cm.g, cm.b, cm.gamma)
    flights: list[tuple[float, list[float]]] = []  # (M sign(z(t_s)) sign(q - t_s), w over the flight)
    timing: list[float] = []  # (t_s - q)/delta of every packet
    after: list[float] = []  # z(t_c+) of each reception
    flying = False

    def observe(tick: int, frames: dict[str, object]) -> None:
        nonlocal flying
        plant, sensor, ctrl = frames["plant"], frames["sensor"], frames["controller"]
        assert isinstance(plant, PlantFrame) and isinstance(sensor, SensorFrame)
        assert isinstance(ctrl, ControllerFrame)
        assert all(abs(w) <= M for w in plant.w)
        after.extend(z for _, z in sensor.z_post)
        flying = flying and not ctrl.received  # the jump is at this tick: the channel is free again
        for p in sensor.packets:
            sign = -1.0 if p.bits[0] == "1" else 1.0
            late = cm.decoded_time(p.bits, tick * dt) - p.t_s
            timing.append(-late / delta)
            flights.append((M * sign * math.copysign(1.0, late), []))
            flying = True
        if flying:
            flights[-1][1].append(plant.w[0])

    simulate(d, [observe])
    done = list(zip(flights, after))
    assert len(done) > 100
    assert sum(v <= -0.99 for v in timing) >= 0.95 * len(timing)
    assert all(w == math.copysign(M, z_post) for (_, ws), z_post in done for w in ws)
    as_printed = sum(all(w == rule for w in ws) for (rule, ws), _ in done)
    assert as_printed >= 0.9 * len(done)


@settings(max_examples=60, deadline=None)
@given(steps=st.integers(2, 60), dt=st.sampled_from([0.001, 0.002, 0.005]), g=st.integers(2, 12),
       b=st.floats(1.0001, 3.0), tick=st.integers(1, 200_000), tau=st.floats(0.0, 1.0), on_edge=st.booleans())
def test_adversarial_channel_never_exceeds_gamma_and_the_decoder_stays_within_its_bound(
        steps: int, dt: float, g: int, b: float, tick: int, tau: float, on_edge: bool) -> None:
    """For a packet sent at tick k with t_s in [t_{k-1}, t_k] (the located crossing), the chosen d
    keeps t_c - t_s <= gamma and |t_s - q| <= b gamma / 2^(g-1) (ncs.scheme.coding.timing_error_bound);
    `on_edge` puts t_s on a timing cell's edge (an interval's, when the cell index is even enough)."""
    gamma = steps * dt
    sc = scenario.from_dict({
        "dt": dt, "plant": {"A": [[1.0]], "B": [[1.0]], "x0": [0.0], "disturbance": {"kind": "none"}},
        "controller": {"K": [[2.0]]}, "scheme": {"b": b, "packet": g, "rho0": 0.5},
        "channel": {"gamma": gamma, "delay": "adversarial"}})
    d = design.build(sc)
    (cm,) = d.channel_modes
    t_s = (tick - tau) * dt
    if on_edge:
        cell = b * gamma / 2 ** (g - 2)
        t_s = math.floor(t_s / cell) * cell
        tick = math.floor(t_s / dt) + 1
    packet = Packet(0, coding.encode_real(1.0, t_s, g, b, gamma), t_s)
    delay = delay_laws.law(d).delay(tick, packet)
    t_c = (tick + delay) * dt
    assert 1 <= delay <= sc.max_delay_ticks
    assert t_c - t_s <= gamma * (1 + 1e-12)
    # q is rounded like any float: a few ulps of allowance, as in test_coding, never a wrong cell
    assert abs(t_s - cm.decoded_time(packet.bits, t_c)) <= coding.timing_error_bound(g, b, gamma) * (1 + 1e-12) + 1e-12 * t_c


@pytest.mark.timeout(120)
def test_up_prints_the_digest_of_sim_under_the_adversaries() -> None:
    sets = [ADVERSARIAL, 'channel.delay="adversarial"', "duration=3"]
    sc, _ = scenario.load(PENDULUM, sets)
    expected = simulate(design_for(sc)).summary.to_dict()
    run_id = new_run_id("adversary")
    with started(up_args(run_id, "--json", *[a for s in sets for a in ("--set", s)])) as proc:
        out, err = proc.communicate(timeout=90)
        assert proc.returncode == 0, err
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)
    got = json.loads(out)
    assert got["packets"] == expected["packets"] > 10
    assert got["digest"] == expected["digest"]


def _decode_as_printed(bits: str, t_c: float, b: float, gamma: float) -> float:
    """Algorithm 2 as printed picks the interval by comparing i mod 2 with p[1], the sign bit."""
    width = b * gamma
    i, j = math.floor((t_c - gamma) / width), math.floor(t_c / width)
    start = i if i == j or i % 2 == int(bits[0]) else j
    cells = 1 << (len(bits) - 2)
    return (start + (int(bits[2:], 2) + 0.5) / cells) * width


def test_the_adversarial_channel_finds_the_delays_a_flawed_decoder_gets_wrong() -> None:
    """Against the printed Algorithm 2 the channel picks a delay whose window straddles an interval
    boundary on the wrong side of the parity, an error of about b gamma; ncs's decoder leaves none."""
    b, gamma, dt, g = 1.0001, 0.05, 0.005, 6
    most = round(gamma / dt) - 1

    def worst_error(decode: Callable[[str, float], float]) -> float:
        worst = 0.0
        for k in range(1, 400):
            t_s = (k - 0.5) * dt
            packet = Packet(0, coding.encode_real(-1.0, t_s, g, b, gamma), t_s)  # sign bit 1
            d = worst_delay(decode, packet, k, dt, most)
            worst = max(worst, abs(t_s - decode(packet.bits, (k + d) * dt)))
        return worst

    assert worst_error(lambda bits, t_c: _decode_as_printed(bits, t_c, b, gamma)) > b * gamma / 2
    assert worst_error(lambda bits, t_c: coding.decode_timing(bits[1:], t_c, b, gamma)) <= \
        coding.timing_error_bound(g, b, gamma) * (1 + 1e-12)
