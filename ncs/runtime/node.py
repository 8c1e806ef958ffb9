"""One role as its own process over Zenoh (`ncs role`): the same step code as `ncs sim`.

A node's life: open a client session to the run's router, declare its publishers, inboxes and
liveliness token, say "ready", wait for "go", run every tick as soon as its inputs of that tick
are in (null-message dataflow, `ncs.roles.dataflow`), say "done", and close only when the launcher
says "bye" (closing right after the last put can lose it). What a node runs between go and done
is its loop: a role's (`RoleLoop`, here) or the recorder's (`ncs.runtime.recorder`).

A watchdog thread beside the loop publishes a heartbeat (tick, and which input the loop waits
for) that the launcher uses for progress and stall reports; it also turns SIGTERM (and Ctrl-C
for a standalone node) into a STOP the blocked receive sees, since a blocking receive does not
return to Python for a signal.
"""

from __future__ import annotations

import gc
import os
import select
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, TypeVar

from ncs.errors import INTERRUPTED, RunError
from ncs.numeric.ticks import in_ticks
from ncs.plants.model import loop_designs
from ncs.roles.dataflow import EMPTY, EVENTS
from ncs.roles.frames import HoldFrame
from ncs.roles.promises import BLOCKED
from ncs.roles.sensor import SensorRole
from ncs.runtime import clock as clocks
from ncs.runtime import placement
from ncs.runtime.protocol import Bye, Command, Go, State, Status, Stop, read_command
from ncs.runtime.roster import NETWORK, RECORDER, Edge, Roster, make_role, parse_member, scenario_hash
from ncs.runtime.timing import HEARTBEAT, JOIN_TIMEOUT, ORPHAN_CLOSE, POLL, STOP_REASON_WAIT
from ncs.scheme.design import Design
from ncs.transport import codec
from ncs.transport import zenoh as zt

if TYPE_CHECKING:
    from ncs.runtime.recorder import RecorderLoop

LOG_BATCH = 64  # ticks per log message to the recorder
MISSING = object()  # an input of a tick neither received nor promised yet
# the pid of the launcher that started a managed node: the node ends when that is no longer its
# parent (a launcher ended by SIGKILL stops no one), instead of retrying a dead router for seconds
LAUNCHER_PID_ENV = "NCS_LAUNCHER_PID"
PR_SET_PDEATHSIG = 1  # prctl(2)
WARNING = ": warning: "  # in a line of a node's stderr: `ncs up` repeats it after the summary


@dataclass(frozen=True)
class NodeOptions:
    run_id: str
    connect: tuple[str, ...]
    managed: bool = False  # started by `ncs up`: Ctrl-C is the launcher's, and the node dies with it
    join_timeout: float = JOIN_TIMEOUT  # s to wait for the rest of the run at start and for "bye" at the end
    listen: tuple[str, ...] = ()  # own endpoints for direct links (makes the node a Zenoh peer)
    peers: tuple[str, ...] = ()  # other nodes' endpoints to link to directly (see ncs.runtime.launcher, mesh)
    secret: bytes = field(default=b"", repr=False)  # the run's secret (zt.Auth): never on a command line
    cpus: frozenset[int] = frozenset()  # where the node runs once it is up (ncs.runtime.placement); empty: anywhere


def dies_with_launcher() -> Callable[[], None] | None:
    """What the launcher runs in each managed node's process between fork and exec (Linux; None
    elsewhere): the kernel kills the node when the launcher's spawning thread ends (PR_SET_PDEATHSIG),
    from before the interpreter starts, so a launcher killed while its nodes start and import (seconds
    on a loaded host) takes them with it. The node's orphan guard, once it runs, sets this back to 0
    and stops the node gracefully instead (a recording is then finished, not cut)."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes

    prctl = ctypes.CDLL(None, use_errno=True).prctl  # looked up here: the child only calls it
    launcher = os.getpid()

    def in_child() -> None:
        prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != launcher:  # the launcher died between fork and the call
            os._exit(INTERRUPTED)

    return in_child


def _keep_on_launcher_death() -> None:
    """The orphan guard's side of `dies_with_launcher`: from now on the node ends itself."""
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, 0)


