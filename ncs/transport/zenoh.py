"""The one place ncs configures and calls Zenoh: endpoints, transport flags, keys, receiving.

Every session of a run (the launcher's router, each role's client) is built by `config`, so all
ends agree on the transport flags (a low-latency link needs them on both sides). Multicast
scouting is off and every endpoint is explicit (Unix sockets in a private folder unless told
otherwise, see `socket_folder`): a run never talks to an address nobody gave it, and a router
opens in milliseconds instead of ~0.5 s. Every listener has the accept limits of `guard_accept`.

Key space of a run: `ncs/<run_id>/<role>/<topic>` with topics
  frame   windows of the role's frames (read by the roles downstream of it; see codec)
  log     batches of frames for the recorder (one message per batch, not per frame)
  status  heartbeats, ready/done/error, the recorder's summary (JSON)
  alive   the role's liveliness token
and `ncs/<run_id>/launcher/ctl` for go / bye. Other runs' keys are never routed here.

Every message a run sends is sealed (`Auth`): keyed BLAKE2b, with a key derived (HMAC-SHA256)
from the run's secret, the run id, the sending member and the key expression, over the body
and a sequence number. A receiver opens it with the key of the member the key expression names, so a
process without the secret cannot forge a message, replay one, or speak for another member;
what fails is dropped and counted (`Drops`), never acted on.
"""

from __future__ import annotations

import hashlib
import hmac
import itertools
import json
import os
import re
import socket
import stat
import struct
import tempfile
import threading
from collections import deque
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple, TypeVar

from ncs.errors import RunError
from ncs.files import TEMP_PREFIX, PrivateFolder, open_regular, write_private
from ncs.roles.dataflow import ORDER
from ncs.transport import codec

if TYPE_CHECKING:
    import zenoh

CONNECT_TIMEOUT = 30.0  # s a peer keeps trying to reach each endpoint at open (a loaded host is slow to listen)
FIFO_CAPACITY = 4096
# Zenoh's runtime pools (rx, tx, net, acc, app) all as one pool: each message of this
# latency-bound loop otherwise wakes a thread per pool it crosses, and waking threads is most of
# the kernel's share of a run (pendulum, 3 runs each: 3,060 -> 3,330 ticks/s, 403 -> 355 µs of
# CPU per tick). Two threads, not one: with one, a role's declare_subscriber at start-up hung
# for good now and then (its stack, from the launcher's report: zenoh.py fifo_subscriber), the
# declare deadlock of eclipse-zenoh/zenoh-c#1308, where the pool's size decides; two cost nothing
# measurable (pendulum 300 s --record, 4 alternated runs: 81.3 against 87.9 µs of CPU a tick).
# Read by Zenoh when a process opens its first session; the environment wins.
RUNTIME = "(rx: (worker_threads: 2), tx: (handover: rx), net: (handover: rx), acc: (handover: rx), app: (handover: rx))"


class TransportError(RunError):
    """Zenoh could not be opened, reached or used; the message says which endpoint and why."""


_RUN_ID = re.compile(r"[A-Za-z0-9_.-]{1,64}")


def check_run_id(run_id: str) -> str:
    """A run id is one chunk of a key: letters, digits, '_', '.', '-' (no '/', no wildcard)."""
    if not _RUN_ID.fullmatch(run_id):
        raise TransportError(f"run id {run_id!r}: use 1 to 64 letters, digits, '_', '.' or '-'")
    return run_id


LOGIN_USER = "ncs"
SECRET_ENV = "NCS_RUN_SECRET"  # the run's secret, hex, as `ncs up` hands it to the roles it starts
SECRET_SIZE = 32  # bytes of a new run secret
LAUNCHER = "launcher"
MEMBERS = (*ORDER, "recorder", LAUNCHER)  # who may sign a run's messages; a seal names one by index
MAC_SIZE = 16  # bytes of a seal's MAC (BLAKE2b's digest size): 128 bits, far beyond what guessing online can reach
_TRAILER = struct.Struct("<BQ")  # signer (index in MEMBERS), sequence number
_SEALED = _TRAILER.size + MAC_SIZE
_MAX_KEYS = 256  # derived keys and replay counters kept; beyond, an intruder's made-up keys are not remembered


def new_secret() -> bytes:
    return os.urandom(SECRET_SIZE)


