"""Each role alone, fed hand-made frames, against the paper's rules: the sensor's trigger (eq. eq:ets)
and encoder, the channel's delay law and what it forwards, the controller's jump (eq. eq:jumpst,
ctrlapp1) and u = -K x^, the plant's step with u held.

The scalar scenario has one real channel mode with row(P^-1) = v = (1.0,) and x^(0) = 0: there
z = x - x^ is exact in floating point, so a hand-made x is a hand-made z."""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
import tomllib
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ncs import scenario
from ncs.network import delay as delay_laws
from ncs.plants.linear import LinearPlant
from ncs.roles.frames import ChannelFrame, ControllerFrame, Delivery, Packet, PlantFrame, SensorFrame
from ncs.roles.plant import PlantRole
from ncs.runtime.roster import make_role
from ncs.scheme import coding, design
from ncs.scheme.design import ChannelMode, Design

from support import SCENARIOS, load

SCALAR = design.build(load("scalar.toml"))
MODE = SCALAR.channel_modes[0]
DT = SCALAR.dt
J = MODE.J
PENDULUM = design.build(load("pendulum.toml"))

ANY_PACKET = Packet(0, "0", 0.0)  # what an open-loop delay law is given and ignores (the adversarial one reads it)


def test_the_scalar_mode_is_what_the_hand_made_frames_assume() -> None:
    assert len(SCALAR.channel_modes) == 1 and MODE.kind == "real"
    assert MODE.row == (1.0,) and MODE.vector == (1.0,)
    assert SCALAR.scenario.plant.xhat_initial == [0.0] and SCALAR.scenario.scheme.localize


def _plant(x: float) -> PlantFrame:
    return PlantFrame((x,), (0.0,))


def _acknowledging(*slots: int) -> ControllerFrame:
    """A controller frame as the sensor reads it: only `received` matters to it."""
    return ControllerFrame((0.0,), slots, (0.0,))


def _zbar(cm: ChannelMode, bits: str, t_c: float) -> float:
    """eq. ctrlapp1 written out: sign(z(t_s)) J e^{A (t_c - q(t_s))}, q decoded from the bits and t_c alone."""
    sign, q = coding.decode_real(bits, t_c, cm.b, cm.gamma)
    assert q is not None
    return sign * cm.J * math.exp(cm.A * (t_c - q))


# ---- sensor / encoder -----------------------------------------------------------------------------

@pytest.mark.parametrize("z, sends", [(math.nextafter(J, 0.0), False), (J, True),
                                      (-math.nextafter(J, 0.0), False), (-J, True)],
                         ids=["just below J", "J", "just above -J", "-J"])
def test_the_sensor_triggers_exactly_when_z_reaches_J(z: float, sends: bool) -> None:
    """eq. eq:ets: a packet once |z| >= J, of g bits; at tick 0 it encodes t_s = 0 and the sign of z."""
    frame = make_role("sensor", SCALAR).step(0, {"plant": _plant(z), "controller": None})
    assert isinstance(frame, SensorFrame)
    assert frame.z == (z,)
    if not sends:
        assert frame.packets == ()
        return
    (packet,) = frame.packets
    assert packet.slot == MODE.slot and packet.t_s == 0.0
    assert len(packet.bits) == MODE.g
    assert packet.bits == coding.encode_real(z, 0.0, MODE.g, MODE.b, MODE.gamma)
    assert packet.bits[0] == ("0" if z > 0 else "1")


def test_the_sensor_waits_while_its_packet_is_in_flight_and_jumps_x_hat_as_the_controller_does() -> None:
    sensor = make_role("sensor", SCALAR)
    assert sensor.step(0, {"plant": _plant(0.5 * J), "controller": None}).packets == ()
    (packet,) = sensor.step(1, {"plant": _plant(J), "controller": _acknowledging()}).packets
    # scheme.localize: the crossing is located inside the tick that found it, and that time encoded
    assert 0.0 < packet.t_s <= DT
    assert packet.bits == coding.encode_real(J, packet.t_s, MODE.g, MODE.b, MODE.gamma)
    # the controller will receive it at tick 3, jumping by zbar > J; until the sensor learns that
    # (the controller's frame of tick 3, read at tick 4) nothing is sent, however large |z|
    zbar = _zbar(MODE, packet.bits, 3 * DT)
    for tick, x in ((2, -2 * J), (3, zbar)):
        frame = sensor.step(tick, {"plant": _plant(x), "controller": _acknowledging()})
        assert frame.packets == () and frame.z == (x,) and abs(x) >= J
    frame = sensor.step(4, {"plant": _plant(3 * J), "controller": _acknowledging(MODE.slot)})
    # its own copy of x^ jumped by the same zbar (Assumption xhatassump): z(t_c+) = x(t_3) - zbar = 0
    ((slot, z_post),) = frame.z_post
    assert slot == MODE.slot and z_post == pytest.approx(0.0, abs=1e-12 * J)
    (Ad,), (Bd,), (K,) = SCALAR.model.Ad, SCALAR.model.Bd, SCALAR.K
    z = 3 * J - (Ad[0] - Bd[0] * K[0]) * zbar  # x^ moved on for a tick from zbar, with u = -K x^
    assert frame.z[0] == pytest.approx(z, rel=1e-12) and z >= 1.5 * J
    # nothing in flight any more: |z| >= J sends again, the crossing located in the tick before
    (again,) = frame.packets
    assert 3 * DT < again.t_s <= 4 * DT
    assert again.bits == coding.encode_real(J, again.t_s, MODE.g, MODE.b, MODE.gamma)


