"""Frames to bytes and back: exact (floats as IEEE binary64), compact, and strict on the way in.

A message is a header (magic, kind, run tag, tick) and a body. The run tag is a 32-bit hash of
the run id, so a message from another run that reaches this run's keys is told apart from a
malformed one. Decoding never trusts the input: anything that does not parse completely raises
`MalformedMessage`, which the transport counts and drops.

Hand-written per frame type with cached `struct.Struct`s: this runs for every message of a
distributed run, and a generic encoder (pickle, JSON) costs several times more per frame.
"""

from __future__ import annotations

import hashlib
import struct
from collections.abc import Callable

from ncs.roles.frames import ChannelFrame, ControllerFrame, Delivery, Packet, PlantFrame, SensorFrame

MAGIC = 0x4E  # "N"

# message kinds: one per role frame, then control
PLANT, SENSOR, CHANNEL, CONTROLLER, STOP, BUNDLE, WINDOW = 1, 2, 3, 4, 8, 9, 10
KIND_OF_ROLE = {"plant": PLANT, "sensor": SENSOR, "channel": CHANNEL, "controller": CONTROLLER}

_HEADER = struct.Struct("<BBIi")  # magic, kind, run tag, tick
HEADER_SIZE = _HEADER.size
_U16 = struct.Struct("<H")
_F64 = struct.Struct("<d")
_SLOT_F64 = struct.Struct("<Hd")
_ENTRY = struct.Struct("<Hd")  # frame length, wall time at publication
_PROMISE = struct.Struct("<iH")  # a window's "through" tick, how many per-mode promises follow
_I32 = struct.Struct("<i")


class MalformedMessage(ValueError):
    """A payload that does not decode to a frame of this protocol."""


def run_tag(run_id: str) -> int:
    return int.from_bytes(hashlib.sha256(run_id.encode()).digest()[:4], "little")


_vector_structs: dict[int, struct.Struct] = {}


def _vec_struct(n: int) -> struct.Struct:
    s = _vector_structs.get(n)
    if s is None:
        s = _vector_structs[n] = struct.Struct(f"<{n}d")
    return s


def _put_vector(out: list[bytes], v: tuple[float, ...]) -> None:
    out.append(_U16.pack(len(v)))
    out.append(_vec_struct(len(v)).pack(*v))


def _put_bits(out: list[bytes], slot: int, bits: str) -> None:
    out.append(_U16.pack(slot))
    out.append(_U16.pack(len(bits)))
    out.append(bits.encode("ascii"))


class _Reader:
    """Bounds-checked reads from payload[pos:end]; every failure is a MalformedMessage.

    Bounded by an end index rather than a sliced copy: a bundle's frames are read in place."""

    __slots__ = ("buf", "pos", "stop")

    def __init__(self, buf: bytes, pos: int, stop: int) -> None:
        self.buf = buf
        self.pos = pos
        self.stop = stop

    def take(self, s: struct.Struct) -> tuple:
        pos = self.pos
        after = pos + s.size
        if after > self.stop:
            raise MalformedMessage(f"frame ends at byte {self.stop}, inside a field at byte {pos}")
        self.pos = after
        return s.unpack_from(self.buf, pos)

    def u16(self) -> int:
        return self.take(_U16)[0]

    def vector(self) -> tuple[float, ...]:
        return self.take(_vec_struct(self.take(_U16)[0]))

    def bits(self) -> str:
        n = self.u16()
        pos = self.pos
        if pos + n > self.stop:
            raise MalformedMessage("payload ends inside a packet's bits")
        raw = self.buf[pos:pos + n]
        self.pos = pos + n
        if raw.strip(b"01"):
            raise MalformedMessage("a packet's bits hold characters other than 0 and 1")
        return raw.decode("ascii")

    def end(self) -> None:
        if self.pos != self.stop:
            raise MalformedMessage(f"{self.stop - self.pos} bytes left over after the frame")


