"""Runs recorded to MCAP: the topics, their JSON Schemas, the writer and the (damage-tolerant) reader.

One channel per topic, every message JSON with a JSON Schema, so Foxglove opens and plots a run:
state, input and disturbance elements are fields named as the scenario names them (`/plant/state.phi`),
their units in the schema. Log time is the run's start on the wall clock plus its virtual time
(tick * dt); tick and t are fields of every message (/events': foxglove.Log's fields only, the tick its
`line`), and all that analysis reads. The metadata carries everything
`ncs analyze` needs to rebuild the design: the scenario as written and as resolved (overrides
applied), the versions, the design numbers.

Topics, in the order a tick is written (the controller's message closes a tick):

  /plant/state          x(t_k) by name, w over [t_k, t_{k+1})
  /sensor/error         z of every channel mode at t_k, z(t_c+) of the receptions acknowledged; each
                        mode's s, its estimate and bounds (its eigenvalue is in the channel metadata)
  /sensor/packet        a packet as sent: tick, t_s (the time its bits encode), bits, g
  /channel/delivery     the same packet as delivered: bits, t_c (what the controller sees)
  /events               foxglove.Log: packet sent, delivered (INFO), guarantee or assumption broken (WARNING)
  /controller/command   u_k, the slots received at t_k, x^(t_k+)

A realtime run (`ncs up`, clock.mode = "realtime") adds, before each tick's closing message:

  /clock/wall           each role's wall time publishing tick k, and its lateness after t0 + k dt
                        (t0 exactly in the ncs.run metadata); a wall-clock check that broke is a
                        WARNING on /events after the last tick

A run of many loops (`LoopsRecorder`, docs/network.md) writes loop i's topics above under
/loop/<i>, and on a shared network, before the loops' messages of each tick:

  /network/drop         a packet the network dropped at this tick, with the reason
  /network/packet       a packet it delivers at the next tick: its exact delay, its flow's derived
                        bound, its loop's gamma
  /network/queue        packets in the network after the tick's offers, the utilization so far

`record.every = N` (one loop only) writes these topics at every Nth tick only, and at every tick with a packet,
a delivery or a reception, and at the last tick (N in the ncs.run metadata); `ncs analyze`
re-simulates the run from its recorded scenario and checks each recorded tick against it.

Durability: a chunk is closed and written through to the OS every `chunk_seconds` of run time
(N times that with record.every = N) and of wall time (for runs slower than real time), always
at a tick boundary, so a killed process loses at most that much and a cut file holds whole
ticks only. `close()` finishes the file and writes an end record saying how far the run got; a
file without one was cut, and
`read()` returns what precedes the damage. `read()` checks every chunk's CRC itself: a damaged
chunk is named (time span, topics) and skipped, the ticks before it are replayed and the rest
of the file is still read; so are chunks whose CRCs hold but whose ticks come out of order (a
chunk duplicated, swapped or dropped). The metadata carry a SHA-256 of their own, which MCAP does not.
"""

from __future__ import annotations

import errno
import functools
import hashlib
import json
import os
import platform
import re
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from fractions import Fraction
from importlib import metadata as pkg_metadata
from pathlib import Path
from typing import IO, Any, Protocol, cast

# orjson: JSON with the shortest round-trip float text, ~20x faster than the json module here,
# where encoding floats was most of the recorder's cost. JSON has no inf or nan: they go as null.
import orjson

from ncs.errors import RunError, ScenarioError
from ncs.files import open_regular, refuse_irregular
from ncs.network.base import DelayBound, Delivered, Dropped, Offer, Step
from ncs.numeric import linmap
from ncs.numeric.ticks import in_ticks
from ncs.paper import cite
from ncs.roles.frames import ChannelFrame, ControllerFrame, Delivery, Packet, PlantFrame, SensorFrame
from ncs.roles.network import NetworkRole
from ncs.scenario import Scenario
from ncs.scheme.design import Design
from ncs.verdict.monitor import AssumptionBroken, Violation
from ncs.version import __version__

FORMAT = "ncs-mcap-2"  # bump when a topic or field changes meaning (2: named fields, wall-clock log time)

_NUM = {"type": "number"}
_INT = {"type": "integer"}
_VEC = {"type": "array", "items": _NUM}
_RESERVED = {"tick", "t", "w", "u", "xhat", "received"}  # message fields a state or input name must not shadow
EVENTS = "/events"  # foxglove.Log: packets sent and delivered, guarantees broken
WALL = "/clock/wall"  # a realtime run's wall times per tick and role
INFO, WARNING = 2, 3  # foxglove.Log levels


def _schema(title: str, description: str, properties: dict[str, Any]) -> dict[str, Any]:
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title,
            "description": description, "type": "object", "properties": properties,
            "required": list(properties)}


@dataclass(frozen=True)
class Fields:
    """What the messages call the state and input elements, and their units: a plot path reads
    `/plant/state.phi`. Keys are the scenario's names made safe as message-path fields."""

    state: tuple[str, ...]
    state_units: tuple[str, ...]
    inputs: tuple[str, ...]
    input_units: tuple[str, ...]

    def meta(self) -> dict[str, str]:
        return {"state": json.dumps(self.state), "state_units": json.dumps(self.state_units),
                "inputs": json.dumps(self.inputs), "input_units": json.dumps(self.input_units)}


def _keys(names: list[str]) -> tuple[str, ...]:
    """Names as message-path fields: letters, digits and _ only, none shadowing a message field, no two alike."""
    keys: list[str] = []
    for name in names:
        key = "".join(c if c.isalnum() or c == "_" else "_" for c in name) or "x"
        key = f"x_{key}" if key in _RESERVED or key[0].isdigit() else key
        while key in keys:
            key += "_"
        keys.append(key)
    return tuple(keys)


def _fmu_units(sc: Scenario) -> dict[str, str]:
    """The units an FMU's modelDescription.xml declares for its variables (by name), if any."""
    if sc.plant.fmu is None:
        return {}
    from fmpy import read_model_description  # lazy: fmpy only for FMU plants

    from ncs.plants import fmu

    md = read_model_description(str(fmu.resolve(sc.plant.fmu.path)), validate=False)
    found = {}
    for v in md.modelVariables:
        unit = getattr(v, "unit", None) or getattr(getattr(v, "declaredType", None), "unit", None)
        if unit:
            found[v.name] = str(unit)
    return found