def secret_from_hex(text: str, where: str) -> bytes:
    """A run secret written as hex (the environment variable, a secret file)."""
    try:
        secret = bytes.fromhex(text.strip())
    except ValueError:
        raise TransportError(f"{where}: not a run secret (hex digits expected)") from None
    if len(secret) < 16:
        raise TransportError(f"{where}: a run secret has at least 16 bytes (32 hex digits), this one {len(secret)}")
    return secret


def read_secret_file(path: str | Path) -> bytes:
    """The secret in `path`, a file only its owner can read or write (0600), owned by this user."""
    path = Path(path)
    try:
        info = path.stat()
        with open_regular(path) as file:  # a FIFO would block here forever
            text = file.read().decode()
    except (OSError, UnicodeDecodeError) as exc:
        raise TransportError(f"secret file {path}: cannot read it ({exc})") from None
    if info.st_mode & (stat.S_IRWXG | stat.S_IRWXO) or info.st_uid != os.getuid():
        raise TransportError(f"secret file {path}: others can read it or it is not yours "
                             f"(mode {stat.S_IMODE(info.st_mode):o}); make it yours and `chmod 600 {path}`")
    return secret_from_hex(text, f"secret file {path}")


def write_secret_file(path: str | Path, secret: bytes) -> None:
    """A new secret file, created 0600."""
    write_private(path, secret.hex() + "\n")


def router_login(secret: bytes, run_id: str) -> str:
    """The password every session of a run shows at connect, and its router and listeners ask
    for: one-way from the secret, so it gives away neither the secret nor the member keys. A
    process without it cannot join the run's router at all; not even subscribe, which matters: a
    slow subscriber to every frame would hold the router's queues and stall the run."""
    return hmac.digest(secret, f"ncs/{run_id}/(login)".encode(), "sha256").hex()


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
    guard_accept(conf)
    if mode == "peer":
        # a peer's links are its dataflow neighbours and the router, all started together: keep
        # trying each for the join time, then fail the open rather than run with a link missing
        conf.insert_json5("connect/timeout_ms", json.dumps(int(CONNECT_TIMEOUT * 1000)))
        conf.insert_json5("connect/exit_on_failure", "true")
        # neighbours open within milliseconds of each other: retry often (the default waits 1 s)
        conf.insert_json5("connect/retry", json.dumps({"period_init_ms": 20, "period_max_ms": 200,
                                                       "period_increase_factor": 2}))
    return conf


# What a listener grants a connection that has not finished Zenoh's handshake (with the login),
# so that a neighbour holding connections to a TCP port cannot keep the run's own roles out.
# Zenoh closes at once any connection beyond `accept_pending` of them in handshake, counted for
# the whole session, its Unix sockets too (default 100: 100 idle connections to the TCP port from
# any local user kept every role out, local ones included), and drops each after
# `accept_timeout` (default 10 s); established sessions are few (the run's five roles), and no
# message of a run comes near `max_message_size` (default 1 GiB, which a peer could make a
# listener allocate).
ACCEPT_PENDING = 4096  # connections in handshake at once, per session (each holds a descriptor: see open_files_for_accept)
# a handshake takes milliseconds, seconds on a loaded host; and a session's close waits for those
# under way, giving up after 10 s ("close operation timed out!"): keep this well below that
ACCEPT_TIMEOUT = 5.0  # s
MAX_SESSIONS = 64  # Zenoh sessions one listener keeps at once: a run's roles, and room to restart
MAX_MESSAGE_SIZE = 64 << 20  # bytes; the largest of a run, a log batch, is well under a megabyte


def guard_accept(conf: zenoh.Config) -> None:
    """The accept limits of `ACCEPT_PENDING` & co. on `conf`, whatever it listens on."""
    conf.insert_json5("transport/unicast/accept_pending", json.dumps(ACCEPT_PENDING))
    conf.insert_json5("transport/unicast/accept_timeout", json.dumps(int(ACCEPT_TIMEOUT * 1000)))
    conf.insert_json5("transport/unicast/max_sessions", json.dumps(MAX_SESSIONS))
    conf.insert_json5("transport/link/rx/max_message_size", json.dumps(MAX_MESSAGE_SIZE))


