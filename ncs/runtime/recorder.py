"""The recorder node of `ncs up`: every role's log batches in, the run's summary out.

It runs the same `Monitor` and `run_summary` as `ncs sim` over the frames the roles logged, so a
distributed run prints the same summary, checks and digest; it writes the MCAP file when the
scenario asks for one, and in real time adds what the wall clock saw (`ncs.verdict.wallclock`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterator
from typing import Any, cast

from ncs.errors import RunError
from ncs.record.live import Viewer
from ncs.record.wsserver import serve
from ncs.roles.dataflow import ORDER
from ncs.roles.frames import ChannelFrame, ControllerFrame, SensorFrame
from ncs.runtime.protocol import Command, Go, Serve
from ncs.runtime.roster import RECORDER, Roster, member
from ncs.scenario import Scenario
from ncs.scheme.design import Design
from ncs.transport import codec
from ncs.transport import zenoh as zt
from ncs.transport.codec import Entry
from ncs.verdict.monitor import Monitor
from ncs.verdict.report import loops_summary, note_missed, run_summary, shared_summary, with_realtime
from ncs.verdict.wallclock import RealtimeStats


class RecorderLoop:
    """The recorder's ticks, once subscribed (in __init__) to every role's log batches."""

    def __init__(self, design: Design, text: str, link: zt.RunSession, run_id: str, drops: zt.Drops,
                 why_stopped: Callable[[], str | None] = lambda: None) -> None:
        self.design = design
        self._why_stopped = why_stopped  # the launcher's reason, for a run stopped before its last tick
        self.text = text
        self.tag = codec.run_tag(run_id)
        self.drops = drops
        self.tick = -1  # last tick completed
        self.waiting: tuple[str, int] | None = None  # (role, tick) whose log the loop is blocked on
        self.roster = Roster.of(design.scenario)
        self._producers = [m for m in self.roster.members if self.roster.logs(m)]  # the nodes that log
        self._due = dict.fromkeys(self._producers, 0)  # each node's next tick to queue
        self.viewer = Viewer()
        self._served: tuple[Any, Any] | None = None  # (MCAP recorder, live server), started before go by "serve"
        self._logs = link.fifo(zt.key(run_id, "*", "log"), drops)
        link.waker(zt.key(run_id, RECORDER, "log"))
        for name in self._producers:
            link.token(zt.reads_key(run_id, RECORDER, name))

    def before_go(self, command: Command) -> None:
        """The launcher's Serve (`ncs up --wait-viewer`): serve the run's channels now, so a viewer
        can subscribe before go; `viewer` says when one has."""
        if isinstance(command, Serve) and self._served is None:
            self._served = self._serve(None, command.live)

    def abandon(self, reason: str) -> None:
        """The node ends before go: finish the file and stop the server "serve" started."""
        if self._served is not None:
            mcap, server = self._served
            self._served = None
            server.stop()
            if mcap is not None:
                mcap.close(reason)

    def _serve(self, t0: float | None, live: tuple[str, int] | None) -> tuple[Any, Any]:
        """The MCAP writer (None if neither a file nor a live view is asked for) and the live server."""
        sc = self.design.scenario
        # realtime: tick k is due at t0 + k dt on the wall clock, which is its log time
        mcap = open_mcap_recorder(sc, self.design, self.text, t0, live=live is not None)
        if live is None:
            return mcap, None
        try:
            return mcap, serve(mcap, live[1], live[0], self.viewer)
        except ValueError:
            mcap.close("not started: the live server could not start")
            raise

    def _ticks(self, ticks: int) -> Iterator[tuple[int, tuple[Entry, ...]]]:
        """Every tick's log entries, one per node that logs (in `_producers` order), in tick order;
        `tick` counts a tick done once the caller has taken it."""
        queues: dict[str, deque[Entry]] = {name: deque() for name in self._producers}
        recv = self._logs.recv
        k = 0
        while k < ticks:
            for name, queue in queues.items():
                while not queue:
                    self.waiting = (name, k)
                    self._take_log(recv(), queues)
            self.waiting = None
            # every queue holds consecutive ticks from k: the ticks all of them hold, in one go
            n = min(map(len, queues.values()))
            for entries in zip(*([queue.popleft() for _ in range(n)] for queue in queues.values())):
                yield k, entries
                self.tick = k
                k += 1

    def run(self, go: Go) -> dict[str, Any]:
        """Every tick's frames, in tick order, through the monitor (and the MCAP writer, and the
        live server); the summary."""
        if self.roster.loops:
            return self._run_loops(go)
        sc, t0 = self.design.scenario, go.t0
        mcap, server = self._served or self._serve(t0, go.live)
        self._served = None  # this run's now: it finishes them
        monitor = Monitor(self.design, on_violation=None if mcap is None else mcap.violation)
        clock = RealtimeStats(sc, t0) if t0 is not None else None
        try:
            for k, entries in self._ticks(sc.ticks):
                frames = dict(zip(ORDER, [e[1] for e in entries]))
                walls = dict(zip(ORDER, [e[2] for e in entries])) if clock is not None else None
                monitor.observe(k, frames)
                if mcap is not None:
                    mcap.observe(k, frames, walls)
                if clock is not None and walls is not None:
                    clock.observe(k, frames, walls)
            realtime = clock.summary() if clock is not None else None
            if mcap is not None and realtime is not None:
                note_missed(realtime, mcap.missed)
        finally:
            if mcap is not None:
                done = self.tick + 1
                why = self._why_stopped() if done < sc.ticks else None
                mcap.close(None if why is None else f"{why} at tick {done}")
            if server is not None:
                server.stop()
        summary = run_summary(self.design, monitor)
        if realtime is not None:
            summary = with_realtime(summary, realtime)
        recording = None if mcap is None or mcap.path is None else str(mcap.path)  # live alone writes no file
        return {"summary": summary.to_dict(), "recording": recording}  # JSON: to the launcher

    def _run_loops(self, go: Go) -> dict[str, Any]:
        """Many loops (ncs.runtime.roster.Roster): each loop's frames through its monitor, and with a
        shared network its replay from the sensors' frames, as `ncs sim` steps it; the summary of
        `ncs sim`. A controller that received other packets than the replay delivered fails the run.
        (Recording many loops under ncs up is refused before the run starts: ncs.api.up.)"""
        from ncs.network import fixed_point
        from ncs.roles.network import shared_role
        from ncs.runtime.local import loops_of

        sc, roster = self.design.scenario, self.roster
        loops_run = loops_of(self.design)
        designs, bounds = loops_run.designs, loops_run.bounds
        network = shared_role(sc.network, designs, bounds, fixed_point.model(sc.network, len(designs), sc.dt, sc.seed)
                              ) if roster.shared else None
        monitors = [Monitor(d) for d in designs] if network is None else \
            [Monitor(d, network=port) for d, port in zip(designs, network.ports)]
        roles = roster.loop_roles()
        at = {name: n for n, name in enumerate(self._producers)}
        columns = [[at[member(r, i)] for r in roles] for i in range(len(designs))]
        before: list[ChannelFrame] = [ChannelFrame(())] * len(designs)  # the replay's deliveries of the last tick
        for k, entries in self._ticks(sc.ticks):
            loops = [dict(zip(roles, (entries[c][1] for c in cols))) for cols in columns]
            if network is not None:
                for i, (frames, sent) in enumerate(zip(loops, before)):
                    received = cast(ControllerFrame, frames["controller"]).received
                    if received != tuple(d.slot for d in sent.deliveries):
                        raise RunError(f"recorder: loop {i}'s controller received channel modes {list(received)} at "
                                       f"tick {k}, where the network's replay delivered {[d.slot for d in sent.deliveries]}")
                before = network.step(k, [cast(SensorFrame, f["sensor"]) for f in loops])[0]
                for frames, channel in zip(loops, before):
                    frames["channel"] = channel
            for monitor, frames in zip(monitors, loops):
                monitor.observe(k, frames)
        if network is not None:
            summary = shared_summary(sc, designs, monitors, network, bounds)[1]
        else:
            summary = loops_summary(sc, [run_summary(d, m) for d, m in zip(designs, monitors)], None)
        return {"summary": summary.to_dict(), "recording": None}

    def _take_log(self, message: zt.Message, queues: dict[str, deque[Entry]]) -> None:
        """A role's log batch into its queue, which holds consecutive ticks from the next one due:
        a batch that does not continue it is dropped and counted, never fatal (zt.in_sequence)."""
        entries = zt.accepted(message.body, self.tag, self.drops, message.key)
        queue = queues.get(message.role)
        if queue is None:
            if entries:
                self.drops.add("malformed", message.key)  # frames logged under a name that is no role
            return
        due = self._due[message.role]
        kept = zt.in_sequence(entries, due, self.drops, message.key)
        self._due[message.role] = due + len(kept)
        queue.extend(kept)


def open_mcap_recorder(scenario: Scenario, design: Design, text: str, wall_t0: float | None = None,
                       live: bool = False) -> Any:
    """The MCAP writer of `ncs.record.mcap` when the scenario asks for a recording or the run is
    served live (then perhaps with no file), else None. `wall_t0`: a realtime run's t0."""
    if not scenario.record.mcap and not live:
        return None
    from ncs.record.mcap import Recorder, resolve_path  # lazy: mcap is imported only to record

    path = resolve_path(scenario.record.mcap, scenario.name, scenario.seed) if scenario.record.mcap else None
    return Recorder(path, design, text, wall_t0=wall_t0)
