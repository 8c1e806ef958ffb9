"""Reading a recording back, damage-tolerant: every chunk's CRC checked, a damaged or out-of-order
chunk named and skipped, the ticks before it replayed (the package's docstring says how)."""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import IO, Any

# orjson: the writer's JSON library, also the faster parser (null where the writer had inf or nan)
import orjson

from ncs.files import open_regular
from ncs.network.base import Delivered, Dropped, Offer, Step
from ncs.record.mcap.schemas import (
    CHECK,
    CLOSING_TOPIC,
    FRAME_TOPICS,
    NETWORK_DROP,
    NETWORK_PACKET,
    NETWORK_TOPICS,
    WALL,
    loop_prefix,
    metadata_hash,
)
from ncs.roles.frames import ChannelFrame, ControllerFrame, Delivery, Packet, PlantFrame, SensorFrame


def network_step(tick: int, messages: Mapping[str, list[dict[str, Any]]]) -> Step:
    """The step of tick `tick` as /network/drop and /network/packet hold it (`NetworkTopics.write`)."""
    return Step(dropped=tuple(Dropped(offer=_offer(m), sent=m["sent"], reason=m["reason"])
                              for m in messages[NETWORK_DROP]),
                delivered=tuple(Delivered(offer=_offer(m), sent=m["sent"], tick=m["tick_c"],
                                          delay=Fraction(m["delay_exact"]), acked=m["acked"])
                                for m in messages[NETWORK_PACKET]))


def _offer(message: dict[str, Any]) -> Offer:
    return Offer(message["loop"], message["bits"], message["priority"])


class RecordingError(ValueError):
    """A file is not an ncs recording, or is damaged before its first tick."""


@dataclass
class Tick:
    """One tick's frames, rebuilt from the file, as the roles produced them. A recording of many
    loops: `loops` holds each loop's frames, `network` the network's step at the tick (None when
    each loop had its own channel), and `frames` is empty."""

    tick: int
    frames: dict[str, object]
    walls: dict[str, float] | None = None  # a realtime run's wall time of each role (/clock/wall)
    loops: tuple[dict[str, object], ...] = ()
    network: Step | None = None


@dataclass
class Recording:
    """What `read` found besides the ticks: metadata, end record, damage."""

    path: Path
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    topics: dict[str, str] = field(default_factory=dict)  # topic -> schema name ("" if none)
    messages: int = 0
    ticks: int = 0  # whole ticks read: the last one's number + 1 (record.every = N: ticks between are not in the file)
    end: dict[str, str] | None = None  # the end record, None if the writer never got there
    footer: bool = False
    damage: str | None = None  # why reading stopped before the end, if it did
    damaged: list[dict[str, Any]] = field(default_factory=list)  # chunks whose CRC or compression failed, skipped
    ticks_after_damage: int = 0  # whole ticks read after the first damaged chunk (counted, not replayed)
    bytes_read: int = 0
    size: int = 0

    @property
    def cut(self) -> bool:
        """The file ends before its end record: the recording process died without finishing."""
        return self.end is None or not self.footer

    @property
    def partial(self) -> bool:
        """Chunks in the middle of the file were damaged, or out of order: what is replayed stops at the first."""
        return bool(self.damaged)

    @property
    def complete(self) -> bool:
        """The whole run as planned: not cut, not partial, and its end record says it completed."""
        return not (self.cut or self.partial) and self.end is not None and self.end.get("complete") == "true"

    @property
    def model(self) -> tuple[list[list[float]], list[list[float]]] | None:
        """(A, B) the run's design was made for; None in recordings older than this record."""
        found = self.metadata.get("ncs.model")
        return (json.loads(found["A"]), json.loads(found["B"])) if found else None

    @property
    def loops(self) -> int:
        """How many loops a recording of many loops holds (their topics under /loop/<i>); 0 for one
        of a single loop, whose topics are at the top."""
        return int(self.metadata.get("ncs.run", {}).get("loops", "0"))

    @property
    def every(self) -> int:
        """record.every of the run: 1 when every tick is in the file, else N (ncs.record.analysis re-simulates)."""
        return int(self.metadata.get("ncs.run", {}).get("every", "1"))

    @property
    def wall_t0(self) -> float | None:
        """A realtime run's t0 on the wall clock (its ticks carry their wall times); None otherwise."""
        t0 = self.metadata.get("ncs.run", {}).get("t0")
        return None if t0 is None else float(t0)

    @property
    def scenario_json(self) -> dict[str, Any]:
        try:
            return json.loads(self.metadata["ncs.scenario"]["resolved_json"])
        except KeyError:
            raise RecordingError(f"{self.path}: no ncs.scenario metadata; not a recording made by ncs") from None