CommandT = TypeVar("CommandT", Go, Bye)


class Loop(Protocol):
    """What a node runs between go and done; it declares what it reads and writes when built."""

    tick: int  # last tick completed, for heartbeats
    waiting: tuple[str, int] | None  # (producer, tick) the loop is blocked on, for stall reports

    def run(self, go: Go) -> dict[str, Any]:
        """Every tick of the run, as `go` says; what to add to "done"."""
        ...


class Node:
    """One node's life cycle: session, handshake, heartbeats and stop, around its loop."""

    def __init__(self, name: str, design: Design, scenario_text: str, options: NodeOptions) -> None:
        self.roster = Roster.of(design.scenario)
        if name not in self.roster.members:
            raise RunError(f"unknown role {name!r}; the roles are {', '.join(self.roster.members)}")
        self.name = name
        self.design = design
        self.scenario = design.scenario
        self.text = scenario_text
        self.options = options
        self.run_id = zt.check_run_id(options.run_id)
        self.tag = codec.run_tag(options.run_id)
        self.drops = zt.Drops()
        self.loop: Loop | None = None
        self._recorder: RecorderLoop | None = None  # the loop, when it is the recorder's
        self.state: State = "starting"
        self.stop_requested = threading.Event()
        self.orphaned = threading.Event()  # a managed node's launcher is gone: no go, bye or stop will come
        self._launcher = int(os.environ.get(LAUNCHER_PID_ENV) or os.getppid())
        self._opened: zt.RunSession | None = None  # the session, once open (for the guard's thread)
        self.stop_reason = ""  # what the launcher's Stop said, once one came

    def run(self) -> None:
        """The whole life of the node; raises Stopped or RunError, always closes the session."""
        opts = self.options
        connect = [*opts.connect, *opts.peers]
        what = f"role {self.name}: cannot reach the run's router at {', '.join(opts.connect)}"
        if opts.peers:
            what += f" or its peers at {', '.join(opts.peers)}"
        # a peer with a listener takes frames straight from its neighbours; a client, through the router
        mode = "peer" if opts.listen else "client"
        auth = zt.Auth(opts.secret, self.run_id, self.name, (*self.roster.members, zt.LAUNCHER))
        with self._orphan_guard(), zt.run_session(zt.config(mode, list(opts.listen), connect), what, auth) as link:
            self._link = self._opened = link
            try:
                self._status = link.publisher(zt.key(self.run_id, self.name, "status"))
                self._ctl = link.fifo(zt.ctl_key(self.run_id), self.drops)
                self.loop = self._make_loop(link)
                # then the watchdog's heartbeats follow at once: they prove the token's owner still here
                link.token(zt.key(self.run_id, self.name, "alive"))
                with self._watchdog():
                    go = self._handshake()
                    self.state = "running"
                    # the heap built so far (imports, spec, session) lives as long as the node: a role
                    # holds its frames in queues for a while, which sets off full collections of the
                    # cyclic GC, and those would scan all of it again and again (-15 % CPU a tick)
                    gc.freeze()
                    cpu = time.process_time()  # every thread of the process, Zenoh's included
                    result = self.loop.run(go)
                    self.state = "done"
                    self._send_status(cpu_s=time.process_time() - cpu, **result)
                    self._wait_for(Bye)
            except zt.Stopped:
                self.state = "stopped"
                raise
            except Exception as exc:
                self.state = "error"
                try:
                    # a RunError's message says it all; anything else, its type too (its traceback: stderr)
                    self._send_status(error=str(exc) if isinstance(exc, RunError) else f"{type(exc).__name__}: {exc}",
                                      explained=isinstance(exc, RunError))
                except Exception:  # noqa: BLE001, S110 - the session may be what failed; the exit code and stderr still tell
                    pass
                raise
            finally:
                if self._recorder is not None:
                    self._recorder.abandon(f"not started: the node ended before go ({self.state})")
        if link.close_error is not None:  # the node did its part; a close that failed changes nothing of it
            print(f"role {self.name}{WARNING}its session did not close cleanly ({link.close_error})", file=sys.stderr)

    def _make_loop(self, link: zt.RunSession) -> Loop:
        if self.name == RECORDER:
            # imported here: the recorder's summary, MCAP and live-server code is the recorder's
            # alone, and each role's process saves the time of importing it at start
            from ncs.runtime.recorder import RecorderLoop

            self._recorder = RecorderLoop(self.design, self.text, link, self.run_id, self.drops, self.why_stopped)
            return self._recorder
        if self.name == NETWORK:
            return NetworkLoop(self.design, self.roster, link, self.run_id, self.drops)
        loop = parse_member(self.name)[1]
        design = self.design if loop is None else loop_designs(self.design)[loop]
        return RoleLoop(self.name, design, link, self.run_id, self.drops, self.roster)

    @contextmanager
    def _orphan_guard(self) -> Iterator[None]:
        """For a managed node, a thread that ends the node once its launcher is gone, from the
        start on: a peer still opening its links would otherwise retry them for CONNECT_TIMEOUT."""
        if not self.options.managed:
            yield
            return
        _keep_on_launcher_death()
        ended = threading.Event()
        guard = threading.Thread(target=self._guard, args=(ended,), name="ncs-orphan-guard", daemon=True)
        guard.start()
        try:
            yield
        finally:
            ended.set()
            guard.join(timeout=1.0)

    def _guard(self, ended: threading.Event) -> None:
        while not ended.wait(HEARTBEAT):
            if os.getppid() == self._launcher:
                continue
            self.orphaned.set()
            if self._opened is None:  # the session is still opening: nothing to close yet
                os._exit(INTERRUPTED)
            self.stop_requested.set()
            try:
                self._opened.wake(self.tag)
            except Exception:  # noqa: BLE001, S110 - the session closed meanwhile: the node is ending anyway
                pass
            # a session whose every link died can hang in an undeclare (Zenoh's one runtime thread
            # blocked; seen once when all of a run's processes got SIGTERM at once): nobody is
            # left to wait for this node, so it ends regardless
            if not ended.wait(ORPHAN_CLOSE):
                os._exit(INTERRUPTED)
            return

    @contextmanager
    def _watchdog(self) -> Iterator[None]:
        """The watchdog thread, for as long as the loop runs; signals reach it through a pipe
        (only the main thread may set that up)."""
        wake_r, wake_w = os.pipe()
        os.set_blocking(wake_w, False)
        previous = signal.set_wakeup_fd(wake_w, warn_on_full_buffer=False)
        watchdog = threading.Thread(target=self._watch, args=(wake_r,), name="ncs-watchdog", daemon=True)
        watchdog.start()
        try:
            yield
        finally:
            self.stop_requested.set()
            os.write(wake_w, b"\0")
            watchdog.join(timeout=1.0)
            signal.set_wakeup_fd(previous)
            os.close(wake_r)
            os.close(wake_w)

    def _send_status(self, **extra: Any) -> None:
        """This node's status now; `extra`, the fields of a ready, done or error status (protocol.Status)."""
        tick, waiting = (self.loop.tick, self.loop.waiting) if self.loop is not None else (-1, None)
        status = Status(state=self.state, tick=tick, waiting=waiting, pid=os.getpid(),
                        drops=self.drops.as_dict(), drops_by_key=self.drops.by_key,
                        # the launcher's go waits for it with --wait-viewer
                        viewer=self._recorder is not None and self._recorder.viewer.here, **extra)
        zt.put_json(self._status, status.message())

    def _poll_ctl(self) -> Command | None:
        message = self._ctl.try_recv()
        if message is None:
            return None
        data = zt.read_json(message, self.drops)
        if data is None:
            return None
        run, command = read_command(data)
        if run != self.run_id:
            self.drops.add("foreign", message.key)
            return None
        if command is None:
            self.drops.add("malformed", message.key)
        if isinstance(command, Stop):
            self.stop_reason = command.reason or self.stop_reason
            raise zt.Stopped()
        return command

    def why_stopped(self) -> str | None:
        """The reason the launcher's Stop gave, read from the control key if it has not been yet: at
        the end only (a Stop on a data key can come before the one on the control key)."""
        deadline = time.monotonic() + STOP_REASON_WAIT
        while not self.stop_reason and time.monotonic() < deadline:
            try:
                if self._poll_ctl() is None:
                    time.sleep(POLL)
            except zt.Stopped:
                break
        return self.stop_reason or None

    def _wait_for(self, kind: type[CommandT], other: Callable[[Command], None] | None = None) -> CommandT:
        """Poll the control key for a command of `kind` (start and end only: no hot path), within
        join_timeout of the launcher's last word; `other` takes the other commands that come meanwhile."""
        deadline = time.monotonic() + self.options.join_timeout
        while time.monotonic() < deadline:
            if (self.stop_requested.is_set() and self.state != "done") or self.orphaned.is_set():
                raise zt.Stopped()
            command = self._poll_ctl()
            if isinstance(command, kind):
                return command
            if command is not None:
                deadline = time.monotonic() + self.options.join_timeout  # the launcher is still there
                if other is not None:
                    other(command)
            time.sleep(0.002)
        raise RunError(f"role {self.name}: no {kind.__name__.lower()!r} from the launcher of run {self.run_id!r} "
                       f"within {self.options.join_timeout:g} s (is `ncs up` running with this run id?)")

    def _handshake(self) -> Go:
        """Ready once this node's publications have readers and it is placed, then wait for go
        (two steps, no gossip)."""
        self._wait_matched()
        placement.pin(self.options.cpus)
        self._send_status(ready=True, scenario=scenario_hash(self.scenario))
        early = self._recorder.before_go if self._recorder is not None else None
        return self._wait_for(Go, early)

    def _wait_matched(self) -> None:
        """Wait until every reader of this node's frames and logs is subscribed.

        Each reader declares a liveliness token `…/<reader>/reads/<producer>` after its subscriber,
        on the same link, so seeing the token means the subscription is in place: an exact check
        (a publisher's matching status only says "at least one")."""
        import zenoh

        if self.name == RECORDER:
            return
        expected = self.roster.readers(self.name)
        tokens = self._link.session.liveliness().declare_subscriber(
            zt.reads_key(self.run_id, "*", self.name), zenoh.handlers.FifoChannel(64), history=True)
        try:
            seen: set[str] = set()
            deadline = time.monotonic() + self.options.join_timeout
            while not expected <= seen:
                while (sample := tokens.try_recv()) is not None:
                    if sample.kind == zenoh.SampleKind.PUT:
                        seen.add(str(sample.key_expr).split("/")[2])
                if time.monotonic() > deadline:
                    raise RunError(f"role {self.name}: {', '.join(sorted(expected - seen))} not subscribed to its "
                                   f"frames after {self.options.join_timeout:g} s (are they started and connected "
                                   f"to run {self.run_id!r}?)")
                if self.stop_requested.is_set():
                    raise zt.Stopped()
                self._poll_ctl()
                time.sleep(0.002)
        finally:
            tokens.undeclare()

    def _watch(self, wake: int) -> None:
        """Heartbeats; SIGTERM (and Ctrl-C when standalone) become a STOP (a dead launcher: `_guard`)."""
        while True:
            ready, _, _ = select.select([wake], [], [], HEARTBEAT)
            if self.stop_requested.is_set():
                return
            if ready:
                self.stop_requested.set()
                self._link.wake(self.tag)
                return
            if self.state in ("starting", "running"):  # while starting too: the launcher sees who joined
                self._send_status()