def open_files_for_accept() -> None:
    """Let this process hold `ACCEPT_PENDING` connections in handshake: raise its soft limit of
    open files toward the hard one (1,024 is a common soft limit). Where the hard limit is lower,
    a flood beyond it makes the listener refuse connections until some close."""
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    wanted = ACCEPT_PENDING + 1024  # and the run's own files, sockets and Zenoh's
    if soft != resource.RLIM_INFINITY and soft < wanted:
        resource.setrlimit(resource.RLIMIT_NOFILE, (wanted if hard == resource.RLIM_INFINITY else min(wanted, hard), hard))


def is_unix_socket(endpoint: str) -> bool:
    return endpoint.startswith("unixsock-stream/")


def open_session(conf: zenoh.Config, what: str, login: str | None = None) -> zenoh.Session:
    """zenoh.open, with a failure said as what could not be opened or reached. With a run's
    `login` (see `router_login`), the session shows it to every endpoint it connects to and
    refuses whoever connects to its own listeners without it."""
    import zenoh

    os.environ.setdefault("ZENOH_RUNTIME", RUNTIME)
    try:
        if login is None:
            return zenoh.open(conf)
        with PrivateFolder() as folder:  # Zenoh reads the list of logins at open, from a file
            conf.insert_json5("transport/auth/usrpwd/user", json.dumps(LOGIN_USER))
            conf.insert_json5("transport/auth/usrpwd/password", json.dumps(login))
            logins = Path(folder, "logins")
            write_private(logins, f"{LOGIN_USER}:{login}\n")
            conf.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(logins)))
            return zenoh.open(conf)
    except zenoh.ZError as exc:
        raise TransportError(f"{what}: {reason(exc)}") from None


_SOURCE = re.compile(r" at \S+\.rs:\d+\.?$")


def reason(exc: Exception) -> str:
    """A Zenoh error's message without the place in Zenoh's source it ends with."""
    return _SOURCE.sub("", str(exc))


SUN_PATH = 108  # bytes of a Unix socket's address on Linux (sun_path), its closing NUL included


def temp_bases() -> list[str]:
    """Where a process of ncs makes its private folders: the temporary directory ($TMPDIR), else
    $XDG_RUNTIME_DIR or /tmp when a socket's path would be too long there."""
    bases = [tempfile.gettempdir(), os.environ.get("XDG_RUNTIME_DIR") or "", "/tmp"]
    return [b for i, b in enumerate(bases) if b and b not in bases[:i] and os.path.isdir(b)]


def socket_folder(names: list[str]) -> PrivateFolder:
    """A private folder for Unix sockets `<folder>/<name>.sock`, each path short enough for sun_path."""
    longest = max(names, key=len)
    tried = []
    for base in temp_bases():
        # the folder's name: ncs-<pid>- and tempfile's 8 random characters
        path = os.path.join(base, f"{TEMP_PREFIX}{os.getpid()}-{'x' * 8}", f"{longest}.sock")
        if len(os.fsencode(path)) < SUN_PATH:
            return PrivateFolder(base)
        tried.append(base)
    raise TransportError(f"no folder for the run's Unix sockets: a socket's path must be under {SUN_PATH} bytes, "
                         f"and in {' or '.join(tried)} it would not be; set TMPDIR to a short folder (e.g. /tmp)")


def socket_endpoint(folder: str, name: str) -> str:
    """The Zenoh endpoint of the Unix socket `name` in `folder` (see `socket_folder`)."""
    return f"unixsock-stream/{folder}/{name}.sock"


Entity = TypeVar("Entity")


