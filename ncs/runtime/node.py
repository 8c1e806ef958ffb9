"""One role as its own process over Zenoh (`ncs role`): the same step code as `ncs sim`.

A node's life: open a client session to the run's router, declare its publishers, inboxes and
liveliness token, say "ready", wait for "go", run every tick as soon as its inputs of that tick
are in (null-message dataflow, `ncs.roles.dataflow`), say "done", and close only when the launcher
says "bye" (closing right after the last put can lose it). The recorder node reads the other
roles' log batches and runs the same `Monitor` as `ncs sim`.

A watchdog thread beside the loop publishes a heartbeat (tick, and which input the loop waits
for) that the launcher uses for progress and stall reports; it also turns SIGTERM (and Ctrl-C
for a standalone node) into a STOP the blocked receive sees, since a blocking receive does not
return to Python for a signal.
"""

from __future__ import annotations

import os
import select
import signal
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ncs.errors import INTERRUPTED, RunError
from ncs.record.report import run_summary
from ncs.roles.dataflow import INPUTS, ORDER
from ncs.roles.monitor import Monitor
from ncs.runtime.roster import ROLES, make_role, scenario_hash
from ncs.scenario import Scenario
from ncs.scheme.design import Design
from ncs.transport import codec
from ncs.transport import zenoh as zt

if TYPE_CHECKING:
    import zenoh

HEARTBEAT = 0.2  # s between status messages of a running node
LOG_BATCH = 64  # ticks per log message to the recorder
BATCH = 2  # ticks per frame message in virtual time: every cycle of the dataflow has lookahead 2


def batch_phases(inputs: dict[str, dict[str, int]], batch: int) -> dict[str, int]:
    """When each role publishes: after tick k with (k + phase) % batch == 0.

    Each message of a role carries `batch` consecutive frames, which halves the messages per
    tick (the cost of a distributed run is per message). It cannot deadlock when the phases
    follow the lookaheads, phase(consumer) = phase(producer) + L mod batch on every edge, and
    every cycle's lookahead is a multiple of batch: a frame a consumer needs for tick k is then
    always in a bundle its producer could complete without waiting for that consumer's tick k.
    E.g. plant, sensor and channel send ticks (0), (1, 2), (3, 4) …; the controller (0, 1), (2, 3) …"""
    phases = {ORDER[0]: 0}
    edges = [(src, dst, lag) for dst, deps in inputs.items() for src, lag in deps.items()]
    for _ in range(len(inputs)):
        for src, dst, lag in edges:
            if src in phases and dst not in phases:
                phases[dst] = (phases[src] + lag) % batch
    for src, dst, lag in edges:
        if phases[dst] != (phases[src] + lag) % batch:
            raise RunError(f"dataflow: edge {src} -> {dst} (lookahead {lag}) breaks batching by {batch}")
    return {role: (batch - phase) % batch for role, phase in phases.items()}


@dataclass(frozen=True)
class NodeOptions:
    run_id: str
    connect: tuple[str, ...]
    managed: bool = False  # started by `ncs up`: Ctrl-C is the launcher's, and the node dies with it
    join_timeout: float = 10.0  # s to wait for the rest of the run at start and for "bye" at the end
    listen: tuple[str, ...] = ()  # own endpoints for direct links (makes the node a Zenoh peer)
    peers: tuple[str, ...] = ()  # other nodes' endpoints to link to directly (see ncs.runtime.launcher, mesh)


