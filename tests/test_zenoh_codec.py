"""The frame codec: exact round trips of windows and bundles, and nothing but MalformedMessage on bad input."""

from __future__ import annotations

import math
import struct
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ncs.plants.model import design_for
from ncs.roles.dataflow import ORDER
from ncs.roles.frames import ChannelFrame, ControllerFrame, Delivery, HoldFrame, Packet, PlantFrame, SensorFrame
from ncs.runtime.local import simulate
from ncs.transport import codec

from support import load

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
bits = st.text(alphabet="01", max_size=62)
slots = st.integers(0, 65535)
ticks = st.integers(-1, 2**31 - 1)
tags = st.integers(0, 2**32 - 1)
KINDS = tuple(codec.KIND_OF_ROLE.values())


def _vector(n: int) -> st.SearchStrategy[tuple[float, ...]]:
    return st.lists(floats, min_size=n, max_size=n).map(tuple)


def _few(strategy: st.SearchStrategy[Any]) -> st.SearchStrategy[tuple[Any, ...]]:
    """Mostly empty, as a frame's variable parts are."""
    return st.one_of(st.just(()), st.lists(strategy, min_size=1, max_size=3).map(tuple))


def _frames_of(kind: int, dims: tuple[int, int]) -> st.SearchStrategy[object]:
    """Frames of one role: its vectors keep their lengths, `dims`, from frame to frame."""
    a, b = dims
    if kind == codec.PLANT:
        return st.builds(PlantFrame, _vector(a), _vector(b))
    if kind == codec.SENSOR:
        return st.builds(SensorFrame, _few(st.builds(Packet, slots, bits, floats)), _vector(a),
                         _few(st.tuples(slots, floats)))
    if kind == codec.CHANNEL:
        return st.builds(ChannelFrame, _few(st.builds(Delivery, slots, bits)))
    if kind == codec.HOLD:
        return st.builds(HoldFrame, _few(st.tuples(slots, ticks, ticks)))
    return st.builds(ControllerFrame, _vector(a), _few(slots), _vector(b))


@st.composite
def batches(draw: st.DrawFn) -> tuple[int, list[codec.Entry]]:
    """(frame kind, [(tick, frame, wall time)]) of one role, empty now and then."""
    kind = draw(st.sampled_from(KINDS))
    frames = _frames_of(kind, (draw(st.integers(0, 5)), draw(st.integers(0, 5))))
    return kind, draw(st.lists(st.tuples(ticks, frames, floats), max_size=12))


promises = st.tuples(ticks, st.lists(st.integers(-1, 2**31 - 1), max_size=4).map(tuple))


def _bitwise(value: object) -> object:
    """Floats by their bits, so NaN == NaN and -0.0 != 0.0; frame types kept."""
    if isinstance(value, float):
        return struct.pack("<d", value)
    if isinstance(value, tuple):
        return (type(value), *(_bitwise(v) for v in value))
    if isinstance(value, list):
        return [_bitwise(v) for v in value]
    return value


def _encode(kind: int, entries: list[codec.Entry], tag: int, window: codec.Window | None) -> bytes:
    if window is None:
        return codec.encode_bundle(tag, kind, entries)
    return codec.encode_window(tag, kind, entries, *window)


def _kind(payload: bytes) -> int:
    return payload[codec.HEADER_SIZE]


@given(batches(), tags, st.none() | promises)
def test_round_trip_is_exact(batch: tuple[int, list[codec.Entry]], tag: int, window: codec.Window | None) -> None:
    kind, entries = batch
    payload = _encode(kind, entries, tag, window)
    got_tag, got, got_window = codec.decode_frames(payload, kind)
    assert (got_tag, got_window) == (tag, window)
    assert _bitwise(got) == _bitwise(entries)


def _reencoded(payload: bytes) -> bytes | None:
    """The payload encoded again from what it decodes to; None if it does not decode."""
    try:
        tag, entries, window = codec.decode_frames(payload)
    except codec.MalformedMessage:
        return None
    return _encode(_kind(payload), entries, tag, window)


@given(st.binary(max_size=300))
def test_random_bytes_are_malformed_or_a_batch_encoded_canonically(payload: bytes) -> None:
    again = _reencoded(payload)
    assert again is None or again == payload