class RunSession:
    """A Zenoh session of ncs and everything declared on it, for `run_session` to undeclare.

    Wakers are session-local publishers on keys this process blocks on: a STOP put on them
    (`wake`, from a signal handler's thread) ends a blocking receive, which has no timeout."""

    def __init__(self, session: zenoh.Session, auth: Auth | None = None) -> None:
        self.session = session
        self._auth = auth
        self._declared: list[Any] = []
        self._wakers: list[SealedPublisher] = []
        self.close_error: str | None = None  # why the session did not close cleanly, once closed

    @property
    def auth(self) -> Auth:
        if self._auth is None:
            raise TransportError("this session was opened without the run's secret: it can neither send nor receive")
        return self._auth

    def declare(self, entity: Entity) -> Entity:
        """Keep `entity` (anything with undeclare()) to undeclare before the session closes."""
        self._declared.append(entity)
        return entity

    def publisher(self, key_expr: str) -> SealedPublisher:
        return self.declare(SealedPublisher(publisher(self.session, key_expr), key_expr, self.auth))

    def fifo(self, key_expr: str, drops: Drops) -> SealedFifo:
        return self.declare(SealedFifo(fifo_subscriber(self.session, key_expr), self.auth, drops))

    def inbox(self, run_id: str, producer: str, drops: Drops, topic: str = "frame", kind: str | None = None) -> Inbox:
        return self.declare(Inbox(self.session, run_id, producer, drops, self.auth, topic, kind))

    def token(self, key_expr: str) -> zenoh.LivelinessToken:
        return self.declare(self.session.liveliness().declare_token(key_expr))

    def waker(self, key_expr: str) -> None:
        import zenoh

        pub = self.session.declare_publisher(key_expr, allowed_destination=zenoh.Locality.SESSION_LOCAL)
        self._wakers.append(self.declare(SealedPublisher(pub, key_expr, self.auth)))

    def wake(self, tag: int) -> None:
        """STOP, with this run's tag, to every receive of this process blocked on a waker's key."""
        for pub in self._wakers:
            pub.put(codec.encode_stop(tag))

    def close(self) -> None:
        """Undeclare everything, newest first, then close; the session closes even if an undeclare fails.

        A close that fails is kept in `close_error`, never raised: Zenoh gives up on it after its
        own timeout (10 s; "close operation timed out!", seen with a neighbour's connections to a
        TCP listener held open), and by then what the session carried has arrived or never will,
        so the run's outcome is the one its messages said, not the close's."""
        import zenoh

        stopped: BaseException | None = None  # a stop signal (ncs.cli.signals) that came mid-close
        try:
            while self._declared:
                try:
                    self._declared.pop().undeclare()
                except zenoh.ZError:  # the session itself failed: closing it is all that is left to do
                    pass
                except BaseException as exc:  # noqa: BLE001 - undeclare the rest first: one left declared hangs the exit
                    stopped = stopped or exc
        finally:
            try:
                self.session.close()
            except zenoh.ZError as exc:
                self.close_error = reason(exc)
        if stopped is not None:
            raise stopped


@contextmanager
def run_session(conf: zenoh.Config, what: str, auth: Auth | None = None) -> Iterator[RunSession]:
    """A session opened with `conf` (see `config`), closed on the way out whatever happened, after
    undeclaring everything declared on it: a process whose callback subscriber is still declared
    at interpreter exit hangs (eclipse-zenoh 1.10; atexit does not help). With `auth`, its publishers seal and its
    subscribers open every message (a run's sessions); without, only raw declarations."""
    link = RunSession(open_session(conf, what, auth.login if auth else None), auth)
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


def put_json(pub: SealedPublisher, data: dict[str, Any]) -> None:
    pub.put(json.dumps(data).encode())


def read_json(message: Message, drops: Drops) -> dict[str, Any] | None:
    """A JSON control/status message, or None if it is not one (counted as malformed)."""
    try:
        data = json.loads(message.body)
    except (ValueError, UnicodeDecodeError, RecursionError):
        data = None
    if not isinstance(data, dict):
        drops.add("malformed", message.key)
        return None
    return data