def fields_for(sc: Scenario) -> Fields:
    """Names from plant.state_names / input_names (an FMU's: its variable names), units from
    plant.state_units / input_units (an FMU's: its model description's)."""
    p = sc.plant
    units = _fmu_units(sc)
    inputs = p.input_names or (list(p.fmu.u) if p.fmu is not None else [f"u{j + 1}" for j in range(p.m)])
    state_units = p.state_units or [units.get(v, "") for v in (p.fmu.x if p.fmu is not None else [""] * p.n)]
    input_units = p.input_units or [units.get(v, "") for v in (p.fmu.u if p.fmu is not None else [""] * p.m)]
    return Fields(_keys(p.names), tuple(state_units), _keys(inputs), tuple(input_units))


def _number(description: str, unit: str = "", kind: str | list[str] = "number") -> dict[str, Any]:
    """A number's schema, its unit (if any) at the end of its description in brackets, "[m/s]":
    standard JSON Schema keywords only (a `unit` keyword of its own fails a strict validator), and
    read back by `unit_of`."""
    return {"type": kind, "description": description + (f" [{unit}]" if unit else "")}


def unit_of(schema: dict[str, Any]) -> str:
    """The unit of a number's schema as `_number` writes it ("" for none)."""
    found = re.search(r" \[([^\[\]]+)\]$", schema.get("description", ""))
    return found.group(1) if found else ""


_T = _number("virtual time t_k", "s")


def _named(keys: tuple[str, ...], labels: list[str], units: tuple[str, ...], what: str) -> dict[str, Any]:
    return {k: _number(f"{what} {label}", u) for k, label, u in zip(keys, labels, units)}


def _object(properties: dict[str, Any], description: str) -> dict[str, Any]:
    return {"type": "object", "description": description, "properties": properties, "required": list(properties)}


