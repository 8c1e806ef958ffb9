"""Runs recorded to MCAP: the topics, their JSON Schemas, the writer and the (damage-tolerant) reader.

One channel per topic, every message JSON with a JSON Schema, so Foxglove opens and plots a run.
Log time is the run's virtual time, tick * dt in ns. The metadata carries everything
`ncs analyze` needs to rebuild the design: the scenario as written and as resolved (overrides
applied), the versions, the design numbers.

Topics, in the order a tick is written (the controller's message closes a tick):

  /plant/state          x(t_k), w over [t_k, t_{k+1})
  /sensor/error         z of every channel mode at t_k, z(t_c+) of the receptions acknowledged
  /sensor/packet        a packet as sent: tick, t_s (the time its bits encode), bits, g
  /channel/delivery     the same packet as delivered: bits, t_c (what the controller sees)
  /controller/command   u_k, the slots received at t_k, x^(t_k+)

Durability: a chunk is closed and written through to the OS every `chunk_seconds` of run time
(and of wall time, for runs slower than real time), always at a tick boundary, so a killed
process loses at most that much and a cut file holds whole ticks only. `close()` finishes the
file and writes an end record saying how far the run got; a file without one was cut, and
`read()` returns what precedes the damage.
"""

from __future__ import annotations

import hashlib
import json
import math
import platform
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import datetime
from importlib import metadata as pkg_metadata
from pathlib import Path
from typing import IO, Any

# orjson: JSON with the shortest round-trip float text, ~20x faster than the json module here,
# where encoding floats was most of the recorder's cost. JSON has no inf or nan: they go as null.
import orjson

from ncs import __version__
from ncs.roles.frames import ChannelFrame, ControllerFrame, Delivery, Packet, PlantFrame, SensorFrame
from ncs.scenario import Scenario
from ncs.scheme.design import Design

FORMAT = "ncs-mcap-1"  # bump when a topic or field changes meaning

_NUM = {"type": "number"}
_INT = {"type": "integer"}
_VEC = {"type": "array", "items": _NUM}


def _schema(title: str, description: str, properties: dict[str, Any]) -> dict[str, Any]:
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title,
            "description": description, "type": "object", "properties": properties,
            "required": list(properties)}


TOPICS: dict[str, dict[str, Any]] = {
    "/plant/state": _schema("ncs.PlantState", "plant output at t_k and the disturbance held over the tick", {
        "tick": _INT, "t": _NUM, "x": _VEC, "w": _VEC}),
    "/sensor/error": _schema("ncs.SensorError", "estimation error z of each channel mode at t_k (before "
                             "receptions at t_k are known) and z(t_c+) of the receptions acknowledged", {
        "tick": _INT, "t": _NUM, "z": _VEC,
        "z_post": {"type": "array", "items": {"type": "object", "properties": {"slot": _INT, "z": _NUM}}}}),
    "/sensor/packet": _schema("ncs.PacketSent", "a packet as the sensor sent it", {
        "tick": _INT, "slot": _INT, "t_s": _NUM, "bits": {"type": "string"}, "g": _INT}),
    "/channel/delivery": _schema("ncs.PacketDelivered", "a packet as the channel delivers it: bits and t_c only", {
        "tick": _INT, "slot": _INT, "tick_c": _INT, "t_c": _NUM, "bits": {"type": "string"}, "g": _INT}),
    "/controller/command": _schema("ncs.ControllerCommand", "u_k, the slots received at t_k, x^(t_k+)", {
        "tick": _INT, "t": _NUM, "u": _VEC, "received": {"type": "array", "items": _INT}, "xhat": _VEC}),
}
CLOSING_TOPIC = "/controller/command"  # the last message of a tick: a tick is whole once it is read


def versions() -> dict[str, str]:
    found = {"ncs": __version__, "python": platform.python_version(), "platform": platform.platform()}
    for dist in ("numpy", "mpmath", "mcap", "zstandard", "pydantic"):
        try:
            found[dist] = pkg_metadata.version(dist)
        except pkg_metadata.PackageNotFoundError:
            found[dist] = "not installed"
    return found


def plant_identity(sc: Scenario) -> dict[str, str]:
    """The plant's kind and, for an FMU plant, the .fmu file that ran and its SHA-256, so a
    recording names exactly which model produced it."""
    found: dict[str, str] = {"kind": sc.plant.kind}
    if sc.plant.fmu is not None:
        from ncs.plants import fmu  # lazy: fmpy only for FMU plants

        file = fmu.resolve(sc.plant.fmu.path)  # already built while the scenario was validated
        found.update(path=sc.plant.fmu.path, file=str(file), sha256=hashlib.sha256(file.read_bytes()).hexdigest())
    return found


def resolve_path(template: str, name: str, seed: int) -> Path:
    """A recording path from `record.mcap` or `--record`: {name}, {seed} and {stamp} filled in."""
    try:
        text = template.format(name=name, seed=seed, stamp=datetime.now().strftime("%Y%m%d-%H%M%S"))
    except (KeyError, IndexError, ValueError) as exc:
        raise ValueError(f"record path {template!r}: unknown or malformed placeholder ({exc}); "
                         "the placeholders are {name}, {seed} and {stamp}") from None
    return Path(text)


