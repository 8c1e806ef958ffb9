"""`ncs sim`: every role of a scenario in this process, over the in-memory transport (many loops:
on one shared network, `simulate_network`).

`simulate` is the one way in for every run of one loop in this process (`ncs.simulate`, and
through it `ncs sim`; the studies), `simulate_network` for a run of many (`ncs.simulate_network`,
`ncs sim` of them). Both set up the recorder and the live server the one way (`recording`), and run
on the run's clock (ncs.runtime.clock): virtual, paced, or, for one loop, realtime as the
scenario's clock.mode says, which then takes real time and reports what the wall clock saw as
`ncs up` does.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from ncs.errors import ScenarioError
from ncs.network import fixed_point
from ncs.network.base import DelayBound
from ncs.plants.disturbance import DISTURBANCES
from ncs.plants.model import loop_designs
from ncs.roles.dataflow import ORDER
from ncs.roles.network import NetworkRole, per_loop, shared_role
from ncs.runtime import clock as clocks
from ncs.runtime.roster import make_role, single_loop
from ncs.runtime.timing import REALTIME_LEAD
from ncs.scenario import Scenario
from ncs.scheme.design import Design
from ncs.transport import memory
from ncs.verdict.monitor import Monitor, ViolationListener
from ncs.verdict.report import loop_bounds, loops_summary, note_missed, run_summary, shared_summary, with_realtime
from ncs.verdict.summary import LoopsSummary, RunSummary
from ncs.verdict.wallclock import RealtimeStats

if TYPE_CHECKING:
    from ncs.record.mcap import LoopsRecorder, Recorder
    from ncs.record.wsserver import LiveServer

Notify = Callable[[str], None]  # told, a line each, what a person running it would want to know
W = TypeVar("W", "Recorder", "LoopsRecorder")  # the writer of one loop's run, or of many loops'


@dataclass
class SimResult:
    design: Design
    monitor: Monitor
    summary: RunSummary
    recording: Path | None = None  # the MCAP file written, if any


def simulate(design: Design, observers: Sequence[memory.Observer] = (),
             on_violation: ViolationListener | None = None, *, record: str | Path | Recorder | None = None,
             text: str | None = None, live: tuple[str, int] | None = None, pace: float | None = None,
             wait_viewer: bool = False, notify: Notify | None = None) -> SimResult:
    """Every role of `design`'s run in this process over the in-memory transport, on its clock.

    `observers` (e.g. a trace) see every tick's frames after the monitor and the recorder have;
    `on_violation` hears every case the monitor counts against a guarantee (by default the
    recorder's). `record`: an MCAP path ({name}, {seed}, {stamp} filled in), or an open
    `ncs.record.mcap.Recorder` the caller finishes, or None: no file; `text` the scenario as its
    file was written, for the recording (by default its own). `live` (host, port): served over the
    Foxglove WebSocket protocol while it runs (port 0: a free one), with `wait_viewer` starting once
    a viewer has subscribed. `pace`: virtual time held to this many times real time;
    clock.mode = "realtime" takes real time whatever `pace` says. `notify` is told where the run is
    served, that it waits, where it was recorded (and where it stopped, on Ctrl-C)."""
    scenario = design.scenario
    single_loop(scenario, "this command")
    realtime = scenario.clock.mode == "realtime"
    # realtime: tick 0 a moment ahead, as `ncs up` starts it, so the recorder's set-up makes no tick late
    clock = clocks.for_run(scenario.dt, realtime, pace, time.time() + REALTIME_LEAD if realtime else None)

    def writer(path: Path | None) -> Recorder:
        from ncs.record.mcap import Recorder  # lazy: the MCAP writer only to record

        return Recorder(path, design, scenario_text(scenario) if text is None else text, wall_t0=clock.t0)

    with recording(scenario, record, writer, live, wait_viewer, notify) as rec:
        monitor = Monitor(design, on_violation=on_violation or (rec.violation if rec is not None else None))
        wall = RealtimeStats(scenario, clock.t0) if clock.t0 is not None else None
        record_ticks = rec.observe if rec is not None else None

        def observe_all(tick: int, frames: dict[str, object]) -> None:
            # in one process every role's frame of a tick is out once the tick is: one wall time for all
            walls = dict.fromkeys(ORDER, time.time()) if wall is not None else None
            monitor.observe(tick, frames)
            if record_ticks is not None:
                record_ticks(tick, frames, walls)
            if wall is not None and walls is not None:
                wall.observe(tick, frames, walls)
            for other in observers:
                other(tick, frames)

        plain = rec is None and wall is None and not observers
        resimulate(design, scenario.ticks, monitor.observe if plain else observe_all, clock)
        summary = run_summary(design, monitor)
        if wall is not None:
            kept = wall.summary()
            summary = with_realtime(summary, kept)
            if rec is not None:
                note_missed(kept, rec.missed)
    return SimResult(design, monitor, summary, None if rec is None else rec.path)


@contextmanager
def recording(sc: Scenario, record: str | Path | W | None, writer: Callable[[Path | None], W],
              live: tuple[str, int] | None, wait_viewer: bool, notify: Notify | None) -> Iterator[W | None]:
    """The run's recorder, `writer(path)` (one loop's `Recorder` or many loops' `LoopsRecorder`;
    path None: a live server alone), or None: neither a file nor a live view. It is finished however
    the run ends, with the reason in its end record; the live server beside it, stopped within
    ncs.record.live.FINISH of the run's end. A caller's open recorder is the caller's to finish.
    A path that cannot be recorded to is the one `cannot_record` error of every run."""
    if record is not None and not isinstance(record, (str, Path)):
        yield record
        return
    if not record and live is None:  # None, or "" (a sweep's point recorded nowhere)
        yield None
        return
    from ncs.record.mcap import cannot_record, resolve_path

    try:
        path = resolve_path(str(record), sc.name, sc.seed) if record else None
        rec = writer(path)
    except (ValueError, OSError) as exc:
        raise cannot_record(str(record), exc) from None
    tell = notify or (lambda line: None)
    server = None
    try:
        if live is not None:
            server = _serve(rec, live, wait_viewer, tell)
        yield rec
    except KeyboardInterrupt as exc:  # Ctrl-C, or a signal the caller turned into one (`ncs sim`)
        why = str(exc) or "interrupted"
        rec.close(f"stopped by {why} at tick {rec.ticks}")
        tell(f"{why}: stopped at tick {rec.ticks}" + (f"; recording finished: {path}" if path is not None else ""))
        raise
    except BaseException as exc:
        rec.close(f"{type(exc).__name__} at tick {rec.ticks}: {exc}")
        raise
    else:
        rec.close()
        if path is not None:
            tell(f"recorded {rec.ticks} ticks to {path}")
    finally:
        if server is not None:
            server.stop()


def _serve(rec: Recorder | LoopsRecorder, live: tuple[str, int], wait_viewer: bool, tell: Notify) -> LiveServer:
    """The live server of `rec` on `live`; with `wait_viewer`, returned once a viewer has subscribed."""
    from ncs.record.live import Viewer
    from ncs.record.wsserver import serve

    viewer = Viewer() if wait_viewer else None
    try:
        server = serve(rec, live[1], live[0], viewer)
    except ValueError as exc:
        rec.close(f"not started: {exc}")
        raise ScenarioError(str(exc)) from None
    tell(f"serving the run live on ws://{live[0]}:{server.port} (Foxglove: Open connection)")
    if viewer is not None:
        tell("waiting for a viewer to subscribe (--wait-viewer)")
        viewer.wait(lambda: None)  # Ctrl-C raises in the wait
    return server


def scenario_text(sc: Scenario) -> str:
    """The scenario as its file was written, for a recording's metadata; a scenario built in Python
    has none, and gets its resolved values written as TOML."""
    return sc.origin.text if sc.origin is not None else sc.to_toml()


def resimulate(design: Design, ticks: int, observe: memory.Observer, clock: memory.Clock | None = None) -> None:
    """The run's roles in this process through ticks 0 .. ticks-1 on `clock` (None: virtual time),
    `observe` seeing each tick's frames (`ncs analyze` of a recording of every Nth tick re-simulates with it)."""
    roles = {name: make_role(name, design) for name in ORDER}
    _run([roles], lambda: memory.run(roles, ticks, observe, clock))