# ---- channel --------------------------------------------------------------------------------------

def _received(channel_design: Design, sent: dict[int, list[Packet]], ticks: int) -> dict[int, tuple[Delivery, ...]]:
    """Feeds the channel `sent` (tick -> packets) for `ticks` ticks: tick the controller receives at
    (the channel's frame of tick k is due at k + 1) -> what it receives."""
    channel = make_role("channel", channel_design)
    got = {}
    for tick in range(ticks):
        frame = channel.step(tick, {"sensor": SensorFrame(tuple(sent.get(tick, ())), (0.0,), ())})
        assert isinstance(frame, ChannelFrame)
        if frame.deliveries:
            got[tick + 1] = frame.deliveries
    return got


def test_the_channel_forwards_the_bits_alone_after_a_fixed_delay() -> None:
    fixed = design.build(load("scalar.toml", 'channel.delay="fixed"', f"channel.fixed={3 * DT}"))
    # the same bits sent with different t_s: what arrives cannot tell them apart
    sent = {0: [Packet(0, "01011", 0.0)], 1: [Packet(0, "01011", 0.004)], 2: [Packet(0, "10110", 0.01)]}
    assert _received(fixed, sent, 10) == {3: (Delivery(0, "01011"),), 4: (Delivery(0, "01011"),),
                                          5: (Delivery(0, "10110"),)}
    assert Delivery._fields == ("slot", "bits")


def test_the_channel_counts_the_payload_bits_it_carries_with_the_mode_header() -> None:
    two_modes = design.build(load("two-modes.toml"))  # two channel modes: each packet names its mode
    assert two_modes.header_bits == 1
    channel = make_role("channel", two_modes)
    for tick, (slot, bits) in enumerate([(0, "01011"), (1, "1"), (0, "110")]):
        channel.step(tick, {"sensor": SensorFrame((Packet(slot, bits, tick * DT),), (0.0, 0.0), ())})
    assert channel.bits == 9 + 3


def test_the_channel_delivers_every_packet_once_after_1_to_D_ticks_as_its_law_draws() -> None:
    D = SCALAR.scenario.max_delay_ticks
    count = 600
    sent = {k: [Packet(0, format(k, "010b"), k * DT)] for k in range(count)}  # one packet a tick, told apart by its bits
    got = _received(SCALAR, sent, count + D)
    arrival = {d.bits: tick for tick, deliveries in got.items() for d in deliveries}
    assert sum(len(v) for v in got.values()) == len(arrival) == count
    delays = [arrival[format(k, "010b")] - k for k in range(count)]
    law = delay_law(SCALAR, SCALAR.scenario.seed)
    assert delays == [law(0, ANY_PACKET) for _ in range(count)]  # the channel applies its law, in the order sent
    assert set(delays) == set(range(1, D + 1))  # every d in 1..D occurs (seed 1: a fixed stream)


def delay_law(d: Design, seed: int) -> Callable[[int, Packet], int]:
    """The delay law of `d`'s scenario drawing from `seed`'s stream (ncs.network.delay)."""
    return delay_laws.law(dataclasses.replace(d, scenario=d.scenario.model_copy(update={"seed": seed}))).delay


SCALAR_DATA = tomllib.loads((SCENARIOS / "scalar.toml").read_text())


def _channel_design(dt: float, gamma: float, localize: bool, **channel: object) -> Design:
    """The scalar plant on a channel of the given gamma and delay law, sampled every dt."""
    data = copy.deepcopy(SCALAR_DATA)
    data["dt"] = dt
    data["scheme"]["localize"] = localize
    data["channel"] = {"gamma": gamma, **channel}
    return design.build(scenario.from_dict(data, "scalar.toml"))


seeds = st.integers(min_value=0, max_value=2**64)
dts = st.floats(min_value=1e-3, max_value=2e-2)
ratios = st.floats(min_value=2.0, max_value=300.0)  # gamma / dt


@settings(deadline=None, max_examples=60)  # deadline=None: how long a design takes to build is no property
@given(seed=seeds, dt=dts, ratio=ratios, localize=st.booleans())
def test_uniform_delays_lie_in_1_to_D_and_follow_from_the_seed_alone(seed: int, dt: float, ratio: float,
                                                                     localize: bool) -> None:
    d = _channel_design(dt, ratio * dt, localize, delay="uniform")
    D, gamma = d.scenario.max_delay_ticks, d.scenario.channel.gamma
    # D: the longest whole-tick delay with t_c - t_s <= gamma for the encoded t_s, which can lie a
    # tick before the packet leaves with localize (up to the 1e-9 of a tick allowed for roundoff)
    assert D >= 1 and (D + localize) * dt <= gamma * (1 + 1e-8) < (D + localize + 1) * dt
    draw, again = delay_law(d, seed), delay_law(d, seed)
    stream = [draw(k, ANY_PACKET) for k in range(300)]
    assert all(1 <= x <= D for x in stream)
    assert [again(k, ANY_PACKET) for k in range(300)] == stream


