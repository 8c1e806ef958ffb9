"""Frames to bytes and back: exact (floats as IEEE binary64), compact, and strict on the way in.

A message is a header (magic, kind, run tag, count) and a body. The run tag is a 32-bit hash of
the run id, so a message from another run that reaches this run's keys is told apart from a
malformed one. Decoding never trusts the input: anything that does not parse completely raises
`MalformedMessage`, which the transport counts and drops; every count and length is checked
against the bytes left before anything is built from it.

Frames travel in batches of one role's consecutive frames: a window (to the roles downstream,
with its promise) or a bundle (a log batch, to the recorder). A batch is columnar:

    header    magic, WINDOW or BUNDLE, run tag, n (frames); the frames' kind (u8), the lengths
              of their float vectors (two u16, 0 for a vector the frame type does not have)
    promise   a window's only: through (i32), p (u16), p per-mode promises (i32)
    block     the n ticks (i32), the n wall times (f64), then each frame's float vectors, one
              frame after the other (f64): one struct pack, one unpack, a slice per vector
    sparse    m (u32), then for each of the m frames with a variable part (packets, z_post,
              deliveries, received slots), in frame order: its index (u32) and that part

Most ticks have no variable part, so a batch costs a few calls and a few tenths of a µs per
frame, however many frames it holds (tools/bench_codec.py). The encoding is canonical (a payload
that decodes is the one encoding of its frames), which lets the tests check any payload that
decodes by encoding it again.
"""

from __future__ import annotations

import hashlib
import struct
from collections.abc import Callable, Sequence
from operator import attrgetter
from typing import Any, NamedTuple

from ncs.roles.frames import ChannelFrame, ControllerFrame, Delivery, HoldFrame, Packet, PlantFrame, SensorFrame

MAGIC = 0x4E  # "N"

# message kinds; and a batch's frame kinds, one per role
PLANT, SENSOR, CHANNEL, CONTROLLER, HOLD, STOP, BUNDLE, WINDOW = 1, 2, 3, 4, 5, 8, 9, 10
# HOLD: a shared network's holds to one loop's sensor (`ncs up` of many loops, ncs.roles.frames.HoldFrame)
KIND_OF_ROLE = {"plant": PLANT, "sensor": SENSOR, "channel": CHANNEL, "controller": CONTROLLER, "hold": HOLD}

_HEADER = struct.Struct("<BBIi")  # magic, kind, run tag, tick (a STOP) or frame count (a batch)
HEADER_SIZE = _HEADER.size
_BATCH = struct.Struct("<BBIiBHH")  # a batch's header, its frames' kind, the lengths of their float vectors
_PROMISE = struct.Struct("<iH")  # a window's "through" tick, how many per-mode promises follow
_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_PACKET = struct.Struct("<HdH")  # slot, t_s, length of the bits that follow
_DELIVERY = struct.Struct("<HH")  # slot, length of the bits that follow
_Z_POST = struct.Struct("<Hd")
_HOLD = struct.Struct("<Hii")  # slot, tick sent, tick acknowledged
_SENSOR_PART = struct.Struct("<HH")  # packets, z_post entries

Entry = tuple[int, object, float]  # (tick, frame, wall time at publication)
Window = tuple[int, tuple[int, ...]]  # (through, per-mode promise)


class MalformedMessage(ValueError):
    """A payload that does not decode to a message of this protocol."""


def run_tag(run_id: str) -> int:
    return int.from_bytes(hashlib.sha256(run_id.encode()).digest()[:4], "little")


class _Reader:
    """Bounds-checked reads from payload[pos:]; every failure is a MalformedMessage."""

    __slots__ = ("buf", "pos", "stop")

    def __init__(self, buf: bytes, pos: int) -> None:
        self.buf = buf
        self.pos = pos
        self.stop = len(buf)

    def _advance(self, size: int) -> int:
        pos = self.pos
        if size > self.stop - pos:
            raise MalformedMessage(f"payload ends at byte {self.stop}, inside a field of {size} bytes at byte {pos}")
        self.pos = pos + size
        return pos

    def take(self, s: struct.Struct) -> tuple[Any, ...]:
        return s.unpack_from(self.buf, self._advance(s.size))

    def u16s(self, n: int) -> tuple[int, ...]:
        return struct.unpack_from(f"<{n}H", self.buf, self._advance(2 * n))

    def bits(self, n: int) -> str:
        pos = self._advance(n)
        raw = self.buf[pos:pos + n]
        if raw.strip(b"01"):
            raise MalformedMessage("a packet's bits hold characters other than 0 and 1")
        return raw.decode("ascii")

    def end(self) -> None:
        if self.pos != self.stop:
            raise MalformedMessage(f"{self.stop - self.pos} bytes left over after the message")