_LEVELS = ("UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL")
# foxglove.Log as foxglove-sdk's schemas/jsonschema/Log.json of the SDK ncs pins (0.30) gives it,
# field for field: Foxglove's Log panel reads it. A line's tick is its `line` (the run read as a
# file, one line a tick, `file` = "tick"); its t is tick * dt, its timestamp the run's start plus t.
LOG_SCHEMA: dict[str, Any] = {
    "title": "foxglove.Log", "description": "A log message", "type": "object",
    "properties": {
        "timestamp": {"type": "object", "title": "time", "properties": {
            "sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
            "description": "Timestamp of log message"},
        "level": {"title": "foxglove.LogLevel", "description": "Log level",
                  "oneOf": [{"title": name, "const": i, "description": f"{name.capitalize()} log level"}
                            for i, name in enumerate(_LEVELS)]},
        "message": {"type": "string", "description": "Log message"},
        "name": {"type": "string", "description": "Process or node name"},
        "file": {"type": "string", "description": "Filename"},
        "line": {"type": "integer", "minimum": 0, "description": "Line number in the file"}},
    "required": ["timestamp", "level", "message", "name", "file", "line"]}
LOG_FILE = "tick"  # the `file` of every ncs log line: its `line` is the tick


def topic_schemas(sc: Scenario, fields: Fields) -> dict[str, dict[str, Any]]:
    """The JSON Schema of every topic, with the run's names and units (a disturbance in unit/s)."""
    p = sc.plant
    names = p.names
    inputs = p.input_names or list(fields.inputs)
    w_units = tuple(f"{u}/s" if u else "" for u in fields.state_units)
    mode = _object({"s": {"type": "number", "description": "the mode's coordinate s = row(P^-1) x (|s| if complex)"},
                    "s_hat": {"type": "number", "description": "the controller's estimate row(P^-1) x^(t_k+)"},
                    "J": {"type": "number", "description": f"trigger threshold J ({cite('eq:ets')})"},
                    "rho0J": {"type": "number", "description": f"rho0 J, bound on |z(t_c+)| ({cite('eq:jump-upp-suffpart')})"},
                    "bound": {"type": "number", "description": f"bound on |z| of {cite('lem:uperboundz')}"}},
                   "one channel mode at t_k, with the bounds it is held to")
    return {
        "/plant/state": _schema("ncs.PlantState", "plant output at t_k and the disturbance held over the tick", {
            "tick": _INT, "t": _T,
            **_named(fields.state, names, fields.state_units, "state"),
            "w": _object(_named(fields.state, names, w_units, "disturbance on"), "w over [t_k, t_k+1)")}),
        "/sensor/error": _schema("ncs.SensorError", "estimation error z of each channel mode at t_k (before "
                                 "receptions at t_k are known) and z(t_c+) of the receptions acknowledged", {
            "tick": _INT, "t": _NUM, "z": _VEC,
            "z_post": {"type": "array", "items": {"type": "object", "properties": {"slot": _INT, "z": _NUM}}},
            "modes": {"type": "array", "items": mode}}),
        "/sensor/packet": _schema("ncs.PacketSent", "a packet as the sensor sent it", {
            "tick": _INT, "slot": _INT, "t_s": _NUM, "bits": {"type": "string"}, "g": _INT}),
        "/channel/delivery": _schema("ncs.PacketDelivered", "a packet as the channel delivers it: bits and t_c only", {
            "tick": _INT, "slot": _INT, "tick_c": _INT, "t_c": _NUM, "bits": {"type": "string"}, "g": _INT}),
        EVENTS: LOG_SCHEMA,
        CLOSING_TOPIC: _schema("ncs.ControllerCommand", "u_k, the slots received at t_k, x^(t_k+)", {
            "tick": _INT, "t": _NUM, "u": _object(_named(fields.inputs, inputs, fields.input_units, "input"), "u_k"),
            "received": {"type": "array", "items": _INT},
            "xhat": _object(_named(fields.state, names, fields.state_units, "estimate of"), "x^(t_k+)")}),
    }


def _builders(fields: Fields) -> tuple[Callable[..., dict[str, Any]], Callable[..., dict[str, Any]]]:
    """(state(tick, t, x, w), command(tick, t, u, received, xhat)): the two per-tick messages as
    generated functions with the field names inlined, three times faster than dict(zip(...)) and
    most of the recorder's Python cost otherwise (tools/bench_record.py). The keys are `_keys`'
    output, letters, digits and _ only, so their repr is a plain string literal."""
    def named(keys: tuple[str, ...], vector: str) -> str:
        return ", ".join(f"{k!r}: {vector}[{i}]" for i, k in enumerate(keys))

    xs, us = fields.state, fields.inputs
    source = (f"def state(tick, t, x, w):\n    return {{'tick': tick, 't': t, {named(xs, 'x')}, 'w': {{{named(xs, 'w')}}}}}\n"
              f"def command(tick, t, u, received, xhat):\n    return {{'tick': tick, 't': t, 'u': {{{named(us, 'u')}}}, "
              f"'received': received, 'xhat': {{{named(xs, 'xhat')}}}}}\n")
    namespace: dict[str, Any] = {}
    exec(source, namespace)  # noqa: S102 - sanitized field names and indices only, built above
    return namespace["state"], namespace["command"]


WALL_SCHEMA = _schema("ncs.WallClock", "each role's wall time publishing tick k and its lateness after t0 + k dt", {
    "tick": _INT, "t": _NUM,
    "wall": {"type": "object", "additionalProperties": _number("a role's time.time()", "s"),
             "description": "time.time() by role"},
    "lateness": {"type": "object", "additionalProperties": _number("a role's wall - (t0 + k dt)", "s"),
                 "description": "wall - (t0 + k dt) by role"}})


FRAME_TOPICS = ("/plant/state", "/sensor/error", "/sensor/packet", "/channel/delivery", "/controller/command")
TOPICS = (*FRAME_TOPICS[:-1], EVENTS, FRAME_TOPICS[-1])  # in the order a tick is written
CLOSING_TOPIC = "/controller/command"  # the last message of a tick: a tick is whole once it is read


@functools.cache  # looking up installed versions costs milliseconds, once per run of a sweep otherwise
def versions() -> dict[str, str]:
    found = {"ncs": __version__, "python": platform.python_version(), "platform": platform.platform()}
    for dist in ("numpy", "mpmath", "mcap", "foxglove-sdk", "zstandard", "pydantic"):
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
    """A recording path from `record.mcap` or `--record`: {name}, {seed} and {stamp} filled in,
    after the template is checked without filling it in (a `--record` never went through the
    scenario's validation, and a format spec could build a string of any size)."""
    from ncs.scenario import check_record_template

    check_record_template(template)  # ValueError naming the rule
    if "{name}" in template.replace("{{", "") and (Path(name).name != name or name in ("", ".", "..")):
        raise ValueError(f"{{name}} in a recording path is the scenario's name, which must name no folder (no / "
                         f"and not . or ..; got {name!r}): a name could take a scenario file's recording anywhere")
    try:
        text = template.format(name=name, seed=seed, stamp=datetime.now().strftime("%Y%m%d-%H%M%S"))
    except (KeyError, IndexError, ValueError) as exc:
        raise ValueError(f"record path {template!r}: unknown or malformed placeholder ({exc}); "
                         "the placeholders are {name}, {seed} and {stamp}") from None
    return Path(text)


MAGIC = b"\x89MCAP0\r\n"  # the first bytes of every MCAP file
HEAD_BYTES = 1 << 20  # where an ncs recording's run metadata is: before its first tick


def is_recording(path: Path) -> bool:
    """Whether `path` begins as an ncs recording does: MCAP's magic, and the run's metadata record
    (ncs.run), which the recorder writes before any tick, among its first bytes."""
    try:
        with open_regular(path) as f:
            head = f.read(HEAD_BYTES)
    except OSError:
        return False
    return head.startswith(MAGIC) and b"ncs.run" in head


class RecordingExists(FileExistsError):
    """A recording path names a file already. ncs overwrites none unless told to (`--force`,
    `record.overwrite = true`), an ncs recording neither: as rosbag2 and the mcap CLI keep an
    existing bag, a run never replaces a run recorded before."""

    def __init__(self, path: str | Path) -> None:
        what = "an ncs recording" if is_recording(Path(path)) else "not an ncs recording"
        super().__init__(errno.EEXIST, f"it exists and is {what}, which ncs overwrites only when told to: record "
                         "to another path ({stamp} in it gives each run its own), remove the file, or pass --force "
                         "(record.overwrite = true in the scenario) to overwrite it", str(path))

    def __str__(self) -> str:
        return f"{self.filename}: {self.strerror}"


def refuse_existing(path: Path, overwrite: bool) -> None:
    """RecordingExists if `path` names anything (a dangling symlink too), unless `overwrite`; a
    folder, FIFO, device or socket is refused even then (NotARegularFile)."""
    refuse_irregular(path)
    if not overwrite and os.path.lexists(path):
        raise RecordingExists(path)


def check_target(scenario: Scenario) -> None:
    """The scenario's recording path, refused now if it names a folder, FIFO, device or socket,
    or any file unless record.overwrite (`ncs up`: its recorder opens the file only once the run
    has started)."""
    template = scenario.record.mcap
    if not template:  # None, or "" (a sweep's point run as `ncs up` without a file): nothing is recorded
        return
    try:
        refuse_existing(resolve_path(template, scenario.name, scenario.seed), scenario.record.overwrite)
    except (ValueError, OSError) as exc:
        raise cannot_record(template, exc) from None


def cannot_record(template: str | Path, exc: Exception) -> ScenarioError:
    """The one error of a recording path refused or not opened: the path as given, and why."""
    return ScenarioError(f"record: cannot record to {str(template)!r}: {exc}")


Log = Callable[[bytes, int], None]  # (message, log time in ns): writes one message on a channel


class Sink(Protocol):
    """Where the recorder's records go: an MCAP writer with chunks closed on `flush()`."""

    def channel(self, topic: str, schema: dict[str, Any], metadata: dict[str, str]) -> Log: ...
    def metadata(self, name: str, values: dict[str, str]) -> None: ...
    def flush(self) -> None: ...
    def close(self) -> None: ...


class McapLibrarySink:
    """MCAP through the `mcap` library's pure-Python Writer (kept for comparison: tools/bench_record.py)."""

    def __init__(self, file: IO[bytes] | None) -> None:
        from mcap.writer import CompressionType, Writer

        if file is None:
            raise ValueError("the mcap library's writer needs a file")
        self._file = file
        # chunk_size is only a backstop on memory: the recorder closes chunks by time
        self._writer = Writer(file, chunk_size=8 << 20, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library=f"ncs {__version__}")

    def channel(self, topic: str, schema: dict[str, Any], metadata: dict[str, str]) -> Log:
        w = self._writer
        channel = w.register_channel(topic, "json", w.register_schema(schema["title"], "jsonschema",
                                                                      json.dumps(schema).encode()), metadata)
        return lambda data, t_ns: w.add_message(channel, log_time=t_ns, publish_time=t_ns, data=data)

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self._writer.add_metadata(name, values)

    def flush(self) -> None:
        self._writer.flush()  # closes the chunk and writes it through to the OS

    def close(self) -> None:
        try:
            self._writer.finish()
        finally:
            self._file.close()


class FoxgloveSink:
    """MCAP through foxglove-sdk's native (Rust) writer: about a third of the mcap library's CPU per
    message (tools/bench_record.py). Its channels live in a context of their own."""

    def __init__(self, file: IO[bytes] | None) -> None:
        import foxglove

        self.context = foxglove.Context()
        self._file = file
        self._writer = None  # no file (a live run alone): the context has no sink
        if file is not None:
            # chunk_size None: chunks are closed by time in Recorder.observe, never by size mid-tick;
            # zstd level 1 on the calling thread: ~15 % less CPU a message than the defaults
            # (several threads, level 3), and no smaller files at these chunk sizes
            options = foxglove.mcap.MCAPWriteOptions(chunk_size=None, profile="", compression_level=1,
                                                     compression_threads=0)
            self._writer = foxglove.open_mcap(file, context=self.context, writer_options=options)

    def channel(self, topic: str, schema: dict[str, Any], metadata: dict[str, str]) -> Log:
        import foxglove

        found = foxglove.Schema(name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode())
        # the native channel's own log(data, log_time): no Python frame between the recorder and Rust
        log: Log = foxglove.Channel(topic, schema=found, message_encoding="json", context=self.context,
                                    metadata=metadata).base.log
        return log

    def metadata(self, name: str, values: dict[str, str]) -> None:
        if self._writer is not None:
            self._writer.write_metadata(name, values)

    def flush(self) -> None:
        if self._writer is not None and self._file is not None:
            self._writer.flush()  # finishes the chunk and flushes the file object
            self._file.flush()

    def close(self) -> None:
        try:
            if self._writer is not None:
                self._writer.close()
        finally:
            if self._file is not None:
                self._file.close()


class RecordingWriteError(RunError):
    """The recording could not be written on (a full disk, say): the message names the file and
    the system's reason; what was written before stays readable, as a cut file is."""


class _NotingFile:
    """The file a sink writes through, keeping the OSError a write raised: the native writer
    reports only "I/O error", then "attempted another write after a write method failed"."""

    def __init__(self, file: IO[bytes]) -> None:
        self.file = file
        self.error: OSError | None = None

    def write(self, data: bytes) -> int:
        return self._noted(self.file.write, data)

    def flush(self) -> None:
        self._noted(self.file.flush)

    def seek(self, offset: int, whence: int = 0) -> int:
        return self._noted(self.file.seek, offset, whence)

    def tell(self) -> int:
        return self.file.tell()

    def close(self) -> None:
        self._noted(self.file.close)

    def _noted(self, call: Callable[..., Any], *args: Any) -> Any:
        try:
            return call(*args)
        except OSError as exc:
            self.error = self.error or exc
            raise


SINKS: dict[str, Callable[[IO[bytes] | None], Sink]] = {"foxglove": FoxgloveSink, "mcap": McapLibrarySink}


class LoopTopics:
    """One loop's topics on a sink: today's topics under `prefix` ("" in a run of one loop,
    "/loop/<i>" for loop i of many), named and bounded as the loop's design says. `write` puts a
    tick's four role frames on them; `violation` is its monitor's `on_violation`."""

    def __init__(self, sink: Sink, design: Design, prefix: str, start_ns: int, wall_t0: float | None) -> None:
        sc = design.scenario
        self.prefix = prefix
        self.start_ns = start_ns
        self._wall_t0 = wall_t0
        self._dt = sc.dt
        self._dt_ns = round(sc.dt * 1e9)
        self._header = design.header_bits
        self._encode = orjson.dumps
        self.fields = fields_for(sc)
        self._modes = design.channel_modes
        self._bounds = [{"J": cm.J, "rho0J": cm.rho0 * cm.J, "bound": cm.limits().z} for cm in self._modes]
        # s of every mode in one call; a complex mode's row has complex entries, which compile as such
        self._rows = linmap.compile_matvec(cast(linmap.Matrix, [cm.row for cm in self._modes]))
        self._complex = [cm.is_complex for cm in self._modes]
        schemas = topic_schemas(sc, self.fields)
        if wall_t0 is not None:
            schemas[WALL] = WALL_SCHEMA
        self.schemas = {prefix + topic: schema for topic, schema in schemas.items()}  # as written, prefixed
        self._channels = {topic: sink.channel(prefix + topic, schema, self._channel_metadata(topic))
                          for topic, schema in schemas.items()}
        self._state_message, self._command_message = _builders(self.fields)

    def also(self, log: Callable[[str], Log]) -> None:
        """Every message from now on to `log(topic)` too (a live server's)."""
        for topic in self._channels:
            self._channels[topic] = _both(self._channels[topic], log(self.prefix + topic))

    def _channel_metadata(self, topic: str) -> dict[str, str]:
        if topic != "/sensor/error":
            return {}
        return {f"mode{cm.slot + 1}.eigenvalue": repr(cm.A) if not cm.is_complex else repr(cm.eigenvalue)
                for cm in self._modes}

    def write(self, tick: int, frames: dict[str, object], walls: dict[str, float] | None) -> None:
        """Tick `tick`'s messages, the controller's last; `walls` (a realtime run's, by role) on /clock/wall."""
        plant, sensor, channel, ctrl = frames["plant"], frames["sensor"], frames["channel"], frames["controller"]
        assert isinstance(plant, PlantFrame) and isinstance(sensor, SensorFrame)
        assert isinstance(channel, ChannelFrame) and isinstance(ctrl, ControllerFrame)
        t = tick * self._dt
        t_ns = self.start_ns + tick * self._dt_ns
        add, log, encode = self._add, self._channels, self._encode
        log["/plant/state"](encode(self._state_message(tick, t, plant.x, plant.w)), t_ns)
        log["/sensor/error"](encode({"tick": tick, "t": t, "z": sensor.z,
                                     "z_post": [{"slot": s, "z": z} for s, z in sensor.z_post],
                                     "modes": self._mode_fields(plant.x, ctrl.xhat)}), t_ns)
        for p in sensor.packets:
            g = len(p.bits) + self._header
            add("/sensor/packet", t_ns, tick, {"tick": tick, "slot": p.slot, "t_s": p.t_s, "bits": p.bits, "g": g})
            self._log(t_ns, tick, INFO, "sensor", f"mode {p.slot + 1}: packet sent, t_s = {p.t_s:.6g} s, {g} bits")
        for d in channel.deliveries:
            g = len(d.bits) + self._header
            add("/channel/delivery", t_ns, tick, {"tick": tick, "slot": d.slot, "tick_c": tick + 1,
                                                  "t_c": (tick + 1) * self._dt, "bits": d.bits, "g": g})
            self._log(t_ns, tick, INFO, "channel", f"mode {d.slot + 1}: packet of {g} bits delivered at "
                                                   f"t_c = {(tick + 1) * self._dt:.6g} s")
        if walls is not None and self._wall_t0 is not None:
            due = self._wall_t0 + t
            add(WALL, t_ns, tick, {"tick": tick, "t": t, "wall": walls,
                                   "lateness": {role: w - due for role, w in walls.items()}})
        log[CLOSING_TOPIC](encode(self._command_message(tick, t, ctrl.u, ctrl.received, ctrl.xhat)), t_ns)

    def _mode_fields(self, x: tuple[float, ...], xhat: tuple[float, ...]) -> list[dict[str, float]]:
        """Each mode's coordinate s = row(P^-1) x and the estimate row(P^-1) x^ (|.| of a complex
        mode), Fig. simrespand (b), with the bounds of (a)."""
        return [{"s": abs(s) if c else s.real, "s_hat": abs(sh) if c else sh.real, **b}
                for s, sh, c, b in zip(self._rows(x), self._rows(xhat), self._complex, self._bounds)]

    def violation(self, v: Violation | AssumptionBroken) -> None:
        """The loop monitor's `on_violation`: a WARNING on /events for each case it counts and each
        assumption broken."""
        if isinstance(v, AssumptionBroken):
            self._log(self.start_ns + v.tick * self._dt_ns, v.tick, WARNING, "channel", v.message)
            return
        g = v.guarantee
        where = f" ({g.citation(v.kind)})" if g.label_for(v.kind) else ""
        self._log(self.start_ns + v.tick * self._dt_ns, v.tick, WARNING, "monitor",
                  f"{v.scope}: {g.rule} broken{where}: {v.value:.6g} against {v.limit:.6g}")

    def missed(self, tick: int, warning: str) -> None:
        """A wall-clock check that broke (ncs.verdict.wallclock): a WARNING on /events at `tick`, the last."""
        self._log(self.start_ns + tick * self._dt_ns, tick, WARNING, "recorder", warning)

    def _log(self, t_ns: int, tick: int, level: int, name: str, message: str) -> None:
        sec, nsec = divmod(t_ns, 1_000_000_000)
        self._add(EVENTS, t_ns, tick, {"timestamp": {"sec": sec, "nsec": nsec}, "level": level,
                                       "message": f"tick {tick}: {message}", "name": name, "file": LOG_FILE,
                                       "line": tick})

    def _add(self, topic: str, t_ns: int, tick: int, message: dict[str, Any]) -> None:
        self._channels[topic](self._encode(message), t_ns)


class _Writer:
    """An MCAP file through a sink (or no file: a live server alone), its chunks closed at tick
    boundaries every `chunk_seconds` of run time and of wall time, and its end record. A subclass
    registers its topics in `_start` (each part's `also` reaches a live server) and names its
    metadata records in `_records`."""

    def __init__(self, path: str | Path | None, sc: Scenario, chunk_seconds: float, start_ns: int | None,
                 sink: str, wall_t0: float | None) -> None:
        if wall_t0 is not None and start_ns is None:
            start_ns = round(wall_t0 * 1e9)
        self._wall_t0 = wall_t0
        self.path = None if path is None else Path(path)
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self._planned = sc.ticks
        self._dt = sc.dt
        self._dt_ns = round(sc.dt * 1e9)
        self.start_ns = time.time_ns() if start_ns is None else start_ns
        self.every = sc.record.every
        # record.every = N: a chunk spans N times the run time, so it holds as many messages (a
        # chunk's flush costs the same however few it holds); the wall-time bound stays
        self._chunk_ticks = max(1, in_ticks(chunk_seconds, sc.dt, "up")) * self.every
        self._chunk_wall = chunk_seconds
        self._file = None if self.path is None else _NotingFile(self._open(self.path, sc.record.overwrite))
        self._closed = False
        self._broken = False  # a write failed: the sink can write no more, the file is only closed
        self.ticks = 0
        self.schemas: dict[str, dict[str, Any]] = {}  # topic: the JSON Schema of its messages
        self._parts: list[LoopTopics | NetworkTopics] = []
        try:
            self.sink: Sink = SINKS[sink](cast(IO[bytes], self._file))
            self._start()
            for part in self._parts:
                self.schemas.update(part.schemas)
            records = self._records()
            for name, values in records.items():
                self.sink.metadata(name, values)
            # MCAP checks no CRC over metadata: a damaged scenario would rebuild another design unnoticed
            self.sink.metadata(CHECK, {"sha256": _metadata_hash(records), "of": json.dumps(list(records))})
            self._flush()
        except (OSError, RuntimeError) as exc:  # a disk full at the first byte: the native sink's RuntimeError
            self._close_file()
            if self.path is not None and not sc.record.overwrite:
                self.path.unlink(missing_ok=True)  # created by this recorder, and holds not even a tick
            raise self._write_failed(exc, "nothing of the run is recorded") from None
        except BaseException:
            self._close_file()
            raise
        self._last_flush_tick = 0
        self._last_flush_wall = time.monotonic()

    def _start(self) -> None:
        raise NotImplementedError

    def _records(self) -> dict[str, dict[str, str]]:
        raise NotImplementedError

    @staticmethod
    def _open(path: Path, overwrite: bool) -> IO[bytes]:
        """The recording's file: one this call creates, unless `overwrite` (RecordingExists)."""
        try:
            return open_regular(path, write=True, exclusive=not overwrite)
        except FileExistsError:
            raise RecordingExists(path) from None

    def also(self, log: Callable[[str], Log]) -> None:
        """Write every message from now on to a second place too: `log(topic)` is the log of a
        topic of `schemas` there (the live server of `ncs.record.wsserver`)."""
        for part in self._parts:
            part.also(log)

    def _done(self, tick: int) -> None:
        """Tick `tick` is written whole: the chunk is closed when it spans its run or wall time."""
        self.ticks = tick + 1
        if self.ticks - self._last_flush_tick >= self._chunk_ticks or \
                time.monotonic() - self._last_flush_wall >= self._chunk_wall:
            self._flush()
            self._last_flush_tick = self.ticks
            self._last_flush_wall = time.monotonic()

    def _flush(self) -> None:
        """Closes the chunk and writes it through to the OS; a failure is a RecordingWriteError."""
        try:
            self.sink.flush()
        except (OSError, RuntimeError) as exc:  # the native sink raises RuntimeError for its I/O errors
            raise self._write_failed(exc) from None

    def _write_failed(self, exc: Exception, after: str | None = None) -> RecordingWriteError:
        """The error of a failed write at tick `self.ticks`, and what is left of the file (`after`;
        by default: what was written before, readable)."""
        self._broken = True
        noted = self._file.error if self._file is not None else None
        reason = noted.strerror if noted is not None and noted.strerror else str(exc)
        left = after or f"what was written before is readable (ncs analyze {self.path})"
        return RecordingWriteError(f"{self.path}: cannot write the recording at tick {self.ticks} ({reason}); {left}")

    def _close_file(self) -> None:
        """The file alone closed, after a failed write: what is in it stays as a cut file."""
        if self._file is not None:
            try:
                self._file.close()
            except OSError:  # its buffer is what could not be written; the error is reported already
                pass

    def close(self, reason: str | None = None) -> None:
        """Finish the file: end record (how far the run got, and why it stopped), summary, footer."""
        if self._closed:
            return
        self._closed = True
        if self._broken:
            self._close_file()
            return
        complete = self.ticks == self._planned
        try:
            try:
                self.sink.metadata("ncs.end", {
                    "ticks": str(self.ticks), "complete": "true" if complete else "false",
                    "reason": reason or ("completed" if complete else "stopped early")})
            finally:
                self.sink.close()
        except (OSError, RuntimeError) as exc:
            self._close_file()
            raise self._write_failed(exc) from None

    def __enter__(self) -> _Writer:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: object) -> None:
        self.close(None if kind is None else f"{kind.__name__}: {exc}".rstrip(": "))