class Recorder:
    """Writes one run to MCAP. `observe(tick, frames)` takes the four role frames of a tick, in any
    process and from any transport; `close()` finishes the file (idempotent; use it in `finally`)."""

    def __init__(self, path: str | Path, design: Design, scenario_text: str, chunk_seconds: float = 0.5) -> None:
        from mcap.writer import CompressionType, Writer

        sc = design.scenario
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._planned = sc.ticks
        self._dt = sc.dt
        self._dt_ns = round(sc.dt * 1e9)
        self._header = design.header_bits
        self._chunk_ticks = max(1, math.ceil(chunk_seconds / sc.dt - 1e-9))
        self._chunk_wall = chunk_seconds
        self._encode = orjson.dumps
        self._file: IO[bytes] = open(self.path, "wb")
        self._closed = False
        self.ticks = 0
        try:
            # chunk_size is only a backstop on memory: chunks are closed by time in observe()
            self._writer = Writer(self._file, chunk_size=8 << 20, compression=CompressionType.ZSTD)
            self._writer.start(profile="", library=f"ncs {__version__}")
            self._channels = {topic: self._writer.register_channel(
                topic, "json", self._writer.register_schema(schema["title"], "jsonschema",
                                                            json.dumps(schema).encode()))
                for topic, schema in TOPICS.items()}
            self._write_metadata(design, scenario_text)
            self._writer.flush()
        except BaseException:
            self._file.close()
            raise
        self._last_flush_tick = 0
        self._last_flush_wall = time.monotonic()

    def _write_metadata(self, design: Design, scenario_text: str) -> None:
        from ncs.record.report import theory_report

        sc = design.scenario
        self._writer.add_metadata("ncs.run", {
            "format": FORMAT, "name": sc.name, "seed": str(sc.seed), "dt": repr(sc.dt),
            "ticks_planned": str(self._planned)})
        self._writer.add_metadata("ncs.scenario", {
            "toml": scenario_text, "resolved_json": json.dumps(sc.model_dump(mode="json"))})
        self._writer.add_metadata("ncs.versions", versions())
        self._writer.add_metadata("ncs.plant", plant_identity(sc))
        self._writer.add_metadata("ncs.design", {"json": json.dumps(theory_report(design))})
        # the model the design was made for (an FMU's linearization): analysis needs no FMU
        self._writer.add_metadata("ncs.model", {"A": json.dumps(design.A), "B": json.dumps(design.B)})

    def observe(self, tick: int, frames: dict[str, object]) -> None:
        plant, sensor, channel, ctrl = frames["plant"], frames["sensor"], frames["channel"], frames["controller"]
        assert isinstance(plant, PlantFrame) and isinstance(sensor, SensorFrame)
        assert isinstance(channel, ChannelFrame) and isinstance(ctrl, ControllerFrame)
        t = tick * self._dt
        t_ns = tick * self._dt_ns
        add = self._add
        add("/plant/state", t_ns, tick, {"tick": tick, "t": t, "x": plant.x, "w": plant.w})
        add("/sensor/error", t_ns, tick, {"tick": tick, "t": t, "z": sensor.z,
                                          "z_post": [{"slot": s, "z": z} for s, z in sensor.z_post]})
        for p in sensor.packets:
            add("/sensor/packet", t_ns, tick, {"tick": tick, "slot": p.slot, "t_s": p.t_s, "bits": p.bits,
                                               "g": len(p.bits) + self._header})
        for d in channel.deliveries:
            add("/channel/delivery", t_ns, tick, {"tick": tick, "slot": d.slot, "tick_c": tick + 1,
                                                  "t_c": (tick + 1) * self._dt, "bits": d.bits,
                                                  "g": len(d.bits) + self._header})
        add(CLOSING_TOPIC, t_ns, tick, {"tick": tick, "t": t, "u": ctrl.u, "received": ctrl.received,
                                        "xhat": ctrl.xhat})
        self.ticks = tick + 1
        if self.ticks - self._last_flush_tick >= self._chunk_ticks or \
                time.monotonic() - self._last_flush_wall >= self._chunk_wall:
            self._writer.flush()  # closes the chunk and writes it through to the OS
            self._last_flush_tick = self.ticks
            self._last_flush_wall = time.monotonic()

    def _add(self, topic: str, t_ns: int, tick: int, message: dict[str, Any]) -> None:
        self._writer.add_message(self._channels[topic], log_time=t_ns, publish_time=t_ns,
                                 data=self._encode(message), sequence=tick)

    def close(self, reason: str | None = None) -> None:
        """Finish the file: end record (how far the run got, and why it stopped), summary, footer."""
        if self._closed:
            return
        self._closed = True
        complete = self.ticks == self._planned
        try:
            self._writer.add_metadata("ncs.end", {
                "ticks": str(self.ticks), "complete": "true" if complete else "false",
                "reason": reason or ("completed" if complete else "stopped early")})
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: object) -> None:
        self.close(None if kind is None else f"{kind.__name__}: {exc}".rstrip(": "))