# the variable parts of a frame, one writer and one reader per frame type that has them

def _put_sensor(f: SensorFrame, out: list[bytes]) -> None:
    out.append(_SENSOR_PART.pack(len(f.packets), len(f.z_post)))
    for p in f.packets:
        out.append(_PACKET.pack(p.slot, p.t_s, len(p.bits)))
        out.append(p.bits.encode("ascii"))
    out.extend(_Z_POST.pack(s, z) for s, z in f.z_post)


def _take_sensor(r: _Reader) -> tuple[tuple[Packet, ...], tuple[tuple[int, float], ...]]:
    n_packets, n_post = r.take(_SENSOR_PART)
    packets = []
    for _ in range(n_packets):
        slot, t_s, n = r.take(_PACKET)
        packets.append(Packet(slot, r.bits(n), t_s))
    return tuple(packets), tuple(r.take(_Z_POST) for _ in range(n_post))


def _put_channel(f: ChannelFrame, out: list[bytes]) -> None:
    out.append(_U16.pack(len(f.deliveries)))
    for d in f.deliveries:
        out.append(_DELIVERY.pack(d.slot, len(d.bits)))
        out.append(d.bits.encode("ascii"))


def _take_channel(r: _Reader) -> tuple[tuple[Delivery, ...]]:
    deliveries = []
    for _ in range(r.take(_U16)[0]):
        slot, n = r.take(_DELIVERY)
        deliveries.append(Delivery(slot, r.bits(n)))
    return (tuple(deliveries),)


def _put_hold(f: HoldFrame, out: list[bytes]) -> None:
    out.append(_U16.pack(len(f.holds)))
    out.extend(_HOLD.pack(*h) for h in f.holds)


def _take_hold(r: _Reader) -> tuple[tuple[tuple[int, int, int], ...]]:
    return (tuple(r.take(_HOLD) for _ in range(r.take(_U16)[0])),)


def _put_controller(f: ControllerFrame, out: list[bytes]) -> None:
    out.append(struct.pack(f"<{1 + len(f.received)}H", len(f.received), *f.received))


def _take_controller(r: _Reader) -> tuple[tuple[int, ...]]:
    return (r.u16s(r.take(_U16)[0]),)


# the fixed part of a frame, its float vectors as one row of the block (checked against the
# batch's lengths on the way out), and the frame from its row (variable parts empty) on the way in

Dims = tuple[int, int]  # the lengths of a frame type's (up to two) float vectors; 0 for one it has not
_new = tuple.__new__  # what a NamedTuple's constructor calls, without that constructor's Python frame


def _lengths_differ(dims: Dims, frame: object) -> ValueError:
    return ValueError(f"{frame} in a batch of vectors of lengths {dims}: a role's vectors keep their length")


def _plant_dims(f: PlantFrame) -> Dims:
    return len(f.x), len(f.w)


def _plant_row(f: PlantFrame, dims: Dims) -> tuple[float, ...]:
    x, w = f
    if len(x) != dims[0] or len(w) != dims[1]:
        raise _lengths_differ(dims, f)
    return x + w


def _plant_frame(v: tuple[Any, ...], o: int, dims: Dims) -> PlantFrame:
    a = o + dims[0]
    return _new(PlantFrame, (v[o:a], v[a:a + dims[1]]))


def _sensor_dims(f: SensorFrame) -> Dims:
    return len(f.z), 0


def _sensor_row(f: SensorFrame, dims: Dims) -> tuple[float, ...]:
    if len(f.z) != dims[0]:
        raise _lengths_differ(dims, f)
    return f.z


def _sensor_frame(v: tuple[Any, ...], o: int, dims: Dims) -> SensorFrame:
    return _new(SensorFrame, ((), v[o:o + dims[0]], ()))


def _channel_dims(f: ChannelFrame | HoldFrame) -> Dims:
    return 0, 0


def _channel_row(f: ChannelFrame | HoldFrame, dims: Dims) -> tuple[float, ...]:
    return ()


_NO_DELIVERIES = ChannelFrame(())


def _channel_frame(v: tuple[Any, ...], o: int, dims: Dims) -> ChannelFrame:
    return _NO_DELIVERIES


_NO_HOLDS = HoldFrame(())


def _hold_frame(v: tuple[Any, ...], o: int, dims: Dims) -> HoldFrame:
    return _NO_HOLDS


def _controller_dims(f: ControllerFrame) -> Dims:
    return len(f.u), len(f.xhat)


def _controller_row(f: ControllerFrame, dims: Dims) -> tuple[float, ...]:
    u, _, xhat = f
    if len(u) != dims[0] or len(xhat) != dims[1]:
        raise _lengths_differ(dims, f)
    return u + xhat