class Recorder(_Writer):
    """Writes one run to MCAP. `observe(tick, frames)` takes the four role frames of a tick, in any
    process and from any transport; `close()` finishes the file (idempotent; use it in `finally`).

    Log time is `start_ns` (the wall clock when the run started, or a realtime run's t0) plus the
    virtual time tick * dt, so the file lines up with other recordings in Foxglove; every message
    carries tick and t as well (a foxglove.Log line on /events its tick as `line`), which is all
    analysis reads."""

    def __init__(self, path: str | Path | None, design: Design, scenario_text: str, chunk_seconds: float = 0.5,
                 start_ns: int | None = None, sink: str = "foxglove", wall_t0: float | None = None) -> None:
        """`path` None: no file, for a live server alone (`--live` without a recording; `also`).
        `wall_t0`: a realtime run's t0 on the wall clock; its start, and /clock/wall is recorded."""
        self._design = design
        self._text = scenario_text
        self._skipped: tuple[int, dict[str, object]] | None = None  # the last tick not written (record.every)
        super().__init__(path, design.scenario, chunk_seconds, start_ns, sink, wall_t0)

    def _start(self) -> None:
        self._loop = LoopTopics(self.sink, self._design, "", self.start_ns, self._wall_t0)
        self._parts.append(self._loop)
        self.fields = self._loop.fields

    def _records(self) -> dict[str, dict[str, str]]:
        design, sc = self._design, self._design.scenario
        return {
            "ncs.run": {"format": FORMAT, "name": sc.name, "seed": str(sc.seed), "dt": repr(sc.dt),
                        "ticks_planned": str(self._planned), "start_ns": str(self.start_ns),
                        **({} if self.every == 1 else {"every": str(self.every)}),
                        **({} if self._wall_t0 is None else {"t0": repr(self._wall_t0)})},
            "ncs.scenario": _scenario_record(sc, self._text),
            "ncs.fields": self.fields.meta(),
            "ncs.versions": versions(),
            "ncs.plant": plant_identity(sc),
            "ncs.design": {"json": json.dumps(_theory(design))},
            # the model the design was made for (an FMU's linearization): analysis needs no FMU
            "ncs.model": {"A": json.dumps(design.A), "B": json.dumps(design.B)},
        }

    def observe(self, tick: int, frames: dict[str, object], walls: dict[str, float] | None = None) -> None:
        """Tick `tick`'s messages; `walls` (a realtime run's, by role) on /clock/wall. With record.every
        = N, a tick that is no multiple of N and carries no packet, delivery or reception is kept
        back (the last one is written on close): the ticks written are all a replay needs to check."""
        if self.every > 1 and tick % self.every and tick != self._planned - 1 and _quiet(frames):
            self._skipped = (tick, frames)
            return
        self._skipped = None
        self._write(tick, frames, walls)

    def _write(self, tick: int, frames: dict[str, object], walls: dict[str, float] | None) -> None:
        self._loop.write(tick, frames, walls)
        self._done(tick)

    def violation(self, v: Violation | AssumptionBroken) -> None:
        """The run monitor's `on_violation`: a WARNING on /events for each case it counts and each
        assumption broken."""
        self._loop.violation(v)

    def missed(self, warning: str) -> None:
        """A wall-clock check that broke (ncs.verdict.wallclock): a WARNING on /events after the last tick."""
        self._loop.missed(max(self.ticks - 1, 0), warning)

    def close(self, reason: str | None = None) -> None:
        """Finish the file: end record (how far the run got, and why it stopped), summary, footer."""
        if not self._closed and not self._broken and self._skipped is not None:
            # the run stopped on a tick kept back: the file ends where it did
            skipped, self._skipped = self._skipped, None
            try:
                self._write(*skipped, None)
            except RecordingWriteError:
                self._closed = True
                self._close_file()
                raise
        super().close(reason)

    def __enter__(self) -> Recorder:
        return self