@dataclass
class NetworkSimResult:
    """Many loops on one network: each loop's own result, and the network that carried them."""

    loops: list[SimResult]
    network: NetworkRole | None  # None: kind = "ideal", each loop on its own channel
    bounds: list[DelayBound]  # every flow's derived bound, loop by loop, mode by mode
    summary: LoopsSummary
    recording: Path | None = None  # the MCAP file written, if any
    layout: Path | None = None  # the Foxglove layout written beside it (ncs.record.layout), if any


@dataclass(frozen=True)
class Loops:
    """The loops of a run of many (`loops_of`): the run's design, each loop's, and every flow's
    derived bound on the shared network (loop by loop, mode by mode; none on "ideal")."""

    design: Design
    designs: list[Design]
    bounds: list[DelayBound]


def loops_of(design: Design) -> Loops:
    """The loops of `design`'s scenario on its network, checked: a ScenarioError naming the key of
    a loop that cannot run there."""
    sc = design.scenario
    if sc.clock.mode == "realtime":
        raise ScenarioError('clock.mode = "realtime": a run of many loops or on a shared network runs in virtual time '
                            'only (one loop at a time would take real time each); set clock.mode = "virtual"')
    designs = loop_designs(design)
    for n, d in enumerate(designs):
        where = f"loop[{n}]: " if sc.loop else ""
        if sc.network.kind != "ideal" and d.scenario.channel.lossy:
            raise ScenarioError(f'{where}channel.loss: with network.kind = "{sc.network.kind}" the network drops '
                                "packets by its own rules (a full buffer); leave channel.loss out")
        if DISTURBANCES.find(d.scenario.plant.disturbance.kind).shadows_roles:
            raise ScenarioError(f'{where}plant.disturbance.kind = "{d.scenario.plant.disturbance.kind}": it plays '
                                "against one loop's own channel, not against many loops or a shared network; "
                                "choose another disturbance")
    return Loops(design, designs, [] if sc.network.kind == "ideal" else loop_bounds(sc.network, designs))