def _controller_frame(v: tuple[Any, ...], o: int, dims: Dims) -> ControllerFrame:
    a = o + dims[0]
    return _new(ControllerFrame, (v[o:a], (), v[a:a + dims[1]]))


class _Layout(NamedTuple):
    """How a frame type is laid out in a batch (the functions above and the variable parts')."""

    make: type  # the frame type
    vectors: int  # how many float vectors it has
    dims: Callable[[Any], Dims]
    row: Callable[[Any, Dims], tuple[float, ...]]
    frame: Callable[[tuple[Any, ...], int, Dims], Any]
    parts: tuple[int, ...]  # its fields that are tuples, mostly empty: the sparse section's
    has_part: Callable[[Any], Any] | None  # true for a frame with a non-empty part
    put: Callable[[Any, list[bytes]], None] | None  # a frame's parts to bytes
    take: Callable[[_Reader], tuple[Any, ...]] | None  # and back, a value for each of `parts`


_LAYOUTS: dict[int, _Layout] = {
    PLANT: _Layout(PlantFrame, 2, _plant_dims, _plant_row, _plant_frame, (), None, None, None),
    SENSOR: _Layout(SensorFrame, 1, _sensor_dims, _sensor_row, _sensor_frame, (0, 2),
                    lambda f: f.packets or f.z_post, _put_sensor, _take_sensor),
    CHANNEL: _Layout(ChannelFrame, 0, _channel_dims, _channel_row, _channel_frame, (0,),
                     attrgetter("deliveries"), _put_channel, _take_channel),
    HOLD: _Layout(HoldFrame, 0, _channel_dims, _channel_row, _hold_frame, (0,),
                  attrgetter("holds"), _put_hold, _take_hold),
    CONTROLLER: _Layout(ControllerFrame, 2, _controller_dims, _controller_row, _controller_frame, (1,),
                        attrgetter("received"), _put_controller, _take_controller),
}
_NO_PARTS = _U32.pack(0)


def _batch(container: int, tag: int, kind: int, entries: Sequence[Entry], window: bytes = b"") -> bytes:
    # a plain loop over the frames: in a run each batch is coded with the caches cold (another
    # process ran meanwhile), where fewer distinct calls count for more than C-level iteration
    n = len(entries)
    if not n:  # most of the sensor's and the channel's windows
        return b"".join((_BATCH.pack(MAGIC, container, tag, 0, kind, 0, 0), window, _NO_PARTS))
    layout = _LAYOUTS[kind]
    dims = layout.dims(entries[0][1])
    row, has_part = layout.row, layout.has_part
    ticks: list[int] = []
    walls: list[float] = []
    floats: list[float] = []
    marked: list[int] = []
    for i, (k, frame, wall) in enumerate(entries):
        ticks.append(k)
        walls.append(wall)
        floats += row(frame, dims)
        if has_part is not None and has_part(frame):
            marked.append(i)
    out = [_BATCH.pack(MAGIC, container, tag, n, kind, *dims), window,
           struct.pack(f"<{n}i{n + len(floats)}d", *ticks, *walls, *floats), _U32.pack(len(marked))]
    for i in marked:
        out.append(_U32.pack(i))
        layout.put(entries[i][1], out)  # type: ignore[misc]  # a layout with has_part has put
    return b"".join(out)


def encode_bundle(tag: int, kind: int, entries: Sequence[Entry]) -> bytes:
    """Consecutive frames of one role, of frame kind `kind`, each (tick, frame, wall time at publication).

    What a role publishes to the recorder: its log batches of many ticks."""
    return _batch(BUNDLE, tag, kind, entries)


def encode_window(tag: int, kind: int, entries: Sequence[Entry], through: int, promise: tuple[int, ...]) -> bytes:
    """A producer's frames since its last window, and what it promises about the others: every
    frame of tick <= `through` it did not send is empty, and `promise` (the sensor's, per channel
    mode; see ncs.roles.promises) reaches further. docs/distributed.md, "Windows"."""
    window = _PROMISE.pack(through, len(promise))
    if promise:  # the sensor's only
        window += struct.pack(f"<{len(promise)}i", *promise)
    return _batch(WINDOW, tag, kind, entries, window)


def encode_stop(tag: int, tick: int = -1) -> bytes:
    """The control message that wakes every reader of a key and tells it to stop."""
    return _HEADER.pack(MAGIC, STOP, tag, tick)