def _scenario_record(sc: Scenario, text: str) -> dict[str, str]:
    return {"toml": text, "resolved_json": json.dumps(sc.model_dump(mode="json"))}


def _theory(design: Design) -> dict[str, Any]:
    from ncs.verdict.report import theory_report

    return theory_report(design).to_dict()


NETWORK_QUEUE, NETWORK_PACKET, NETWORK_DROP = "/network/queue", "/network/packet", "/network/drop"
NETWORK_TOPICS = (NETWORK_QUEUE, NETWORK_PACKET, NETWORK_DROP)  # in the order a tick's are written
_FLOW = {"loop": {"type": "integer", "description": "the loop's index in the summary's loops"},
         "slot": {"type": "integer", "description": "the loop's channel mode (0: mode 1)"},
         "sent": {"type": "integer", "description": "the tick the packet was offered at"},
         "bits": {"type": "integer", "description": "payload bits offered, the mode header included"},
         "priority": {"type": "integer", "description": "the flow's priority (a CAN identifier; FIFO ignores it)"}}
NETWORK_SCHEMAS: dict[str, dict[str, Any]] = {
    NETWORK_QUEUE: _schema("ncs.NetworkQueue", "the shared network at a tick's step: packets in it and the share "
                           "of the run so far its medium spent on the loops' packets", {
        "tick": _INT, "t": _T,
        "queue": {"type": "integer", "description": "packets in the network after the tick's offers (queued, in "
                  "transmission, on the wire, or delivered at the next tick)"},
        "utilization": {"type": "number", "description": "airtime of the packets delivered so far / (tick + 1) dt"}}),
    NETWORK_PACKET: _schema("ncs.NetworkDelivery", "a packet the network delivers at tick_c = tick + 1, decided at "
                            "this tick's step: its exact delay against its flow's derived bound and its loop's gamma", {
        "tick": _INT, "t": _NUM, **_FLOW, "tick_c": {"type": "integer", "description": "the tick it is delivered at"},
        "delay": _number("from the tick it left to its arrival", "s"),
        "delay_exact": {"type": "string", "description": "the delay as an exact fraction of a second, p/q"},
        "acked": {"type": "integer", "description": "the tick its acknowledgement reaches the sensor"},
        "bound": _number("the flow's derived worst-case delay (null: none)", "s", ["number", "null"]),
        "gamma": _number("the loop's design gamma", "s")}),
    NETWORK_DROP: _schema("ncs.NetworkDrop", "a packet the network dropped at this tick", {
        "tick": _INT, "t": _NUM, **_FLOW, "reason": {"type": "string", "description": '"full buffer" or "too large"'}}),
}