def simulate_network(design: Design | Loops, record: str | Path | LoopsRecorder | None = None,
                     observers: Sequence[memory.Observer] = (), *, text: str | None = None,
                     live: tuple[str, int] | None = None, pace: float | None = None, wait_viewer: bool = False,
                     notify: Notify | None = None) -> NetworkSimResult:
    """`ncs sim` of a scenario with a [network] shared by its loops (docs/network.md): every loop's
    roles and monitor in this process, one network in place of the loops' channels, on the run's
    clock (virtual, or paced by `pace`; realtime is refused by `loops_of`).

    As `simulate` for one loop, with the same recorder set-up (`recording`): `record` an MCAP path
    or an open `loops_recorder` of the same loops, every loop's topics under /loop/<i> and the
    network's under /network, with the run's Foxglove layout written beside a file
    (ncs.record.layout; one already there is kept unless record.overwrite); `text`, `live`,
    `wait_viewer` and `notify` as there. `observers` (a signal check) see the last loop's frames of
    every tick, after the recorder has the tick whole."""
    loops = design if isinstance(design, Loops) else loops_of(design)
    sc = loops.design.scenario
    clock = clocks.for_run(sc.dt, False, pace)
    with recording(sc, record, lambda path: loops_recorder(loops, path, scenario_text(sc) if text is None else text),
                   live, wait_viewer, notify) as rec:
        result = _run_loops(loops, rec, observers, clock)
    if rec is not None and rec.path is not None:
        result.recording = rec.path
        result.layout = layout_beside(loops, rec.path, notify)
    return result