class _Counting:
    """A read-only file wrapper that counts bytes, to say where a damaged file stops."""

    def __init__(self, f: IO[bytes]) -> None:
        self._f = f
        self.count = 0

    def read(self, n: int = -1) -> bytes:
        data = self._f.read(n)
        self.count += len(data)
        return data


def read(path: str | Path) -> tuple[Recording, Iterator[Tick]]:
    """Open a recording: its metadata at once, then its whole ticks in order as frames.

    Reads sequentially (a cut file has no summary to seek with) and stops cleanly at the first
    damaged record; `Recording.damage` then says where. The metadata precede every message, so
    they are known on return; `.ticks`, `.end` and `.damage` are final once the iterator is spent."""
    reader = _Reader(Path(path))
    return reader.rec, reader.ticks()


class _Reader:
    def __init__(self, path: Path) -> None:
        from mcap.stream_reader import StreamReader

        try:
            self._file: IO[bytes] = open_regular(path)
            size = path.stat().st_size
        except OSError as exc:
            raise RecordingError(f"{path}: cannot open the recording ({exc.strerror})") from None
        self.rec = Recording(path, size=size)
        self._counting = _Counting(self._file)
        # no record is longer than the file: a damaged length fails at once instead of allocating it
        self._stream = StreamReader(self._counting, emit_chunks=True,  # type: ignore[arg-type]
                                    record_size_limit=max(size, 1)).records
        self._records = self._all_records()
        self._schemas: dict[int, str] = {}
        self._channels: dict[int, str] = {}
        self._pending: dict[str, list[dict[str, Any]]] = {t: [] for t in (*FRAME_TOPICS, WALL)}
        self._first = self._prelude()
        loops = self.rec.loops
        self._prefixes = [loop_prefix(i) for i in range(loops)] if loops else [""]
        self._pending = {prefix + t: [] for prefix in self._prefixes for t in (*FRAME_TOPICS, WALL)}
        self._shared = bool(loops) and bool(self.rec.metadata.get("ncs.loops", {}).get("network"))
        if self._shared:
            self._pending.update({t: [] for t in NETWORK_TOPICS})
        self._closing = self._prefixes[-1] + CLOSING_TOPIC  # a tick is whole with the last loop's command
        self._keys = _loop_keys(self.rec.metadata) if loops else [_state_keys(self.rec.metadata)]
        self._bad_chunk: dict[str, Any] | None = None  # the last damaged chunk, until its message indexes are read

    def _all_records(self) -> Iterator[Any]:
        """Every record of the file, a chunk's once its data decompress and match its CRC; a chunk
        that does not is noted in `rec.damaged` and skipped, and reading goes on after it."""
        from mcap.records import Chunk, MessageIndex

        for record in self._stream:
            if isinstance(record, Chunk):
                inner = self._open_chunk(record)
                if inner is None:
                    for messages in self._pending.values():
                        messages.clear()  # a tick begun before the damage is not whole
                else:
                    yield from inner
            elif isinstance(record, MessageIndex):
                if self._bad_chunk is not None:  # the indexes after a damaged chunk name its topics
                    self._bad_chunk["topics"].append(self._channels.get(record.channel_id, f"channel {record.channel_id}"))
            else:
                yield record

    def _open_chunk(self, chunk: Any) -> list[Any] | None:
        """The records of a chunk, or None (and the damage noted) if its data are damaged."""
        import zlib

        from mcap.stream_reader import breakup_chunk

        self._bad_chunk = None
        why = None
        if chunk.compression not in ("zstd", "") or chunk.uncompressed_size > 64 * len(chunk.data) + (1 << 20):
            why = f"implausible header (compression {chunk.compression!r}, {chunk.uncompressed_size} bytes)"
        else:
            try:
                if chunk.compression == "zstd":
                    import zstandard

                    data = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
                else:
                    data = chunk.data
                if len(data) != chunk.uncompressed_size or (chunk.uncompressed_crc and
                                                            zlib.crc32(data) != chunk.uncompressed_crc):
                    why = "CRC mismatch"
                else:
                    return breakup_chunk(chunk)
            except Exception as exc:  # noqa: BLE001 - zstandard and the record parser raise several unrelated types
                why = f"{type(exc).__name__}: {exc}"
        start = int(self.rec.metadata.get("ncs.run", {}).get("start_ns", "0") or 0)
        self._bad_chunk = {"at_byte": self._counting.count, "reason": why, "topics": [],
                           "t_start": (chunk.message_start_time - start) / 1e9,
                           "t_end": (chunk.message_end_time - start) / 1e9}
        self.rec.damaged.append(self._bad_chunk)
        return None

    def _next(self) -> Any:
        """The next record, or None at the end of the file or at the first damage it cannot read past."""
        try:
            return next(self._records)
        except StopIteration:
            return None
        except Exception as exc:  # noqa: BLE001 - the mcap reader raises several unrelated types on a short file
            self.rec.damage = f"{type(exc).__name__} at byte {self._counting.count} of {self.rec.size}"
            return None

    def _prelude(self) -> Any:
        """Read the records before the first message; check this is an ncs recording, its metadata whole."""
        from mcap.records import Message

        record = self._next()
        while record is not None and not isinstance(record, Message):
            self._other(record)
            record = self._next()
        rec = self.rec
        if "ncs.run" not in rec.metadata or "ncs.scenario" not in rec.metadata:
            self._file.close()
            where = f" (reading stopped: {rec.damage})" if rec.damage else ""
            raise RecordingError(f"{rec.path}: no ncs.run/ncs.scenario metadata{where}; not a recording "
                                 "made by ncs, or cut before its recorder had started")
        check = rec.metadata.get(CHECK)
        older = rec.metadata["ncs.run"].get("format") == "ncs-mcap-1"  # written before the check existed
        if not (older and check is None) and not self._metadata_whole(check or {}):
            self._file.close()
            raise RecordingError(f"{rec.path}: its metadata (the scenario, the design) are damaged: their SHA-256 "
                                 "does not match the one recorded; the run cannot be rebuilt from this file")
        return record

    def _metadata_whole(self, check: dict[str, str]) -> bool:
        try:
            names = json.loads(check["of"])
            return metadata_hash({n: self.rec.metadata[n] for n in names}) == check["sha256"]
        except (KeyError, TypeError, ValueError):
            return False

    def _other(self, record: Any) -> None:
        from mcap.records import Channel, Footer, Metadata, Schema

        rec = self.rec
        if isinstance(record, Schema):
            self._schemas[record.id] = record.name if record.encoding else ""
        elif isinstance(record, Channel):
            self._channels[record.id] = record.topic
            rec.topics[record.topic] = self._schemas.get(record.schema_id, "")
        elif isinstance(record, Metadata):
            rec.metadata[record.name] = dict(record.metadata)
            if record.name == "ncs.end":
                rec.end = dict(record.metadata)
        elif isinstance(record, Footer):
            rec.footer = True

    def ticks(self) -> Iterator[Tick]:
        """The whole ticks in order up to the first damaged chunk; those after it are counted only."""
        from mcap.records import Message

        rec, pending, decode = self.rec, self._pending, orjson.loads
        every = rec.every
        record = self._first
        try:
            while record is not None:
                if isinstance(record, Message):
                    topic = self._channels.get(record.channel_id)
                    if topic is None:  # its chunk came before the one declaring it, which was moved or dropped
                        if not rec.damaged:
                            self._damage(f"a message on channel {record.channel_id}, never declared (a chunk "
                                         "swapped or dropped)", rec.ticks)
                        record = self._next()
                        continue
                    rec.messages += 1
                    if topic in pending:  # a topic a later version added is not ours to interpret
                        pending[topic].append(decode(record.data))
                        if topic == self._closing:
                            tick = self._assemble()
                            # every tick follows the one before (record.every = N: within N ticks)
                            if not rec.damaged and not rec.ticks <= tick.tick < rec.ticks + every:
                                self._damage(f"tick {tick.tick} follows tick {rec.ticks - 1} (a chunk duplicated, "
                                             "swapped or dropped)", tick.tick)
                            if rec.damaged:
                                rec.ticks_after_damage += 1
                            else:
                                rec.ticks = tick.tick + 1
                                yield tick
                else:
                    self._other(record)
                record = self._next()
        finally:
            rec.bytes_read = self._counting.count
            self._file.close()


    def _assemble(self) -> Tick:
        """The tick whose closing message was just read: one loop's frames, or every loop's and the network's."""
        if self._prefixes == [""]:
            return _assemble(self.rec.path, self._pending, self._keys[0])
        pending = self._pending
        loops = [_assemble(self.rec.path, {t: pending[prefix + t] for t in (*FRAME_TOPICS, WALL)}, keys)
                 for prefix, keys in zip(self._prefixes, self._keys)]
        tick = loops[-1].tick
        if any(lt.tick != tick for lt in loops):
            raise RecordingError(f"{self.rec.path}: the loops' messages closing tick {tick} are of ticks "
                                 f"{[lt.tick for lt in loops]}; the file was not written by ncs")
        network = None
        if self._shared:
            network = network_step(tick, pending)
            for topic in NETWORK_TOPICS:
                pending[topic].clear()
        return Tick(tick, {}, loops=tuple(lt.frames for lt in loops), network=network)

    def _damage(self, reason: str, tick: int) -> None:
        """Chunks whose CRCs hold but which came out of order: duplicated, swapped or dropped. Damage
        like a bad CRC: the replay stops at the last whole tick before it, the rest is counted."""
        rec = self.rec
        dt = float(rec.metadata["ncs.run"].get("dt", "nan"))
        rec.damaged.append({"at_byte": self._counting.count, "topics": [], "t_start": rec.ticks * dt,
                            "t_end": tick * dt, "reason": reason})