class NetworkTopics:
    """The shared network's topics: /network/queue at every tick, /network/packet for each packet
    delivered with its exact delay against its flow's derived bound (`bounds[loop][slot]`) and
    its loop's gamma (`gammas[loop]`), /network/drop for each packet dropped with the reason."""

    def __init__(self, sink: Sink, dt: float, start_ns: int, bounds: Sequence[Sequence[DelayBound]],
                 gammas: Sequence[float]) -> None:
        self.schemas = dict(NETWORK_SCHEMAS)
        self._channels = {topic: sink.channel(topic, schema, {}) for topic, schema in self.schemas.items()}
        self._dt = dt
        self._dt_ns = round(dt * 1e9)
        self.start_ns = start_ns
        self._bounds = [[b.seconds if b.finite else None for b in flows] for flows in bounds]
        self._gammas = list(gammas)
        self._encode = orjson.dumps

    def also(self, log: Callable[[str], Log]) -> None:
        for topic in self._channels:
            self._channels[topic] = _both(self._channels[topic], log(topic))

    def write(self, tick: int, step: Step, role: NetworkRole) -> None:
        """Tick `tick`'s step of `role` (the network role, run or replayed): its drops, its deliveries
        at tick + 1, then the queue and utilization."""
        t, t_ns, encode, channels = tick * self._dt, self.start_ns + tick * self._dt_ns, self._encode, self._channels
        for dropped in step.dropped:
            offer = dropped.offer
            channels[NETWORK_DROP](encode({"tick": tick, "t": t, "loop": offer.loop, "slot": role.slot(offer),
                                           "sent": dropped.sent, "bits": offer.bits, "priority": offer.priority,
                                           "reason": dropped.reason}), t_ns)
        for d in step.delivered:
            offer, slot = d.offer, role.slot(d.offer)
            channels[NETWORK_PACKET](encode({
                "tick": tick, "t": t, "loop": offer.loop, "slot": slot, "sent": d.sent, "bits": offer.bits,
                "priority": offer.priority, "tick_c": d.tick, "delay": float(d.delay),
                "delay_exact": str(d.delay), "acked": d.acked, "bound": self._bounds[offer.loop][slot],
                "gamma": self._gammas[offer.loop]}), t_ns)
        channels[NETWORK_QUEUE](encode({"tick": tick, "t": t, "queue": role.queue,
                                        "utilization": float(role.airtime) / ((tick + 1) * self._dt)}), t_ns)