@given(batches(), st.none() | promises, st.data())
def test_a_batch_with_any_byte_changed_is_malformed_or_canonical(batch: tuple[int, list[codec.Entry]],
                                                                 window: codec.Window | None,
                                                                 data: st.DataObject) -> None:
    """The fuzzing that reaches past the header: every count and length of a real batch, changed."""
    payload = bytearray(_encode(*batch, 7, window))
    for _ in range(data.draw(st.integers(1, 3))):
        payload[data.draw(st.integers(0, len(payload) - 1))] = data.draw(st.integers(0, 255))
    again = _reencoded(bytes(payload))
    assert again is None or again == payload


@given(batches(), st.none() | promises, st.data())
def test_truncated_or_padded_batches_are_malformed(batch: tuple[int, list[codec.Entry]],
                                                   window: codec.Window | None, data: st.DataObject) -> None:
    payload = _encode(*batch, 7, window)
    cut = data.draw(st.integers(0, len(payload) - 1))
    with pytest.raises(codec.MalformedMessage):
        codec.decode_frames(payload[:cut])
    with pytest.raises(codec.MalformedMessage):
        codec.decode_frames(payload + data.draw(st.binary(min_size=1, max_size=8)))


def _controller_batch(n: int = 2) -> bytes:
    return codec.encode_bundle(1, codec.CONTROLLER, [(k, ControllerFrame((1.0,), (k,) if k else (), (2.0, 3.0)), 0.5)
                                                     for k in range(n)])


def _with(payload: bytes, at: int, fmt: str, *values: int) -> bytes:
    return payload[:at] + struct.pack(fmt, *values) + payload[at + struct.calcsize(fmt):]


def test_counts_beyond_the_payload_are_malformed_before_anything_is_built() -> None:
    payload = _controller_batch()
    for count in (2**31 - 1, 3, -1):  # frames
        with pytest.raises(codec.MalformedMessage):
            codec.decode_frames(_with(payload, 6, "<i", count))
    for dims in ((65535, 65535), (1, 3)):  # vector lengths
        with pytest.raises(codec.MalformedMessage):
            codec.decode_frames(_with(payload, 11, "<HH", *dims))
    window = codec.encode_window(1, codec.CHANNEL, [], 5, (6, 7))
    with pytest.raises(codec.MalformedMessage):
        codec.decode_frames(_with(window, 19, "<H", 65535))  # promises


def test_the_sparse_section_is_checked_entry_by_entry() -> None:
    payload = _controller_batch()
    sparse = len(payload) - 4 - 2 - 2  # m, then frame 1's index, its count and slot
    assert struct.unpack_from("<IIHH", payload, sparse - 4) == (1, 1, 1, 1)
    for m in (2**32 - 1, 3, 0):
        with pytest.raises(codec.MalformedMessage):
            codec.decode_frames(_with(payload, sparse - 4, "<I", m))
    for index in (2, 2**32 - 1):
        with pytest.raises(codec.MalformedMessage, match="variable part of frame"):
            codec.decode_frames(_with(payload, sparse, "<I", index))
    for slots_ in (0, 65535):
        with pytest.raises(codec.MalformedMessage):
            codec.decode_frames(_with(payload, sparse + 4, "<H", slots_))
    plant = codec.encode_bundle(1, codec.PLANT, [(0, PlantFrame((1.0,), ()), 0.0)])
    with pytest.raises(codec.MalformedMessage, match="variable parts"):
        codec.decode_frames(plant[:-4] + struct.pack("<IIH", 1, 0, 0))  # a plant frame has none


def test_bits_other_than_0_and_1_are_malformed() -> None:
    payload = codec.encode_bundle(1, codec.CHANNEL, [(0, ChannelFrame((Delivery(0, "0101"),)), 0.0)])
    with pytest.raises(codec.MalformedMessage, match="0 and 1"):
        codec.decode_frames(payload.replace(b"0101", b"01x1"))
    with pytest.raises(codec.MalformedMessage, match="0 and 1"):
        codec.decode_frames(payload.replace(b"0101", b"01\xff1"))


def test_a_batch_of_another_kind_is_malformed_where_a_kind_is_expected() -> None:
    payload = _controller_batch()
    with pytest.raises(codec.MalformedMessage, match="kind"):
        codec.decode_frames(payload, codec.SENSOR)
    with pytest.raises(codec.MalformedMessage, match="kind"):
        codec.decode_frames(_with(payload, 10, "<B", 5))  # no role's
    with pytest.raises(codec.MalformedMessage, match="not a bundle"):
        codec.decode_bundle(codec.encode_window(1, codec.CONTROLLER, [], 0, ()))
    with pytest.raises(codec.MalformedMessage, match="not a bundle or a window"):
        codec.decode_frames(codec.encode_stop(1) + bytes(10))