def _plant(f: PlantFrame, out: list[bytes]) -> None:
    _put_vector(out, f.x)
    _put_vector(out, f.w)


def _sensor(f: SensorFrame, out: list[bytes]) -> None:
    out.append(_U16.pack(len(f.packets)))
    for p in f.packets:
        _put_bits(out, p.slot, p.bits)
        out.append(_F64.pack(p.t_s))
    _put_vector(out, f.z)
    out.append(_U16.pack(len(f.z_post)))
    out.extend(_SLOT_F64.pack(s, z) for s, z in f.z_post)


def _channel(f: ChannelFrame, out: list[bytes]) -> None:
    out.append(_U16.pack(len(f.deliveries)))
    for d in f.deliveries:
        _put_bits(out, d.slot, d.bits)


def _controller(f: ControllerFrame, out: list[bytes]) -> None:
    _put_vector(out, f.u)
    out.append(_U16.pack(len(f.received)))
    out.extend(_U16.pack(s) for s in f.received)
    _put_vector(out, f.xhat)


def _read_plant(r: _Reader) -> PlantFrame:
    return PlantFrame(r.vector(), r.vector())


def _read_sensor(r: _Reader) -> SensorFrame:
    packets = []
    for _ in range(r.u16()):
        slot = r.u16()
        bits = r.bits()
        packets.append(Packet(slot, bits, r.take(_F64)[0]))
    z = r.vector()
    z_post = tuple(r.take(_SLOT_F64) for _ in range(r.u16()))
    return SensorFrame(tuple(packets), z, z_post)


def _read_channel(r: _Reader) -> ChannelFrame:
    return ChannelFrame(tuple(Delivery(r.u16(), r.bits()) for _ in range(r.u16())))


def _read_controller(r: _Reader) -> ControllerFrame:
    u = r.vector()
    received = tuple(r.u16() for _ in range(r.u16()))
    return ControllerFrame(u, received, r.vector())


_WRITERS: dict[type, tuple[int, Callable[[object, list[bytes]], None]]] = {
    PlantFrame: (PLANT, _plant),  # type: ignore[dict-item]
    SensorFrame: (SENSOR, _sensor),  # type: ignore[dict-item]
    ChannelFrame: (CHANNEL, _channel),  # type: ignore[dict-item]
    ControllerFrame: (CONTROLLER, _controller),  # type: ignore[dict-item]
}
_READERS: dict[int, Callable[[_Reader], object]] = {
    PLANT: _read_plant, SENSOR: _read_sensor, CHANNEL: _read_channel, CONTROLLER: _read_controller,
}


def encode(frame: object, tag: int, tick: int) -> bytes:
    """One role frame of tick `tick` as a message of the run with tag `tag`."""
    kind, write = _WRITERS[type(frame)]
    out = [_HEADER.pack(MAGIC, kind, tag, tick)]
    write(frame, out)
    return b"".join(out)


def encode_stop(tag: int, tick: int = -1) -> bytes:
    """The control message that wakes every reader of a key and tells it to stop."""
    return _HEADER.pack(MAGIC, STOP, tag, tick)


def header(payload: bytes) -> tuple[int, int, int]:
    """(kind, run tag, tick) of a message; MalformedMessage if it has no valid header."""
    if len(payload) < HEADER_SIZE:
        raise MalformedMessage(f"{len(payload)} bytes, shorter than a header ({HEADER_SIZE})")
    magic, kind, tag, tick = _HEADER.unpack_from(payload)
    if magic != MAGIC:
        raise MalformedMessage(f"first byte {magic:#04x} is not the protocol's {MAGIC:#04x}")
    return kind, tag, tick


def decode_body(kind: int, payload: bytes, offset: int = HEADER_SIZE, end: int | None = None) -> object:
    """The frame in payload[offset:end], whose header said `kind`."""
    read = _READERS.get(kind)
    if read is None:
        raise MalformedMessage(f"kind {kind} is not a role frame")
    r = _Reader(payload, offset, len(payload) if end is None else end)
    try:
        frame = read(r)
    except (struct.error, UnicodeDecodeError) as exc:
        raise MalformedMessage(str(exc)) from None
    r.end()
    return frame


