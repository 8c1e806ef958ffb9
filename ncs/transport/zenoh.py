"""The one place ncs configures and calls Zenoh: endpoints, transport flags, keys, receiving.

Every session of a run (the launcher's router, each role's client) is built by `config`, so all
ends agree on the transport flags (a low-latency link needs them on both sides). Multicast
scouting is off and every endpoint is explicit (loopback unless told otherwise): a run never
talks to an address nobody gave it, and a router opens in milliseconds instead of ~0.5 s.

Key space of a run: `ncs/<run_id>/<role>/<topic>` with topics
  frame   one message per tick, the role's frame (read by the roles downstream of it)
  log     batches of frames for the recorder (one message per batch, not per frame)
  status  heartbeats, ready/done/error, the recorder's summary (JSON)
  alive   the role's liveliness token
and `ncs/<run_id>/launcher/ctl` for go / bye. Other runs' keys are never routed here.
"""

from __future__ import annotations

import json
import os
import re
import socket
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, TypeVar

from ncs.errors import RunError
from ncs.transport import codec

if TYPE_CHECKING:
    import zenoh

CONNECT_TIMEOUT = 10.0  # s a peer keeps trying to reach each endpoint it was given at open
FIFO_CAPACITY = 4096
# Zenoh's runtime pools (rx, tx, net, acc, app) all as one pool of one thread: each message of
# this latency-bound loop otherwise wakes a thread per pool it crosses, and waking threads is
# most of the kernel's share of a run. Pendulum, 3 runs each: 3,060 -> 3,330 ticks/s, 403 -> 355
# µs of CPU per tick. Read by Zenoh when a process opens its first session; the environment wins.
RUNTIME = "(rx: (worker_threads: 1), tx: (handover: rx), net: (handover: rx), acc: (handover: rx), app: (handover: rx))"


class TransportError(RunError):
    """Zenoh could not be opened, reached or used; the message says which endpoint and why."""


_RUN_ID = re.compile(r"[A-Za-z0-9_.-]{1,64}")


def check_run_id(run_id: str) -> str:
    """A run id is one chunk of a key: letters, digits, '_', '.', '-' (no '/', no wildcard)."""
    if not _RUN_ID.fullmatch(run_id):
        raise TransportError(f"run id {run_id!r}: use 1 to 64 letters, digits, '_', '.' or '-'")
    return run_id


def key(run_id: str, role: str, topic: str) -> str:
    return f"ncs/{run_id}/{role}/{topic}"


def reads_key(run_id: str, reader: str, producer: str) -> str:
    """The liveliness token a node declares once it is subscribed to `producer`'s messages."""
    return key(run_id, reader, f"reads/{producer}")