def test_bundles_carry_frames_and_wall_times() -> None:
    frames = [PlantFrame((1.0, math.pi), (0.0, -0.0)), PlantFrame((2.0, 3.0), (1e-300, 5.0))]
    tag = codec.run_tag("run-a")
    batch = codec.encode_bundle(tag, codec.PLANT, [(k, f, 10.0 + k) for k, f in enumerate(frames)])
    got_tag, entries = codec.decode_bundle(batch)
    assert got_tag == tag
    assert entries == [(0, frames[0], 10.0), (1, frames[1], 11.0)]
    assert all(type(f) is PlantFrame for _, f, _ in entries)
    with pytest.raises(codec.MalformedMessage):
        codec.decode_bundle(batch[:-3])
    with pytest.raises(codec.MalformedMessage, match="kind"):
        codec.decode_bundle(batch, codec.SENSOR)


def test_every_variable_part_and_empty_windows_round_trip() -> None:
    sensor = [(4, SensorFrame((), (0.5, -1.0), ()), 1.0),
              (5, SensorFrame((Packet(1, "0110", 0.025), Packet(0, "", -0.0)), (0.25, 2.0), ()), 2.0),
              (6, SensorFrame((), (0.125, 3.0), ((1, 0.75), (0, math.inf))), 3.0),
              (7, SensorFrame((Packet(0, "1", 0.035),), (0.0, 4.0), ((1, -0.5),)), 4.0)]
    channel = [(8, ChannelFrame(()), 1.0), (9, ChannelFrame((Delivery(1, "0110"), Delivery(0, "1"))), 2.0)]
    controller = [(3, ControllerFrame((-1.5,), (), (1.0, 2.0)), 1.0), (4, ControllerFrame((2.5,), (1, 0), (3.0, 4.0)), 2.0)]
    for kind, entries in ((codec.SENSOR, sensor), (codec.CHANNEL, channel), (codec.CONTROLLER, controller)):
        for window in (None, (12, (13, -1))):
            payload = _encode(kind, entries, 9, window)
            assert codec.decode_frames(payload, kind) == (9, entries, window)
    for kind in KINDS:
        assert codec.decode_frames(codec.encode_window(9, kind, [], 41, (-1, 50)), kind) == (9, [], (41, (-1, 50)))


def test_vectors_of_different_lengths_in_one_batch_are_refused_at_encoding() -> None:
    with pytest.raises(ValueError, match="lengths"):
        codec.encode_bundle(1, codec.PLANT, [(0, PlantFrame((1.0,), ()), 0.0), (1, PlantFrame((1.0, 2.0), ()), 0.0)])


@pytest.mark.parametrize("name", ["complex.toml", "two-modes.toml", "pendulum.toml"])
def test_the_frames_of_a_run_round_trip_in_windows_and_log_batches(name: str) -> None:
    """Real frames, complex modes (|z| reported, packets of several modes) included, cut as a run cuts them."""
    by_role: dict[str, list[codec.Entry]] = {r: [] for r in ORDER}

    def keep(tick: int, frames: dict[str, object]) -> None:
        for role, frame in frames.items():
            by_role[role].append((tick, frame, 0.001 * tick))

    simulate(design_for(load(name, "duration=3")), [keep])
    assert any(f.packets for _, f, _ in by_role["sensor"])  # type: ignore[attr-defined]
    for role, entries in by_role.items():
        kind = codec.KIND_OF_ROLE[role]
        for size, window in ((64, None), (13, (0, (1, -1)))):
            for start in range(0, len(entries), size):
                batch = entries[start:start + size]
                assert _bitwise(codec.decode_frames(_encode(kind, batch, 3, window), kind)[1]) == _bitwise(batch)


def test_run_tags_differ_between_runs() -> None:
    assert codec.run_tag("a") != codec.run_tag("b")
    kind, tag, tick = codec.header(codec.encode_stop(codec.run_tag("a")))
    assert (kind, tag, tick) == (codec.STOP, codec.run_tag("a"), -1)