def decode(payload: bytes) -> tuple[int, int, object]:
    """(run tag, tick, frame) of a role-frame message."""
    kind, tag, tick = header(payload)
    return tag, tick, decode_body(kind, payload)


def encode_bundle(tag: int, entries: list[tuple[bytes, float]]) -> bytes:
    """Consecutive frames of one role, each (encoded frame message, wall time at publication).

    What a role publishes: its frames of one or two ticks (see ncs.node, batching) to the roles
    downstream, and batches of many ticks to the recorder; the frames are encoded once for both."""
    out = [_HEADER.pack(MAGIC, BUNDLE, tag, len(entries))]
    for message, wall in entries:
        out.append(_ENTRY.pack(len(message), wall))
        out.append(message)
    return b"".join(out)


def encode_window(tag: int, entries: list[tuple[bytes, float]], through: int, promise: tuple[int, ...]) -> bytes:
    """A producer's frames since its last window, and what it promises about the others: every
    frame of tick <= `through` it did not send is empty, and `promise` (the sensor's, per channel
    mode; see ncs.roles.promises) reaches further. docs/distributed.md, "Windows"."""
    out = [_HEADER.pack(MAGIC, WINDOW, tag, len(entries)), _PROMISE.pack(through, len(promise))]
    out.extend(_I32.pack(p) for p in promise)
    for message, wall in entries:
        out.append(_ENTRY.pack(len(message), wall))
        out.append(message)
    return b"".join(out)


Window = tuple[int, tuple[int, ...]]  # (through, per-mode promise)


def decode_frames(payload: bytes, kind: int | None = None) -> tuple[int, list[tuple[int, object, float]], Window | None]:
    """(run tag, [(tick, frame, wall time)], its window's promise or None) of a bundle or a window;
    with `kind`, every frame must be of it."""
    container, tag, count = header(payload)
    r = _Reader(payload, HEADER_SIZE, len(payload))
    window: Window | None = None
    if container == WINDOW:
        through, n = r.take(_PROMISE)
        window = (through, tuple(r.take(_I32)[0] for _ in range(n)))
    elif container != BUNDLE:
        raise MalformedMessage(f"kind {container} is not a bundle or a window of frames")
    entries = []
    for _ in range(count):
        size, wall = r.take(_ENTRY)
        start, r.pos = r.pos, r.pos + size
        if r.pos > len(payload):
            raise MalformedMessage("payload ends inside a bundled frame")
        if size < HEADER_SIZE:
            raise MalformedMessage(f"a bundled frame of {size} bytes, shorter than a header ({HEADER_SIZE})")
        magic, kind_i, tag_i, tick = _HEADER.unpack_from(payload, start)  # in place: no copy per frame
        if magic != MAGIC:
            raise MalformedMessage(f"a bundled frame starts with {magic:#04x}, not the protocol's {MAGIC:#04x}")
        if tag_i != tag:
            raise MalformedMessage("a bundled frame carries another run's tag")
        if kind is not None and kind_i != kind:
            raise MalformedMessage(f"a frame of kind {kind_i} in a bundle of kind {kind}")
        entries.append((tick, decode_body(kind_i, payload, start + HEADER_SIZE, r.pos), wall))
    r.end()
    return tag, entries, window


def decode_bundle(payload: bytes, kind: int | None = None) -> tuple[int, list[tuple[int, object, float]]]:
    """(run tag, [(tick, frame, wall time)]) of a bundle; with `kind`, every frame must be of it."""
    if header(payload)[0] != BUNDLE:
        raise MalformedMessage(f"kind {header(payload)[0]} is not a bundle of frames")
    tag, entries, _ = decode_frames(payload, kind)
    return tag, entries