class _Input:
    """One input of a role: the producer's frame of each tick, received, or promised empty by its
    latest window (docs/distributed.md, "Windows")."""

    def __init__(self, src: str, lag: int, inbox: zt.Inbox, drops: zt.Drops,
                 resolve: Callable[[tuple[int, ...], int], int]) -> None:
        self.src = src
        self.lag = lag
        self.inbox = inbox
        self._drops = drops
        self._empty = EMPTY.get(src)  # None: every frame of this producer is sent
        self._resolve = resolve  # the consumer's reading of a per-mode promise (the channel's)
        self._quiet = -1  # frames not sent through this tick are empty
        self._read: tuple[int, codec.Window] | None = None  # (tick, window) _quiet was last worked out for

    def get(self, tick: int) -> object:
        """The producer's frame of `tick` if it is here or promised empty, else MISSING."""
        queue = self.inbox.queue
        if queue:  # the common cases first, as _here decides them: the frame is next, or promised empty
            if queue[0][0] == tick:
                return queue.popleft()[1]
        elif tick <= self._quiet:
            return self._empty
        frame = self._here(tick)
        if frame is MISSING:
            self.inbox.poll()
            frame = self._here(tick)
        return frame

    def wait(self, tick: int) -> object:
        """The producer's frame of `tick`, blocking until a message brings it or its promise."""
        while (frame := self._here(tick)) is MISSING:
            self.inbox.wait()
        return frame

    def _here(self, tick: int) -> object:
        queue = self.inbox.queue
        while queue:
            got, frame, _ = queue[0]
            if got == tick:
                queue.popleft()
                return frame
            if got > tick:
                break
            queue.popleft()
            self._drops.add("stale", self.inbox.key)
        if self._empty is None:
            if queue:
                raise RunError(f"the {self.src}'s frame of tick {queue[0][0]} came while waiting for tick {tick}: "
                               "frames were lost in transport")
            return MISSING
        if tick > self._quiet and (tick, self.inbox.window) != self._read:
            # once per window and tick: until another message comes or the consumer steps, the answer stays
            self._read = (tick, self.inbox.window)
            through, promise = self._read[1]
            resolved = self._resolve(promise, BLOCKED) if promise else -1
            self._quiet = max(self._quiet, through, resolved)
        return self._empty if tick <= self._quiet else MISSING