# --- reading -----------------------------------------------------------------------------------

class RecordingError(ValueError):
    """A file is not an ncs recording, or is damaged before its first tick."""


@dataclass
class Tick:
    """One tick's frames, rebuilt from the file, as the roles produced them."""

    tick: int
    frames: dict[str, object]


@dataclass
class Recording:
    """What `read` found besides the ticks: metadata, end record, damage."""

    path: Path
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    topics: dict[str, str] = field(default_factory=dict)  # topic -> schema name ("" if none)
    messages: int = 0
    ticks: int = 0
    end: dict[str, str] | None = None  # the end record, None if the writer never got there
    footer: bool = False
    damage: str | None = None  # why reading stopped before the end, if it did
    bytes_read: int = 0
    size: int = 0

    @property
    def cut(self) -> bool:
        """The file ends before its end record: the recording process died without finishing."""
        return self.end is None or not self.footer

    @property
    def model(self) -> tuple[list[list[float]], list[list[float]]] | None:
        """(A, B) the run's design was made for; None in recordings older than this record."""
        found = self.metadata.get("ncs.model")
        return (json.loads(found["A"]), json.loads(found["B"])) if found else None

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
            self._file: IO[bytes] = open(path, "rb")
        except OSError as exc:
            raise RecordingError(f"{path}: cannot open the recording ({exc.strerror})") from None
        self.rec = Recording(path, size=path.stat().st_size)
        self._counting = _Counting(self._file)
        self._records = StreamReader(self._counting, record_size_limit=1 << 30).records  # type: ignore[arg-type]
        self._schemas: dict[int, str] = {}
        self._channels: dict[int, str] = {}
        self._pending: dict[str, list[dict[str, Any]]] = {t: [] for t in TOPICS}
        self._first = self._prelude()

    def _next(self) -> Any:
        """The next record, or None at the end of the file or at the first damage."""
        try:
            return next(self._records)
        except StopIteration:
            return None
        except Exception as exc:  # noqa: BLE001 - the mcap reader raises several unrelated types on a short file
            self.rec.damage = f"{type(exc).__name__} at byte {self._counting.count} of {self.rec.size}"
            return None

    def _prelude(self) -> Any:
        """Read the records before the first message; check this is an ncs recording."""
        from mcap.records import Message

        record = self._next()
        while record is not None and not isinstance(record, Message):
            self._other(record)
            record = self._next()
        if "ncs.run" not in self.rec.metadata or "ncs.scenario" not in self.rec.metadata:
            self._file.close()
            where = f" (reading stopped: {self.rec.damage})" if self.rec.damage else ""
            raise RecordingError(f"{self.rec.path}: no ncs.run/ncs.scenario metadata{where}; not a recording "
                                 "made by ncs, or cut before its recorder had started")
        return record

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
        from mcap.records import Message

        rec, pending, decode = self.rec, self._pending, orjson.loads
        record = self._first
        try:
            while record is not None:
                if isinstance(record, Message):
                    topic = self._channels.get(record.channel_id)
                    if topic is None:
                        raise RecordingError(f"{rec.path}: message on unknown channel {record.channel_id}")
                    rec.messages += 1
                    if topic in pending:  # a topic a later version added is not ours to interpret
                        pending[topic].append(decode(record.data))
                        if topic == CLOSING_TOPIC:
                            tick = _assemble(rec.path, pending)
                            if tick.tick != rec.ticks:
                                raise RecordingError(f"{rec.path}: tick {tick.tick} follows tick {rec.ticks - 1}; "
                                                     "the file's ticks are out of order")
                            rec.ticks += 1
                            yield tick
                else:
                    self._other(record)
                record = self._next()
        finally:
            rec.bytes_read = self._counting.count
            self._file.close()


def _assemble(path: Path, pending: dict[str, list[dict[str, Any]]]) -> Tick:
    """The frames of the tick whose closing message was just read, exactly as the roles made them."""
    try:
        (state,) = pending["/plant/state"]
        (error,) = pending["/sensor/error"]
        (command,) = pending[CLOSING_TOPIC]
    except ValueError:
        counts = {t: len(m) for t, m in pending.items()}
        raise RecordingError(f"{path}: a tick without exactly one plant, sensor and controller message "
                             f"({counts}); the file was not written by ncs") from None
    packets = tuple(Packet(p["slot"], p["bits"], p["t_s"]) for p in pending["/sensor/packet"])
    deliveries = tuple(Delivery(d["slot"], d["bits"]) for d in pending["/channel/delivery"])
    frames: dict[str, object] = {
        "plant": PlantFrame(tuple(state["x"]), tuple(state["w"])),
        "sensor": SensorFrame(packets, tuple(error["z"]), tuple((p["slot"], p["z"]) for p in error["z_post"])),
        "channel": ChannelFrame(deliveries),
        "controller": ControllerFrame(tuple(command["u"]), tuple(command["received"]), tuple(command["xhat"])),
    }
    for messages in pending.values():
        messages.clear()
    return Tick(command["tick"], frames)