class Auth:
    """The run's secret as one member (`me`) holds it: seals what it sends, opens what it receives.

    Each member's key is HMAC(secret, run id, member); a message on key expression E is sealed
    with BLAKE2b keyed with HMAC(member key, E), over body + (signer, sequence number), MAC_SIZE
    bytes long (keyed BLAKE2b is a MAC by design: no length extension, unlike bare SHA-256). A
    receiver takes the signer from the seal and accepts the message only if the MAC holds and the
    signer is the member E names (`ncs/<run>/<member>/…`), or it is a STOP from the launcher or
    from this very process (the waker of a blocked receive). Sequence numbers only grow per
    process, so a receiver drops any message not newer than the last one of its (E, signer):
    a replay, or a copy that came a second way."""

    def __init__(self, secret: bytes, run_id: str, me: str, members: Sequence[str] = MEMBERS) -> None:
        if len(secret) < 16:
            raise TransportError(f"{me}: no secret for run {run_id!r}: set {SECRET_ENV} (hex) or give --secret-file, "
                                 "with the secret of the run's `ncs up`")
        # `members`: every node of the run and the launcher, in one order every member uses (a run of
        # many loops has more: ncs.runtime.roster.Roster.members)
        self.members = tuple(members)
        self.me = self.members.index(me)
        self.login = router_login(secret, run_id)
        self._members = [hmac.digest(secret, f"ncs/{run_id}/{m}".encode(), "sha256") for m in self.members]
        self._macs: dict[tuple[int, str], hashlib.blake2b] = {}
        self._last: dict[tuple[int, str], int] = {}
        self._seq = itertools.count(1)  # next() is atomic: the main and the watchdog thread share it

    def _mac(self, signer: int, key_expr: str, message: bytes | memoryview) -> bytes:
        """The keyed BLAKE2b of (signer, E) over `message`. Each keyed hash is kept and copied per
        message: in a run every seal and open runs with the caches cold, where HMAC-SHA256 (two
        hashes, and its Python wrapper) cost 30-54 µs an open against 5-7 µs hot; in a loop here
        a 300-byte window 1.3 µs against 7.2 µs for the HMAC it replaces (tools/bench_up.py
        measures the runs)."""
        keyed = self._macs.get((signer, key_expr))
        if keyed is None:
            key = hmac.digest(self._members[signer], key_expr.encode(), "sha256")
            keyed = hashlib.blake2b(key=key, digest_size=MAC_SIZE)
            if len(self._macs) < _MAX_KEYS:
                self._macs[(signer, key_expr)] = keyed
        mac = keyed.copy()
        mac.update(message)
        return mac.digest()

    def seal(self, key_expr: str, body: bytes) -> bytes:
        message = body + _TRAILER.pack(self.me, next(self._seq))
        return message + self._mac(self.me, key_expr, message)

    def open(self, key_expr: str, payload: bytes, drops: Drops) -> bytes | None:
        """The body of a sealed message, or None (counted in `drops` by reason) if it is not one
        this run's rightful sender made, or not newer than the last one seen."""
        cut = len(payload) - MAC_SIZE
        if cut < _TRAILER.size:
            drops.add("forged", key_expr)
            return None
        signer, seq = _TRAILER.unpack_from(payload, cut - _TRAILER.size)
        if signer >= len(self.members) or not hmac.compare_digest(
                self._mac(signer, key_expr, memoryview(payload)[:cut]), payload[cut:]):
            drops.add("forged", key_expr)
            return None
        body = payload[:cut - _TRAILER.size]
        if not self._may_send(signer, key_expr, body):
            drops.add("forged", key_expr)  # a member speaking for another
            return None
        stream = (signer, key_expr)
        if seq <= self._last.get(stream, 0):
            drops.add("replayed", key_expr)
            return None
        if stream in self._last or len(self._last) < _MAX_KEYS:
            self._last[stream] = seq
        return body

    def _may_send(self, signer: int, key_expr: str, body: bytes) -> bool:
        parts = key_expr.split("/")
        if len(parts) > 2 and parts[2] == self.members[signer]:
            return True
        stop = len(body) == codec.HEADER_SIZE and body[1] == codec.STOP
        return stop and signer in (self.me, self.members.index(LAUNCHER))


class SealedPublisher:
    """A publisher whose every message is sealed by `Auth` (callers put bare bodies).

    The lock keeps sequence numbers in the order of the puts when two threads share it (a
    node's main thread and its watchdog both send status)."""

    def __init__(self, pub: zenoh.Publisher, key_expr: str, auth: Auth) -> None:
        self._pub = pub
        self._key_expr = key_expr
        self._auth = auth
        self._lock = threading.Lock()

    def put(self, body: bytes) -> None:
        with self._lock:
            self._pub.put(self._auth.seal(self._key_expr, body))

    def undeclare(self) -> None:
        self._pub.undeclare()


class Message(NamedTuple):
    """An opened message: its key expression, the member it names, its body."""

    key: str
    role: str
    body: bytes


class SealedFifo:
    """A FIFO subscriber that hands on only messages `Auth` opened; the rest are counted and dropped."""

    def __init__(self, sub: zenoh.Subscriber, auth: Auth, drops: Drops) -> None:
        self._sub = sub
        self._auth = auth
        self._drops = drops

    def _opened(self, sample: zenoh.Sample) -> Message | None:
        key_expr = str(sample.key_expr)
        body = self._auth.open(key_expr, sample.payload.to_bytes(), self._drops)
        if body is None:
            return None
        return Message(key_expr, key_expr.split("/")[2], body)

    def recv(self) -> Message:
        while True:
            message = self._opened(self._sub.recv())
            if message is not None:
                return message

    def try_recv(self) -> Message | None:
        """The next opened message if one is in, else None (forged ones are skipped, not waited for)."""
        while (sample := self._sub.try_recv()) is not None:
            message = self._opened(sample)
            if message is not None:
                return message
        return None

    def undeclare(self) -> None:
        self._sub.undeclare()