class RoleLoop:
    """A role's ticks: its inputs of each tick from their inboxes, one step, its frame out to the
    roles downstream and to the recorder (in log batches).

    In virtual time a role computes every tick it can, and publishes one window (its frames so
    far and its promise, see ncs.roles.promises) only when it must wait for an input: a window
    then spans as many ticks as the promises let the cycle run ahead (two without them). In real
    time it publishes every tick at once."""

    def __init__(self, name: str, design: Design, link: zt.RunSession, run_id: str, drops: zt.Drops,
                 roster: Roster) -> None:
        """Node `name` of `roster` (a role, or loop i's role.i with `design` its loop's)."""
        self.name = name
        self.kind = parse_member(name)[0]  # the role it runs
        self.design = design
        self.scenario = design.scenario
        self.tag = codec.run_tag(run_id)
        self.tick = -1
        self.waiting: tuple[str, int] | None = None
        self.role = make_role(self.kind, design)
        self._frame_pub = link.publisher(zt.key(run_id, name, "frame"))
        self._log_pub = link.publisher(zt.key(run_id, name, "log"))
        resolve = self.role.quiet_through  # how this role reads a producer's promise (the role says)
        self.inputs = _inputs(name, roster, link, run_id, drops, lambda edge: resolve)
        # a shared network's holds (ncs.roles.network), applied before the sensor's step that reads them
        self._hold = self.role.hold if isinstance(self.role, SensorRole) and roster.shared else None

    def run(self, go: Go) -> dict[str, Any]:
        sc = self.scenario
        dt, ticks, tag, t0 = sc.dt, sc.ticks, self.tag, go.t0
        kind = codec.KIND_OF_ROLE[self.kind]
        step, put, log_put = self.role.step, self._frame_pub.put, self._log_pub.put
        promises = None if t0 is not None else self.role.promises()  # in real time every tick goes out at once
        # the plant heads the loop: holding it holds everyone. Paced, logs go out every 50 ms of
        # wall time, so a live view moves smoothly rather than a batch at a time
        paced = go.pace is not None and self.kind == "plant"
        clock = clocks.for_run(dt, t0 is not None, go.pace if paced else None, t0)
        log_batch = LOG_BATCH if go.pace is None else max(1, min(LOG_BATCH, in_ticks(0.05 * go.pace, dt, "down")))
        events = EVENTS.get(self.kind)  # the field a frame must carry to be sent (None: always sent)
        # frames are kept as they are and encoded a batch at a time, the window's and the log's apart
        log: list[codec.Entry] = []
        out: list[codec.Entry] = []
        flushed = -1
        windows = 0
        now = time.time

        def send_log() -> None:
            nonlocal log
            log_put(codec.encode_bundle(tag, kind, log))
            log = []

        def flush(last: int) -> None:
            """The window through `last`, then the log batch once it is full: the roles downstream wait
            for the window alone, and the log's encoding and put overlap with their work."""
            nonlocal out, flushed, windows
            if last > flushed:
                put(codec.encode_window(tag, kind, out, last, promises.promise(last) if promises is not None else ()))
                out, flushed = [], last
                windows += 1
            if len(log) >= log_batch:
                send_log()

        sources = [(inp, inp.src, inp.lag, inp.get) for inp in self.inputs]
        hold = self._hold
        clock.start()
        try:
            for k in range(ticks):
                inputs: dict[str, object] = {}
                for inp, src, lag, get in sources:
                    if k < lag:
                        inputs[src] = None
                        continue
                    frame = get(k - lag)
                    if frame is MISSING:
                        flush(k - 1)  # all this role can compute is out before it waits: no deadlock
                        self.waiting = (inp.inbox.producer, k - lag)
                        frame = inp.wait(k - lag)
                        self.waiting = None
                    inputs[src] = frame
                if hold is not None and (held := inputs["hold"]) is not None:
                    for h in held.holds:  # type: ignore[attr-defined]  # a HoldFrame
                        hold(*h)
                clock.step(k)
                frame = step(k, inputs)
                if promises is not None:
                    promises.check(k, frame)
                entry = (k, frame, now())
                if events is None or getattr(frame, events):
                    out.append(entry)
                log.append(entry)
                self.tick = k
                if t0 is not None:
                    flush(k)
                elif paced and len(log) == log_batch:  # the paced plant may not wait for a window
                    send_log()
            flush(ticks - 1)
        finally:
            if log:
                send_log()
            self.role.close()
        return {"windows": windows}