@settings(deadline=None, max_examples=40)
@given(seed=seeds, dt=dts, ratio=ratios, localize=st.booleans(), data=st.data())
def test_max_delays_by_D_and_fixed_by_its_value(seed: int, dt: float, ratio: float, localize: bool,
                                               data: st.DataObject) -> None:
    most = _channel_design(dt, ratio * dt, localize, delay="max")
    D = most.scenario.max_delay_ticks
    law = delay_law(most, seed)
    assert {law(k, ANY_PACKET) for k in range(50)} == {D}
    k = data.draw(st.integers(min_value=1, max_value=D), label="fixed delay (ticks)")
    fixed = delay_law(_channel_design(dt, ratio * dt, localize, delay="fixed", fixed=k * dt), seed)
    assert {fixed(t, ANY_PACKET) for t in range(50)} == {k}


# ---- controller / decoder -------------------------------------------------------------------------

def _controller_frames(ctrl_design: Design, channel: dict[int, ChannelFrame], ticks: int) -> list[ControllerFrame]:
    """The controller's frames of ticks 0..ticks-1, given what it receives at each (nothing if absent)."""
    ctrl = make_role("controller", ctrl_design)
    frames = []
    for tick in range(ticks):
        frame = ctrl.step(tick, {"channel": None if tick == 0 else channel.get(tick, ChannelFrame(()))})
        assert isinstance(frame, ControllerFrame)
        frames.append(frame)
    return frames


def _close(a: object, b: object) -> None:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * float(np.max(np.abs(b))))


def test_between_receptions_x_hat_follows_the_model_and_u_is_minus_K_x_hat() -> None:
    K = np.array(PENDULUM.K)
    F = np.array(PENDULUM.model.Ad) - np.array(PENDULUM.model.Bd) @ K  # x^' = A x^ + B u, u = -K x^ held
    frames = _controller_frames(PENDULUM, {}, 40)
    assert frames[0].xhat == tuple(PENDULUM.scenario.plant.xhat_initial) and any(frames[0].xhat)
    for frame in frames:
        assert frame.received == ()
        _close(frame.u, -K @ frame.xhat)
    for now, later in itertools.pairwise(frames):
        _close(later.xhat, F @ now.xhat)


def test_at_a_reception_x_hat_jumps_by_zbar_along_the_mode_and_u_follows() -> None:
    cm, dt = PENDULUM.channel_modes[0], PENDULUM.dt
    sent, received = 4, 10  # t_c - t_s = 6 ticks <= gamma
    bits = coding.encode_real(-1.0, sent * dt, cm.g, cm.b, cm.gamma)
    jumped = _controller_frames(PENDULUM, {received: ChannelFrame((Delivery(cm.slot, bits),))}, received + 1)
    plain = _controller_frames(PENDULUM, {}, received + 1)
    assert jumped[:received] == plain[:received]
    at = jumped[received]
    assert at.received == (cm.slot,)  # the acknowledgement the sensor relies on
    # eq. eq:jumpst: x^(t_c+) = x^(t_c) + v zbar(t_c), zbar by eq. ctrlapp1 from the bits and t_c alone
    zbar = _zbar(cm, bits, received * dt)
    assert zbar < -cm.J
    np.testing.assert_allclose(np.subtract(at.xhat, plain[received].xhat), np.multiply(cm.vector, zbar),
                               rtol=1e-9, atol=1e-12 * abs(zbar))
    _close(at.u, -np.array(PENDULUM.K) @ at.xhat)


# ---- plant ----------------------------------------------------------------------------------------

def test_the_plant_steps_with_u_and_w_held_over_the_tick() -> None:
    """x' = A x + B u + w with u_{k-1} and w_{k-1} constant over [t_{k-1}, t_k):
    x(t_k) = e^{A dt} x(t_{k-1}) + (e^{A dt} - 1)/A (B u_{k-1} + w_{k-1})."""
    sc = SCALAR.scenario
    (A,), (B,) = sc.plant.A[0], sc.plant.B[0]
    e = math.exp(A * DT)
    w = {0: 0.3, 1: -0.2, 2: 0.1}
    plant = PlantRole(LinearPlant(SCALAR.model, sc.plant.x0), lambda tick, x, inputs: (w[tick],))
    x = plant.step(0, {"controller": None})
    assert x == PlantFrame(tuple(sc.plant.x0), (w[0],))
    for tick, u in ((1, -0.7), (2, 0.4)):
        before = x
        x = plant.step(tick, {"controller": ControllerFrame((u,), (), (0.0,))})
        assert x.w == (w[tick],)
        assert x.x[0] == pytest.approx(e * before.x[0] + (e - 1) / A * (B * u + before.w[0]), rel=1e-12)
