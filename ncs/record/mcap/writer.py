"""Writing a run to MCAP: the two sinks (the mcap library, foxglove-sdk), one loop's topics
(`LoopTopics`), a shared network's (`NetworkTopics`), `Recorder` (one loop) and `LoopsRecorder`
(many), their chunks closed at tick boundaries, and the recording path's rules."""

from __future__ import annotations

import errno
import functools
import hashlib
import json
import os
import platform
import time
from collections.abc import Callable, Sequence
from datetime import datetime
from importlib import metadata as pkg_metadata
from pathlib import Path
from typing import IO, Any, Protocol, cast

# orjson: JSON with the shortest round-trip float text, ~20x faster than the json module here,
# where encoding floats was most of the recorder's cost. JSON has no inf or nan: they go as null.
import orjson

from ncs.errors import RunError, ScenarioError
from ncs.files import open_regular, refuse_irregular
from ncs.network.base import DelayBound, Step
from ncs.numeric import linmap
from ncs.numeric.ticks import in_ticks
from ncs.record.mcap.schemas import (
    CHECK,
    CLOSING_TOPIC,
    EVENTS,
    FORMAT,
    INFO,
    LOG_FILE,
    NETWORK_DROP,
    NETWORK_PACKET,
    NETWORK_QUEUE,
    NETWORK_SCHEMAS,
    WALL,
    WALL_SCHEMA,
    WARNING,
    Fields,
    fields_for,
    loop_prefix,
    metadata_hash,
    topic_schemas,
)
from ncs.roles.frames import ChannelFrame, ControllerFrame, PlantFrame, SensorFrame
from ncs.roles.network import NetworkRole
from ncs.scenario import Scenario
from ncs.scheme.design import Design
from ncs.verdict.monitor import AssumptionBroken, Violation
from ncs.version import __version__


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
            self.sink.metadata(CHECK, {"sha256": metadata_hash(records), "of": json.dumps(list(records))})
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