def _state_keys(metadata: dict[str, dict[str, str]]) -> tuple[tuple[str, ...], tuple[str, ...]] | None:
    """(state keys, input keys) of a named-field recording; None for one of format ncs-mcap-1 (arrays)."""
    found = metadata.get("ncs.fields")
    return (tuple(json.loads(found["state"])), tuple(json.loads(found["inputs"]))) if found else None


def _loop_keys(metadata: dict[str, dict[str, str]]) -> list[tuple[tuple[str, ...], tuple[str, ...]] | None]:
    """Each loop's (state keys, input keys) in a recording of many loops."""
    try:
        return [(tuple(json.loads(f["state"])), tuple(json.loads(f["inputs"])))
                for f in json.loads(metadata["ncs.loops"]["fields"])]
    except (KeyError, TypeError, ValueError):
        raise RecordingError("a recording of many loops without its ncs.loops metadata (each loop's names); "
                             "the file was not written by ncs") from None


def _assemble(path: Path, pending: dict[str, list[dict[str, Any]]],
              keys: tuple[tuple[str, ...], tuple[str, ...]] | None) -> Tick:
    """The frames of the tick whose closing message was just read, exactly as the roles made them."""
    try:
        (state,) = pending["/plant/state"]
        (error,) = pending["/sensor/error"]
        (command,) = pending[CLOSING_TOPIC]
    except ValueError:
        counts = {t: len(m) for t, m in pending.items()}
        raise RecordingError(f"{path}: a tick without exactly one plant, sensor and controller message "
                             f"({counts}); the file was not written by ncs") from None
    try:
        if keys is None:
            x, w, u, xhat = state["x"], state["w"], command["u"], command["xhat"]
        else:
            xs, us = keys
            x, w = [state[k] for k in xs], [state["w"][k] for k in xs]
            u, xhat = [command["u"][k] for k in us], [command["xhat"][k] for k in xs]
        packets = tuple(Packet(p["slot"], p["bits"], p["t_s"]) for p in pending["/sensor/packet"])
        deliveries = tuple(Delivery(d["slot"], d["bits"]) for d in pending["/channel/delivery"])
        frames: dict[str, object] = {
            "plant": PlantFrame(tuple(x), tuple(w)),
            "sensor": SensorFrame(packets, tuple(error["z"]), tuple((p["slot"], p["z"]) for p in error["z_post"])),
            "channel": ChannelFrame(deliveries),
            "controller": ControllerFrame(tuple(u), tuple(command["received"]), tuple(xhat)),
        }
        tick = command["tick"]
        walls = {role: float(w) for role, w in pending[WALL][0]["wall"].items()} if pending[WALL] else None
    except (KeyError, TypeError) as exc:
        raise RecordingError(f"{path}: a message lacks the field {exc} its schema names; the file was not "
                             "written by this ncs format") from None
    for messages in pending.values():
        messages.clear()
    return Tick(tick, frames, walls)