def _run_loops(loops: Loops, recorder: LoopsRecorder | None, observers: Sequence[memory.Observer],
               clock: memory.Clock) -> NetworkSimResult:
    """The loops' run in this process on `clock`, each loop seen by its monitor, then `recorder`;
    the last loop's by `observers` too."""
    sc, designs, bounds = loops.design.scenario, loops.designs, loops.bounds
    heard = [None if recorder is None else recorder.violation(n) for n in range(len(designs))]
    seen: list[list[memory.Observer]] = [[] if recorder is None else [recorder.observer(n)] for n in range(len(designs))]
    seen[-1].extend(observers)
    if sc.network.kind == "ideal":  # each loop on its own channel: independent runs, stepped side by side
        monitors = [Monitor(d, on_violation=h) for d, h in zip(designs, heard)]
        roles = [{name: make_role(name, d) for name in ORDER} for d in designs]
        _run(roles, lambda: memory.run_each(roles, sc.ticks, _observers(monitors, seen), clock))
        runs = [SimResult(d, m, run_summary(d, m)) for d, m in zip(designs, monitors)]
        return NetworkSimResult(runs, None, [], loops_summary(sc, [r.summary for r in runs], None))
    role = shared_role(sc.network, designs, bounds, fixed_point.model(sc.network, len(designs), sc.dt, sc.seed),
                       None if recorder is None else recorder.network)
    monitors = [Monitor(d, network=port, on_violation=h) for d, port, h in zip(designs, role.ports, heard)]
    roles = [{name: make_role(name, d) for name in ORDER if name != "channel"} for d in designs]
    try:
        _run(roles, lambda: memory.run_shared(roles, role, sc.ticks, _observers(monitors, seen), clock))
    finally:
        role.close()  # the network's own (ns-3's simulator)
    summaries, summary = shared_summary(sc, designs, monitors, role, bounds)
    return NetworkSimResult([SimResult(d, m, r) for d, m, r in zip(designs, monitors, summaries)], role, bounds,
                            summary)


def layout_beside(loops: Loops, recording: Path, notify: Notify | None = None) -> Path | None:
    """The Foxglove layout of the run written beside `recording` (None: a file there is kept), and said so."""
    from ncs.record.layout import write_beside

    written = write_beside(recording, loops.designs, bool(loops.bounds), loops.design.scenario.record.overwrite)
    if notify is not None:
        notify(layout_line(recording, written))
    return written


def layout_line(recording: Path, written: Path | None) -> str:
    """What a person is told of the layout beside `recording`: where it was `written`, or (None) that one was kept."""
    from ncs.record.layout import beside

    return (f"Foxglove layout of the run: {written}" if written is not None else
            f"{beside(recording)}: exists, kept (--force replaces it); no layout written")


def loops_recorder(loops: Loops, path: Path | None, text: str) -> LoopsRecorder:
    """The MCAP writer of a run of `loops` to `path` (None: a live server alone); `text`: the scenario as written."""
    from ncs.record.mcap import LoopsRecorder  # lazy: the MCAP writer only to record

    return LoopsRecorder(path, loops.design, loops.designs, per_loop(loops.bounds, loops.designs), text)


def _observers(monitors: Sequence[Monitor], others: Sequence[Sequence[memory.Observer]]) -> list[memory.Observer]:
    """Loop i's observer: its monitor, then `others[i]` (its recorder)."""
    def both(monitor: Monitor, rest: Sequence[memory.Observer]) -> memory.Observer:
        if not rest:
            return monitor.observe

        def observe(tick: int, frames: dict[str, object]) -> None:
            monitor.observe(tick, frames)
            for other in rest:
                other(tick, frames)
        return observe

    return [both(m, rest) for m, rest in zip(monitors, others)]


def _run(loops: Sequence[dict[str, Any]], run: Callable[[], None]) -> None:
    """`run` the loops' roles, closed however it ends."""
    try:
        run()
    finally:
        for roles in loops:
            for r in roles.values():
                r.close()
