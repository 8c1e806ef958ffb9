"""Runs recorded to MCAP: the topics and their JSON Schemas (schemas.py), the writer (writer.py) and the
(damage-tolerant) reader (reader.py); every public name of the three is importable from here.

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

from ncs.record.mcap.reader import Recording, RecordingError, Tick, network_step, read
from ncs.record.mcap.schemas import (
    CHECK,
    CLOSING_TOPIC,
    EVENTS,
    FORMAT,
    FRAME_TOPICS,
    INFO,
    LOG_FILE,
    LOG_SCHEMA,
    NETWORK_DROP,
    NETWORK_PACKET,
    NETWORK_QUEUE,
    NETWORK_SCHEMAS,
    NETWORK_TOPICS,
    TOPICS,
    WALL,
    WALL_SCHEMA,
    WARNING,
    Fields,
    fields_for,
    loop_prefix,
    metadata_hash,
    topic_schemas,
    unit_of,
)
from ncs.record.mcap.writer import (
    HEAD_BYTES,
    MAGIC,
    SINKS,
    FoxgloveSink,
    Log,
    LoopsRecorder,
    LoopTopics,
    McapLibrarySink,
    NetworkTopics,
    Recorder,
    RecordingExists,
    RecordingWriteError,
    Sink,
    cannot_record,
    check_target,
    is_recording,
    plant_identity,
    refuse_existing,
    resolve_path,
    versions,
)

__all__ = [
    'CHECK', 'CLOSING_TOPIC', 'EVENTS', 'FORMAT', 'FRAME_TOPICS', 'HEAD_BYTES', 'INFO', 'LOG_FILE', 'LOG_SCHEMA', 'MAGIC',
    'NETWORK_DROP', 'NETWORK_PACKET', 'NETWORK_QUEUE', 'NETWORK_SCHEMAS', 'NETWORK_TOPICS', 'SINKS', 'TOPICS', 'WALL',
    'WALL_SCHEMA', 'WARNING', 'Fields', 'FoxgloveSink', 'Log', 'LoopTopics', 'LoopsRecorder', 'McapLibrarySink',
    'NetworkTopics', 'Recorder', 'Recording', 'RecordingError', 'RecordingExists', 'RecordingWriteError', 'Sink', 'Tick',
    'cannot_record', 'check_target', 'fields_for', 'is_recording', 'loop_prefix', 'metadata_hash', 'network_step',
    'plant_identity', 'read', 'refuse_existing', 'resolve_path', 'topic_schemas', 'unit_of', 'versions',
]