def ctl_key(run_id: str) -> str:
    return key(run_id, "launcher", "ctl")


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port free on `host` now (the OS picks it; a test or launcher then listens on it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def config(mode: str, listen: list[str], connect: list[str]) -> zenoh.Config:
    """The Zenoh configuration of every ncs session: explicit endpoints, no scouting, low latency."""
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("listen/endpoints", json.dumps(listen))
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/delay", "0")  # a router otherwise waits ~0.5 s at open
    conf.insert_json5("scouting/gossip/enabled", "false")  # the topology is explicit: router and clients
    # one message per tick per edge: send each at once instead of batching (needs QoS off, both ends)
    conf.insert_json5("transport/unicast/lowlatency", "true")
    conf.insert_json5("transport/unicast/qos/enabled", "false")
    if mode == "peer":
        # a peer's links are its dataflow neighbours and the router, all started together: keep
        # trying each for the join time, then fail the open rather than run with a link missing
        conf.insert_json5("connect/timeout_ms", json.dumps(int(CONNECT_TIMEOUT * 1000)))
        conf.insert_json5("connect/exit_on_failure", "true")
        # neighbours open within milliseconds of each other: retry often (the default waits 1 s)
        conf.insert_json5("connect/retry", json.dumps({"period_init_ms": 20, "period_max_ms": 200,
                                                       "period_increase_factor": 2}))
    return conf


def open_session(conf: zenoh.Config, what: str) -> zenoh.Session:
    """zenoh.open, with a failure said as what could not be opened or reached."""
    import zenoh

    os.environ.setdefault("ZENOH_RUNTIME", RUNTIME)
    try:
        return zenoh.open(conf)
    except zenoh.ZError as exc:
        raise TransportError(f"{what}: {exc}") from None


Entity = TypeVar("Entity")


class RunSession:
    """A Zenoh session of ncs and everything declared on it, for `run_session` to undeclare.

    Wakers are session-local publishers on keys this process blocks on: a STOP put on them
    (`wake`, from a signal handler's thread) ends a blocking receive, which has no timeout."""

    def __init__(self, session: zenoh.Session) -> None:
        self.session = session
        self._declared: list[Any] = []
        self._wakers: list[zenoh.Publisher] = []

    def declare(self, entity: Entity) -> Entity:
        """Keep `entity` (anything with undeclare()) to undeclare before the session closes."""
        self._declared.append(entity)
        return entity

    def publisher(self, key_expr: str) -> zenoh.Publisher:
        return self.declare(publisher(self.session, key_expr))

    def fifo(self, key_expr: str) -> zenoh.Subscriber:
        return self.declare(fifo_subscriber(self.session, key_expr))

    def inbox(self, run_id: str, producer: str, drops: Drops) -> Inbox:
        return self.declare(Inbox(self.session, run_id, producer, drops))

    def token(self, key_expr: str) -> zenoh.LivelinessToken:
        return self.declare(self.session.liveliness().declare_token(key_expr))

    def waker(self, key_expr: str) -> None:
        import zenoh

        pub = self.session.declare_publisher(key_expr, allowed_destination=zenoh.Locality.SESSION_LOCAL)
        self._wakers.append(self.declare(pub))

    def wake(self, tag: int) -> None:
        """STOP, with this run's tag, to every receive of this process blocked on a waker's key."""
        for pub in self._wakers:
            pub.put(codec.encode_stop(tag))

    def close(self) -> None:
        """Undeclare everything, newest first, then close; the session closes even if an undeclare fails."""
        import zenoh

        try:
            while self._declared:
                try:
                    self._declared.pop().undeclare()
                except zenoh.ZError:  # the session itself failed: closing it is all that is left to do
                    pass
        finally:
            self.session.close()


@contextmanager
def run_session(conf: zenoh.Config, what: str) -> Iterator[RunSession]:
    """A session opened with `conf` (see `config`), closed on the way out whatever happened, after
    undeclaring everything declared on it: a process whose callback subscriber is still declared
    at interpreter exit hangs (DESIGN.md §6)."""
    link = RunSession(open_session(conf, what))
    try:
        yield link
    finally:
        link.close()


def publisher(session: zenoh.Session, key_expr: str) -> zenoh.Publisher:
    """A publisher that never drops: frames are the dataflow, a lost one would stall the run."""
    import zenoh

    return session.declare_publisher(key_expr, congestion_control=zenoh.CongestionControl.BLOCK, express=True)


def fifo_subscriber(session: zenoh.Session, key_expr: str) -> zenoh.Subscriber:
    import zenoh

    return session.declare_subscriber(key_expr, zenoh.handlers.FifoChannel(FIFO_CAPACITY))


def put_json(pub: zenoh.Publisher, data: dict[str, Any]) -> None:
    pub.put(json.dumps(data).encode())


def read_json(sample: zenoh.Sample) -> dict[str, Any] | None:
    """A JSON control/status message, or None if it is not one (counted by the caller)."""
    try:
        data = json.loads(sample.payload.to_bytes())
    except (ValueError, UnicodeDecodeError):
        return None
    return data if isinstance(data, dict) else None


class Stopped(Exception):
    """The launcher (or a signal) asked this process to stop."""


class Drops:
    """Messages dropped on the way in, by reason: never a crash, always counted."""

    def __init__(self) -> None:
        self.foreign = 0  # another run's tag on this run's keys
        self.malformed = 0  # did not decode
        self.stale = 0  # a tick already consumed (a duplicate)

    def as_dict(self) -> dict[str, int]:
        return {"foreign": self.foreign, "malformed": self.malformed, "stale": self.stale}


def accepted(payload: bytes, tag: int, drops: Drops, kind: int | None = None) -> list[tuple[int, object, float]]:
    """The frames of a message of this run (of `kind`, if given); none, counted in `drops`, for
    another run's message or a malformed one. A STOP message raises Stopped."""
    try:
        message_kind, message_tag, _ = codec.header(payload)
        if message_tag != tag:
            drops.foreign += 1
            return []
        if message_kind == codec.STOP:
            raise Stopped()
        return codec.decode_bundle(payload, kind)[1]
    except codec.MalformedMessage:
        drops.malformed += 1
        return []


class Inbox:
    """The frames of one producer, read in tick order by a blocking, pull-style receive.

    A message is a bundle of one or more consecutive frames. A blocking `recv()` has no timeout;
    a reader is woken for shutdown by a STOP message on the same key (from the launcher, or from
    its own process on a signal)."""

    def __init__(self, session: zenoh.Session, run_id: str, producer: str, drops: Drops) -> None:
        self.producer = producer
        self.key = key(run_id, producer, "frame")
        self._sub = fifo_subscriber(session, self.key)
        self._recv = self._sub.recv
        self._tag = codec.run_tag(run_id)
        self._kind = codec.KIND_OF_ROLE[producer]
        self._drops = drops
        self._queue: deque[tuple[int, object, float]] = deque()
        self.window: codec.Window = (-1, ())  # the producer's latest promise (see codec.encode_window)

    def next(self, tick: int) -> object:
        """The producer's frame of `tick`, blocking until it arrives."""
        queue = self._queue
        while True:
            while not queue:
                self._take(self._recv().payload.to_bytes())
            got, frame, _ = queue.popleft()
            if got == tick:
                return frame
            if got > tick:
                raise RunError(f"the {self.producer}'s frame of tick {got} came while waiting for tick {tick}: "
                               "frames were lost in transport")
            self._drops.stale += 1

    def _take(self, payload: bytes) -> None:
        try:
            message_kind, message_tag, _ = codec.header(payload)
            if message_kind != codec.WINDOW or message_tag != self._tag:
                self._queue.extend(accepted(payload, self._tag, self._drops, self._kind))
                return
            _, frames, window = codec.decode_frames(payload, self._kind)
        except codec.MalformedMessage:
            self._drops.malformed += 1
            return
        self._queue.extend(frames)
        if window is not None:
            self.window = window

    @property
    def queue(self) -> deque[tuple[int, object, float]]:
        """Frames received and not yet taken, in tick order: (tick, frame, wall time)."""
        return self._queue

    def poll(self) -> None:
        """Take every message already here, without waiting."""
        while (sample := self._sub.try_recv()) is not None:
            self._take(sample.payload.to_bytes())

    def wait(self) -> None:
        """Take the next message, blocking until it comes (a STOP raises Stopped)."""
        self._take(self._recv().payload.to_bytes())

    def undeclare(self) -> None:
        self._sub.undeclare()