class Node:
    def __init__(self, name: str, design: Design, scenario_text: str, options: NodeOptions) -> None:
        if name not in ROLES:
            raise RunError(f"unknown role {name!r}; the roles are {', '.join(ROLES)}")
        self.name = name
        self.design = design
        self.scenario = design.scenario
        self.text = scenario_text
        self.options = options
        self.run_id = zt.check_run_id(options.run_id)
        self.tag = codec.run_tag(options.run_id)
        self.drops = zt.Drops()
        self.tick = -1  # last tick completed
        self.waiting: tuple[str, int] | None = None  # (producer, tick) the loop is blocked on
        self.state = "starting"
        self.stop_requested = threading.Event()
        self._session: zenoh.Session | None = None
        self._declared: list[Any] = []  # undeclared before close (trap: hang at exit otherwise)
        self._local_stops: list[Any] = []  # session-local publishers that wake this node's receives

    # ---- life cycle -------------------------------------------------------------------------

    def run(self) -> None:
        """The whole life of the node; raises Stopped or RunError, always closes the session."""
        opts = self.options
        connect = [*opts.connect, *opts.peers]
        what = f"role {self.name}: cannot reach the run's router at {', '.join(opts.connect)}"
        if opts.peers:
            what += f" or its peers at {', '.join(opts.peers)}"
        # a peer with a listener takes frames straight from its neighbours; a client, through the router
        mode = "peer" if opts.listen else "client"
        self._session = zt.open_session(zt.config(mode, list(opts.listen), connect), what)
        try:
            self._status = self._declare(zt.publisher(self._session, zt.key(self.run_id, self.name, "status")))
            self._ctl = self._declare(zt.fifo_subscriber(self._session, zt.ctl_key(self.run_id)))
            self._declare(self._session.liveliness().declare_token(zt.key(self.run_id, self.name, "alive")))
            body = self._setup_recorder() if self.name == "recorder" else self._setup_role()
            # signals reach the watchdog through a pipe; only the main thread may set that up
            wake_r, wake_w = os.pipe()
            os.set_blocking(wake_w, False)
            previous = signal.set_wakeup_fd(wake_w, warn_on_full_buffer=False)
            watchdog = threading.Thread(target=self._watch, args=(wake_r,), name="ncs-watchdog", daemon=True)
            watchdog.start()
            try:
                t0 = self._handshake()
                self.state = "running"
                cpu = time.process_time()  # every thread of the process, Zenoh's included
                result = body(t0)
                self.state = "done"
                self._send_status(cpu_s=time.process_time() - cpu, **result)
                self._wait_for("bye")
            finally:
                self.stop_requested.set()
                os.write(wake_w, b"\0")
                watchdog.join(timeout=1.0)
                signal.set_wakeup_fd(previous)
                os.close(wake_r)
                os.close(wake_w)
        except zt.Stopped:
            self.state = "stopped"
            raise
        except Exception as exc:
            self.state = "error"
            try:
                self._send_status(error=f"{type(exc).__name__}: {exc}")
            except Exception:  # noqa: BLE001, S110 - the session may be what failed; the exit code and stderr still tell
                pass
            raise
        finally:
            for entity in reversed(self._declared):
                entity.undeclare()
            self._session.close()

    def _declare(self, entity: Any) -> Any:
        self._declared.append(entity)
        return entity

    def _send_status(self, **extra: Any) -> None:
        data = {"role": self.name, "state": self.state, "tick": self.tick, "waiting": self.waiting,
                "drops": self.drops.as_dict(), "pid": os.getpid(), **extra}
        zt.put_json(self._status, data)

    def _poll_ctl(self) -> dict[str, Any] | None:
        sample = self._ctl.try_recv()
        if sample is None:
            return None
        data = zt.read_json(sample)
        if data is None or data.get("run") != self.run_id:
            self.drops.malformed += data is None
            self.drops.foreign += data is not None
            return None
        if data.get("cmd") == "stop":
            raise zt.Stopped()
        return data

    def _wait_for(self, cmd: str) -> dict[str, Any]:
        """Poll the control key for `cmd` (start and end only: no hot path), within join_timeout."""
        deadline = time.monotonic() + self.options.join_timeout
        while time.monotonic() < deadline:
            if self.stop_requested.is_set() and self.state != "done":
                raise zt.Stopped()
            data = self._poll_ctl()
            if data is not None and data.get("cmd") == cmd:
                return data
            time.sleep(0.002)
        raise RunError(f"role {self.name}: no {cmd!r} from the launcher of run {self.run_id!r} within "
                       f"{self.options.join_timeout:g} s (is `ncs up` running with this run id?)")

    def _handshake(self) -> float | None:
        """Ready once this node's publications have readers, then wait for go (two steps, no gossip)."""
        self._wait_matched()
        self._send_status(ready=True, scenario=scenario_hash(self.scenario))
        return self._wait_for("go").get("t0")

    def _wait_matched(self) -> None:
        """Wait until every reader of this node's frames and logs is subscribed.

        Each reader declares a liveliness token `…/<reader>/reads/<producer>` after its subscriber,
        on the same link, so seeing the token means the subscription is in place: an exact check
        (a publisher's matching status only says "at least one")."""
        import zenoh

        if self.name == "recorder":
            return
        assert self._session is not None
        expected = {c for c, deps in INPUTS.items() if self.name in deps} | {"recorder"}
        tokens = self._session.liveliness().declare_subscriber(
            zt.key(self.run_id, "*", f"reads/{self.name}"), zenoh.handlers.FifoChannel(64), history=True)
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

    def _reads(self, producer: str) -> None:
        """Say, after subscribing, that this node reads `producer` (see _wait_matched)."""
        assert self._session is not None
        self._declare(self._session.liveliness().declare_token(zt.key(self.run_id, self.name, f"reads/{producer}")))

    def _watch(self, wake: int) -> None:
        """Heartbeats; SIGTERM (and Ctrl-C when standalone) and a dead launcher become a STOP."""
        parent = os.getppid()
        while True:
            ready, _, _ = select.select([wake], [], [], HEARTBEAT)
            if self.stop_requested.is_set():
                return
            orphaned = self.options.managed and os.getppid() != parent
            if ready or orphaned:
                self.stop_requested.set()
                for pub in self._local_stops:
                    pub.put(codec.encode_stop(self.tag))
                return
            if self.state == "running":
                self._send_status()

    def _local_stop(self, key_expr: str) -> None:
        import zenoh

        assert self._session is not None
        pub = self._session.declare_publisher(key_expr, allowed_destination=zenoh.Locality.SESSION_LOCAL)
        self._local_stops.append(self._declare(pub))

    # ---- a role: plant, sensor, channel or controller -----------------------------------------

    def _setup_role(self) -> Any:

        assert self._session is not None
        self.role = make_role(self.name, self.design)
        self._frame_pub = self._declare(zt.publisher(self._session, zt.key(self.run_id, self.name, "frame")))
        self._log_pub = self._declare(zt.publisher(self._session, zt.key(self.run_id, self.name, "log")))
        self.inboxes = []
        for src, lag in INPUTS[self.name].items():
            inbox = self._declare(zt.Inbox(self._session, self.run_id, src, self.drops))
            self.inboxes.append((src, lag, inbox))
            self._local_stop(inbox.key)
            self._reads(src)
        return self._run_role

    def _run_role(self, t0: float | None) -> dict[str, Any]:
        sc = self.scenario
        dt, ticks, tag = sc.dt, sc.ticks, self.tag
        step, put, log_put = self.role.step, self._frame_pub.put, self._log_pub.put
        deps = [(src, lag, inbox.next) for src, lag, inbox in self.inboxes]
        # real time publishes every tick at once; virtual time bundles ticks (see batch_phases)
        batch = 1 if t0 is not None else BATCH
        phase = batch_phases(INPUTS, batch)[self.name]
        log: list[tuple[bytes, float]] = []
        out: list[tuple[bytes, float]] = []
        now = time.time
        try:
            for k in range(ticks):
                inputs: dict[str, object] = {}
                for src, lag, recv in deps:
                    if k < lag:
                        inputs[src] = None
                    else:
                        self.waiting = (src, k - lag)
                        inputs[src] = recv(k - lag)
                self.waiting = None
                if t0 is not None:
                    _sleep_until(t0 + k * dt)
                entry = (codec.encode(step(k, inputs), tag, k), now())
                out.append(entry)
                if (k + phase) % batch == 0 or k == ticks - 1:
                    put(codec.encode_bundle(tag, out))
                    out = []
                log.append(entry)
                self.tick = k
                if len(log) == LOG_BATCH:
                    log_put(codec.encode_bundle(tag, log))
                    log = []
        finally:
            if log:
                log_put(codec.encode_bundle(tag, log))
            self.role.close()
        return {}

    # ---- the recorder -------------------------------------------------------------------------

    def _setup_recorder(self) -> Any:
        assert self._session is not None
        self._logs = self._declare(zt.fifo_subscriber(self._session, zt.key(self.run_id, "*", "log")))
        self._local_stop(zt.key(self.run_id, self.name, "log"))
        for role in ORDER:
            self._reads(role)
        return self._run_recorder

    def _run_recorder(self, t0: float | None) -> dict[str, Any]:
        sc = self.scenario
        monitor = Monitor(self.design)
        mcap = open_mcap_recorder(sc, self.design, self.text)
        clock = RealtimeStats(sc, t0) if t0 is not None else None
        queues: dict[str, deque[tuple[int, object, float]]] = {r: deque() for r in ORDER}
        recv = self._logs.recv
        try:
            for k in range(sc.ticks):
                for role, queue in queues.items():
                    while not queue:
                        self.waiting = (role, k)
                        self._take_log(recv(), queues)
                self.waiting = None
                entries = {role: queue.popleft() for role, queue in queues.items()}
                frames = {role: e[1] for role, e in entries.items()}
                if any(e[0] != k for e in entries.values()):
                    raise RunError(f"recorder: log batches out of order at tick {k}: "
                                   + ", ".join(f"{r} {e[0]}" for r, e in entries.items()))
                monitor.observe(k, frames)
                if mcap is not None:
                    mcap.observe(k, frames)
                if clock is not None:
                    clock.observe(k, frames, {role: e[2] for role, e in entries.items()})
                self.tick = k
        finally:
            if mcap is not None:
                mcap.close()
        summary = run_summary(self.design, monitor)
        if clock is not None:
            clock.add_to(summary)
        return {"summary": summary}

    def _take_log(self, sample: zenoh.Sample, queues: dict[str, deque[tuple[int, object, float]]]) -> None:
        entries = zt.accepted(sample.payload.to_bytes(), self.tag, self.drops)
        if not entries:
            return
        role = str(sample.key_expr).split("/")[-2]
        queue = queues.get(role)
        if queue is None:
            self.drops.malformed += 1
            return
        queue.extend(entries)