def _inputs(name: str, roster: Roster, link: zt.RunSession, run_id: str, drops: zt.Drops,
            resolve: Callable[[Edge], Callable[[tuple[int, ...], int], int]]) -> list[_Input]:
    """Node `name`'s inputs, subscribed, each with its reading of a sensor's promise (`resolve`)."""
    inputs = []
    for edge in roster.inputs(name):
        inbox = link.inbox(run_id, edge.producer, drops, edge.topic, edge.kind)
        inputs.append(_Input(edge.kind, edge.lag, inbox, drops, resolve(edge)))
        link.waker(inbox.key)
        link.token(zt.reads_key(run_id, name, edge.producer))  # after the subscriber: see Node._wait_matched
    return inputs


class NetworkLoop:
    """The shared network's ticks (`ncs up` of many loops): at tick k every loop's sensor frame (or
    its promise, read with what the queue has decided: `NetworkRole.quiet_through`), one step of
    the network role as `ncs sim` steps it, and loop i's deliveries due at k + 1 out on `frame.i`,
    its holds on `hold.i`. Like a role, it publishes a window of every loop's frames only when it
    must wait for a sensor; it logs nothing (the recorder replays the network from the sensors)."""

    def __init__(self, design: Design, roster: Roster, link: zt.RunSession, run_id: str, drops: zt.Drops) -> None:
        from ncs.network import fixed_point
        from ncs.roles.network import shared_role
        from ncs.runtime.local import loops_of

        sc = self.scenario = design.scenario
        self.tag = codec.run_tag(run_id)
        self.tick = -1
        self.waiting: tuple[str, int] | None = None
        loops = loops_of(design)
        designs = loops.designs
        self.role = shared_role(sc.network, designs, loops.bounds,
                                fixed_point.model(sc.network, len(designs), sc.dt, sc.seed))
        self._out = [(link.publisher(zt.key(run_id, NETWORK, f"{topic}.{i}")), codec.KIND_OF_ROLE[kind])
                     for i in range(len(designs)) for topic, kind in (("frame", "channel"), ("hold", "hold"))]
        most = [d.scenario.max_delay_ticks for d in designs]

        def resolve(edge: Edge) -> Callable[[tuple[int, ...], int], int]:
            loop = parse_member(edge.producer)[1]
            assert loop is not None
            return lambda promise, blocked: self.role.quiet_through(loop, promise, blocked, most[loop])

        self.inputs = _inputs(NETWORK, roster, link, run_id, drops, resolve)

    def run(self, go: Go) -> dict[str, Any]:
        if go.t0 is not None:
            raise RunError('network: clock.mode = "realtime" with many loops is not run by ncs up yet')
        tag, role, now = self.tag, self.role, time.time
        out: list[list[codec.Entry]] = [[] for _ in self._out]  # per key, its frames since the last window
        flushed, windows = -1, 0

        def flush(last: int) -> None:
            nonlocal flushed, windows
            if last > flushed:
                for (pub, kind), entries in zip(self._out, out):
                    pub.put(codec.encode_window(tag, kind, entries, last, ()))
                    entries.clear()
                flushed = last
                windows += 1

        for k in range(self.scenario.ticks):
            sensors = []
            for inp in self.inputs:
                frame = inp.get(k)
                if frame is MISSING:
                    flush(k - 1)
                    self.waiting = (inp.inbox.producer, k)
                    frame = inp.wait(k)
                    self.waiting = None
                sensors.append(frame)
            delivered, holds = role.step(k, sensors)  # type: ignore[arg-type]  # the sensors' frames
            wall = now()
            for i, (channel, held) in enumerate(zip(delivered, holds)):
                role.ports[i].due.clear()  # what a monitor would read: none here
                if channel.deliveries:
                    out[2 * i].append((k, channel, wall))
                if held:
                    out[2 * i + 1].append((k, HoldFrame(tuple((h.slot, h.sent, h.until) for h in held)), wall))
            self.tick = k
        flush(self.scenario.ticks - 1)
        return {"windows": windows}


def run_node(name: str, design: Design, scenario_text: str, options: NodeOptions) -> int:
    """`ncs role`: run one node; the exit code says how it ended (0 done, 130 stopped before the end)."""
    if options.managed:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the launcher owns Ctrl-C and stops us itself
    else:
        signal.signal(signal.SIGINT, lambda *_: None)  # wakes the watchdog through the wakeup fd
    signal.signal(signal.SIGTERM, lambda *_: None)
    try:
        Node(name, design, scenario_text, options).run()
    except zt.Stopped:
        return INTERRUPTED
    return 0
