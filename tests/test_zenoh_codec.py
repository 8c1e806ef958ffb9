"""The frame codec: exact round trips, and nothing but MalformedMessage on bad input."""

from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ncs.roles.frames import ChannelFrame, ControllerFrame, Delivery, Packet, PlantFrame, SensorFrame
from ncs.transport import codec

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
vectors = st.lists(floats, max_size=8).map(tuple)
bits = st.text(alphabet="01", min_size=1, max_size=62)
slots = st.integers(0, 65535)

frames = st.one_of(
    st.builds(PlantFrame, vectors, vectors),
    st.builds(SensorFrame, st.lists(st.builds(Packet, slots, bits, floats), max_size=3).map(tuple), vectors,
              st.lists(st.tuples(slots, floats), max_size=3).map(tuple)),
    st.builds(ChannelFrame, st.lists(st.builds(Delivery, slots, bits), max_size=3).map(tuple)),
    st.builds(ControllerFrame, vectors, st.lists(slots, max_size=3).map(tuple), vectors),
)


def _bitwise(value: object) -> object:
    """Floats by their bits, so NaN == NaN and -0.0 != 0.0."""
    if isinstance(value, float):
        return struct.pack("<d", value)
    if isinstance(value, tuple):
        return tuple(_bitwise(v) for v in value)
    return value


@given(frames, st.integers(0, 2**32 - 1), st.integers(-1, 2**31 - 1))
def test_round_trip_is_exact(frame: object, tag: int, tick: int) -> None:
    got_tag, got_tick, got = codec.decode(codec.encode(frame, tag, tick))
    assert (got_tag, got_tick, type(got)) == (tag, tick, type(frame))
    assert _bitwise(got) == _bitwise(frame)


@given(st.binary(max_size=200))
def test_random_bytes_are_malformed_or_a_frame(payload: bytes) -> None:
    try:
        codec.decode(payload)
    except codec.MalformedMessage:
        pass


@given(frames, st.data())
def test_truncated_or_padded_frames_are_malformed(frame: object, data: st.DataObject) -> None:
    message = codec.encode(frame, 7, 3)
    cut = data.draw(st.integers(0, len(message) - 1))
    with pytest.raises(codec.MalformedMessage):
        codec.decode(message[:cut])
    with pytest.raises(codec.MalformedMessage):
        codec.decode(message + b"\0")


def test_bits_other_than_0_and_1_are_malformed() -> None:
    message = codec.encode(ChannelFrame((Delivery(0, "0101"),)), 1, 0)
    with pytest.raises(codec.MalformedMessage, match="0 and 1"):
        codec.decode(message.replace(b"0101", b"01x1"))


def test_bundles_carry_frames_and_wall_times() -> None:
    frames_ = [PlantFrame((1.0, math.pi), (0.0, -0.0)), PlantFrame((2.0, 3.0), (1e-300, 5.0))]
    tag = codec.run_tag("run-a")
    batch = codec.encode_bundle(tag, [(codec.encode(f, tag, k), 10.0 + k) for k, f in enumerate(frames_)])
    got_tag, entries = codec.decode_bundle(batch)
    assert got_tag == tag
    assert entries == [(0, frames_[0], 10.0), (1, frames_[1], 11.0)]
    with pytest.raises(codec.MalformedMessage):
        codec.decode_bundle(batch[:-3])
    with pytest.raises(codec.MalformedMessage, match="kind"):
        codec.decode_bundle(batch, codec.SENSOR)


def test_run_tags_differ_between_runs() -> None:
    assert codec.run_tag("a") != codec.run_tag("b")
    kind, tag, tick = codec.header(codec.encode_stop(codec.run_tag("a")))
    assert (kind, tag, tick) == (codec.STOP, codec.run_tag("a"), -1)