def _sleep_until(deadline: float) -> None:
    """Real time: wait for the wall clock (time.time, the clock every host of a run can share)."""
    delay = deadline - time.time()
    if delay > 0:
        time.sleep(delay)


class RealtimeStats:
    """Lateness of every role's ticks and the wall-clock delay of every packet, as the nodes saw them.

    Lateness of role r at tick k: its publication time minus t0 + k dt. A packet's delay: the wall
    time the controller published the tick that applied it, minus the wall time the sensor
    published the tick that sent it; compared with gamma."""

    def __init__(self, scenario: Scenario, t0: float) -> None:
        self._t0, self._dt, self._gamma = t0, scenario.dt, scenario.channel.gamma
        self.lateness: list[float] = []
        self.delays: list[float] = []
        self._sent: dict[int, float] = {}

    def observe(self, tick: int, frames: dict[str, object], walls: dict[str, float]) -> None:
        due = self._t0 + tick * self._dt
        self.lateness.extend(w - due for w in walls.values())
        for p in frames["sensor"].packets:  # type: ignore[attr-defined]
            self._sent[p.slot] = walls["sensor"]
        for slot in frames["controller"].received:  # type: ignore[attr-defined]
            self.delays.append(walls["controller"] - self._sent.pop(slot))

    def add_to(self, summary: dict[str, Any]) -> None:
        late = sorted(self.lateness)
        over = sum(d > self._gamma for d in self.delays)
        summary["realtime"] = {
            "lateness_p50": _quantile(late, 0.50), "lateness_p99": _quantile(late, 0.99),
            "lateness_max": late[-1] if late else 0.0,
            "packets": len(self.delays), "delay_max": max(self.delays, default=0.0), "delay_over_gamma": over,
        }
        summary["checks"].append({
            "name": "real time: wall-clock t_c - t_s <= gamma for every delivered packet",
            "ok": over == 0,
            "detail": f"{over} of {len(self.delays)} above; longest {max(self.delays, default=0.0):.6g} s, "
                      f"gamma {self._gamma:g} s"})
        summary["ok"] = all(c["ok"] for c in summary["checks"])


def _quantile(sorted_values: list[float], q: float) -> float:
    if not sorted_values:
        return 0.0
    return sorted_values[min(len(sorted_values) - 1, int(q * len(sorted_values)))]


def open_mcap_recorder(scenario: Scenario, design: Design, text: str) -> Any:
    """The MCAP writer of `ncs.record.mcap` when the scenario asks for a recording, else None."""
    if not scenario.record.mcap:
        return None
    from ncs.record.mcap import Recorder, resolve_path  # lazy: mcap is imported only to record

    return Recorder(resolve_path(scenario.record.mcap, scenario.name, scenario.seed), design, text)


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