def network_step(tick: int, messages: Mapping[str, list[dict[str, Any]]]) -> Step:
    """The step of tick `tick` as /network/drop and /network/packet hold it (`NetworkTopics.write`)."""
    return Step(dropped=tuple(Dropped(offer=_offer(m), sent=m["sent"], reason=m["reason"])
                              for m in messages[NETWORK_DROP]),
                delivered=tuple(Delivered(offer=_offer(m), sent=m["sent"], tick=m["tick_c"],
                                          delay=Fraction(m["delay_exact"]), acked=m["acked"])
                                for m in messages[NETWORK_PACKET]))


def _offer(message: dict[str, Any]) -> Offer:
    return Offer(message["loop"], message["bits"], message["priority"])


def loop_prefix(loop: int) -> str:
    """Where loop `loop`'s topics are in a recording of many loops."""
    return f"/loop/{loop}"


class LoopsRecorder(_Writer):
    """Writes a run of many loops to MCAP: loop i's topics under /loop/<i> (`LoopTopics`), the shared
    network's under /network (`NetworkTopics`; none when each loop has its own channel, `bounds`
    empty). Per tick, in this order: `network(tick, step, role)` (the network role's `on_step`),
    then `observe(loop, tick, frames)` of every loop in loop order; the tick is whole after the last
    loop's. `violation(loop)` is loop `loop`'s monitor's `on_violation`. Metadata: the run's
    scenario as for one loop, and `ncs.loops`: each loop's resolved scenario, its names (fields)
    and its model, from which `ncs analyze` rebuilds every loop's design."""

    def __init__(self, path: str | Path | None, design: Design, loops: Sequence[Design],
                 bounds: Sequence[Sequence[DelayBound]], scenario_text: str, chunk_seconds: float = 0.5,
                 start_ns: int | None = None, sink: str = "foxglove") -> None:
        """`design`: the run's (its scenario has the [network]); `loops`: each loop's design
        (ncs.plants.model.loop_designs); `bounds[i][s]`: the derived bound of loop i's mode s."""
        if design.scenario.record.every != 1:
            raise ValueError(f"record.every = {design.scenario.record.every}: a run of many loops is recorded at "
                             "every tick; leave record.every at 1")
        self._design = design
        self._designs = list(loops)
        self._bounds = [list(b) for b in bounds]
        self._text = scenario_text
        super().__init__(path, design.scenario, chunk_seconds, start_ns, sink, None)

    def _start(self) -> None:
        self._loops = [LoopTopics(self.sink, d, loop_prefix(i), self.start_ns, None)
                       for i, d in enumerate(self._designs)]
        self._parts.extend(self._loops)
        if self._bounds:
            self._network = NetworkTopics(self.sink, self._dt, self.start_ns, self._bounds,
                                          [d.scenario.channel.gamma for d in self._designs])
            self._parts.append(self._network)
        self._last = len(self._loops) - 1

    def _records(self) -> dict[str, dict[str, str]]:
        sc, designs = self._design.scenario, self._designs
        return {
            "ncs.run": {"format": FORMAT, "name": sc.name, "seed": str(sc.seed), "dt": repr(sc.dt),
                        "ticks_planned": str(self._planned), "start_ns": str(self.start_ns),
                        "loops": str(len(designs))},
            "ncs.scenario": _scenario_record(sc, self._text),
            "ncs.loops": {"scenarios": json.dumps([d.scenario.model_dump(mode="json") for d in designs]),
                          "fields": json.dumps([lt.fields.meta() for lt in self._loops]),
                          "models": json.dumps([[d.A, d.B] for d in designs]),
                          "network": sc.network.kind if self._bounds else "",
                          "bounds": json.dumps([[b.to_dict() for b in flows] for flows in self._bounds])},
            "ncs.versions": versions(),
            "ncs.plant": plant_identity(sc),
        }

    def network(self, tick: int, step: Step, role: NetworkRole) -> None:
        """The network's step at `tick` (before the loops' frames of that tick)."""
        self._network.write(tick, step, role)

    def observe(self, loop: int, tick: int, frames: dict[str, object]) -> None:
        """Loop `loop`'s four role frames of tick `tick`."""
        self._loops[loop].write(tick, frames, None)
        if loop == self._last:
            self._done(tick)

    def observer(self, loop: int) -> Callable[[int, dict[str, object]], None]:
        """`observe` of loop `loop`, as an observer of the in-memory transport."""
        return lambda tick, frames: self.observe(loop, tick, frames)

    def violation(self, loop: int) -> Callable[[Violation | AssumptionBroken], None]:
        """Loop `loop`'s monitor's `on_violation`: WARNINGs on its /loop/<i>/events."""
        return self._loops[loop].violation

    def __enter__(self) -> LoopsRecorder:
        return self


def _both(first: Log, second: Log) -> Log:
    def log(data: bytes, log_time: int) -> None:
        first(data, log_time)
        second(data, log_time)

    return log


def _quiet(frames: dict[str, object]) -> bool:
    """No packet sent, delivered or received at this tick: a tick record.every may leave out."""
    sensor, channel, ctrl = frames["sensor"], frames["channel"], frames["controller"]
    assert isinstance(sensor, SensorFrame) and isinstance(channel, ChannelFrame) and isinstance(ctrl, ControllerFrame)
    return not (sensor.packets or channel.deliveries or ctrl.received)


# --- reading -----------------------------------------------------------------------------------

CHECK = "ncs.check"  # SHA-256 of the metadata records before it


def _metadata_hash(records: dict[str, dict[str, str]]) -> str:
    return hashlib.sha256(json.dumps([[n, sorted(v.items())] for n, v in records.items()]).encode()).hexdigest()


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
            return _metadata_hash({n: self.rec.metadata[n] for n in names}) == check["sha256"]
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