class Stopped(Exception):
    """The launcher (or a signal) asked this process to stop."""


class Drops:
    """Messages dropped on the way in, by reason and by key expression: never a crash, always counted.

    Reasons: forged (no valid seal of the member its key names), replayed (a sealed message not
    newer than one already seen), foreign (another run's tag), malformed (did not decode), stale
    (frames of ticks already taken), gap (frames of ticks beyond the next one expected)."""

    REASONS = ("forged", "replayed", "foreign", "malformed", "stale", "gap")
    MAX_KEYS = 64  # key expressions counted one by one; an intruder's further ones share one line
    OTHER_KEYS = "(other keys)"

    def __init__(self) -> None:
        self.by_key: dict[str, dict[str, int]] = {}

    def add(self, reason: str, key_expr: str, count: int = 1) -> None:
        if key_expr not in self.by_key and len(self.by_key) >= self.MAX_KEYS:
            key_expr = self.OTHER_KEYS
        counts = self.by_key.setdefault(key_expr, {})
        counts[reason] = counts.get(reason, 0) + count

    def as_dict(self) -> dict[str, int]:
        """Totals by reason (every reason, zeros included)."""
        return {r: sum(c.get(r, 0) for c in self.by_key.values()) for r in self.REASONS}


def accepted(payload: bytes, tag: int, drops: Drops, key_expr: str,
             kind: int | None = None) -> list[tuple[int, object, float]]:
    """The frames of an opened message of this run (of `kind`, if given); none, counted in `drops`,
    for another run's message or a malformed one. A STOP message raises Stopped."""
    try:
        message_kind, message_tag, _ = codec.header(payload)
        if message_tag != tag:
            drops.add("foreign", key_expr)
            return []
        if message_kind == codec.STOP:
            raise Stopped()
        return codec.decode_bundle(payload, kind)[1]
    except codec.MalformedMessage:
        drops.add("malformed", key_expr)
        return []


def in_sequence(entries: list[tuple[int, object, float]], expected: int, drops: Drops,
                key_expr: str) -> list[tuple[int, object, float]]:
    """The entries that continue a producer's ticks from `expected` on, one by one; the others
    (ticks already taken, or beyond the next one) are dropped and counted, never fatal."""
    kept = []
    for entry in entries:
        if entry[0] == expected:
            kept.append(entry)
            expected += 1
        else:
            drops.add("stale" if entry[0] < expected else "gap", key_expr)
    return kept


class Inbox:
    """The frames of one producer, read in tick order by a blocking, pull-style receive.

    A message is a window of the producer's frames, in tick order. A blocking `recv()` has no timeout;
    a reader is woken for shutdown by a STOP message on the same key (from the launcher, or from
    its own process on a signal)."""

    def __init__(self, session: zenoh.Session, run_id: str, producer: str, drops: Drops, auth: Auth,
                 topic: str = "frame", kind: str | None = None) -> None:
        """`producer`'s frames on its key `topic`, of role `kind`'s frame type (default: the producer's own)."""
        self.producer = producer
        self.key = key(run_id, producer, topic)
        self._sub = fifo_subscriber(session, self.key)
        self._recv = self._sub.recv
        self._tag = codec.run_tag(run_id)
        self._kind = codec.KIND_OF_ROLE[kind or producer]
        self._drops = drops
        self._auth = auth
        self._queue: deque[tuple[int, object, float]] = deque()
        self.window: codec.Window = (-1, ())  # the producer's latest promise (see codec.encode_window)

    def _take(self, payload: bytes) -> None:
        body = self._auth.open(self.key, payload, self._drops)
        if body is None:
            return
        try:
            message_kind, message_tag, _ = codec.header(body)
            if message_kind != codec.WINDOW or message_tag != self._tag:
                self._queue.extend(accepted(body, self._tag, self._drops, self.key, self._kind))
                return
            _, frames, window = codec.decode_frames(body, self._kind)
        except codec.MalformedMessage:
            self._drops.add("malformed", self.key)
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