def header(payload: bytes) -> tuple[int, int, int]:
    """(kind, run tag, tick or count) of a message; MalformedMessage if it has no valid header."""
    if len(payload) < HEADER_SIZE:
        raise MalformedMessage(f"{len(payload)} bytes, shorter than a header ({HEADER_SIZE})")
    magic, kind, tag, tick = _HEADER.unpack_from(payload)
    if magic != MAGIC:
        raise MalformedMessage(f"first byte {magic:#04x} is not the protocol's {MAGIC:#04x}")
    return kind, tag, tick


def _short(what: str, size: int) -> MalformedMessage:
    return MalformedMessage(f"payload of {size} bytes ends inside {what}")


def decode_frames(payload: bytes, kind: int | None = None) -> tuple[int, list[Entry], Window | None]:
    """(run tag, [(tick, frame, wall time)], its window's promise or None) of a bundle or a window;
    with `kind`, its frames must be of it."""
    # the fixed parts are read in line, each checked against the size first: this runs for every
    # message of a run, and a call costs about what a read does
    size = len(payload)
    if size < _BATCH.size:
        header(payload)  # what is wrong with its header, if anything
        raise _short("a batch's header", size)
    magic, container, tag, n, frame_kind, d0, d1 = _BATCH.unpack_from(payload)
    if magic != MAGIC:
        raise MalformedMessage(f"first byte {magic:#04x} is not the protocol's {MAGIC:#04x}")
    if container != WINDOW and container != BUNDLE:
        raise MalformedMessage(f"kind {container} is not a bundle or a window of frames")
    layout = _LAYOUTS.get(frame_kind)
    if layout is None:
        raise MalformedMessage(f"frame kind {frame_kind} is not a role's")
    if kind is not None and frame_kind != kind:
        raise MalformedMessage(f"frames of kind {frame_kind} where kind {kind} was expected")
    dims = (d0, d1)
    if n < 0 or any(dims[layout.vectors if n else 0:]):  # the lengths of vectors that are not there are 0
        raise MalformedMessage(f"a batch of {n} frames of kind {frame_kind}, with vectors of lengths {dims}")
    pos = _BATCH.size
    window: Window | None = None
    if container == WINDOW:
        if size - pos < _PROMISE.size:
            raise _short("a window's promise", size)
        through, p = _PROMISE.unpack_from(payload, pos)
        pos += _PROMISE.size
        if size - pos < 4 * p:
            raise _short("a window's promise", size)
        window = (through, struct.unpack_from(f"<{p}i", payload, pos))
        pos += 4 * p
    width = d0 + d1
    end = pos + n * (12 + 8 * width)  # where the sparse section starts
    if size - end < _U32.size:
        raise _short(f"a batch of {n} frames", size)
    if not n:  # most of the sensor's and the channel's windows
        if payload[end:] != _NO_PARTS:
            raise MalformedMessage("an empty batch with variable parts or bytes left over")
        return tag, [], window
    block = struct.unpack_from(f"<{n}i{n * (1 + width)}d", payload, pos)
    frame = layout.frame
    entries = []
    o = 2 * n
    for i in range(n):
        entries.append((block[i], frame(block, o, dims), block[n + i]))
        o += width
    m = _U32.unpack_from(payload, end)[0]
    if m:
        _take_parts(layout, entries, m, _Reader(payload, end + _U32.size))
    elif end + _U32.size != size:
        raise MalformedMessage(f"{size - end - _U32.size} bytes left over after the message")
    return tag, entries, window


def _take_parts(layout: _Layout, entries: list[Entry], m: int, r: _Reader) -> None:
    """The sparse section's m variable parts, into their frames; `r` must end with the payload."""
    n = len(entries)
    if m > n or layout.take is None:
        raise MalformedMessage(f"{m} frames with variable parts in a batch of {n} frames of type "
                               f"{layout.make.__name__}")
    last = -1
    for _ in range(m):
        i = r.take(_U32)[0]
        if not last < i < n:
            raise MalformedMessage(f"variable part of frame {i} after that of frame {last}, in a batch of {n}")
        last = i
        values = layout.take(r)
        if not any(values):
            raise MalformedMessage(f"frame {i}'s variable part is empty")
        tick, frame, wall = entries[i]
        fields = list(frame)
        for field, value in zip(layout.parts, values):
            fields[field] = value
        entries[i] = (tick, _new(layout.make, fields), wall)
    r.end()


def decode_bundle(payload: bytes, kind: int | None = None) -> tuple[int, list[Entry]]:
    """(run tag, [(tick, frame, wall time)]) of a bundle; with `kind`, its frames must be of it."""
    if header(payload)[0] != BUNDLE:
        raise MalformedMessage(f"kind {header(payload)[0]} is not a bundle of frames")
    tag, entries, _ = decode_frames(payload, kind)
    return tag, entries
