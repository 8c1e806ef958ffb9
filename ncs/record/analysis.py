"""`ncs analyze`: a recorded run held against the paper, from the MCAP file alone.

The recorded frames are replayed through the same `Monitor` and `run_summary` the run used, so
R_s, the packet count, the digest and every check with its counts come out exactly as the run
printed them (no second implementation). What the summary does not keep — the packet-size and
delay histograms, the time series for plots — is collected here from the same frames, each
packet's delay from the monitor's own pairing of sent and delivered packets.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from ncs import plugins, scenario
from ncs.network import fixed_point
from ncs.network.replay import Replayed
from ncs.record import mcap as record
from ncs.record.trace import Trace
from ncs.roles.frames import ControllerFrame, PlantFrame, SensorFrame
from ncs.roles.network import shared_role
from ncs.scheme import design as design_mod
from ncs.scheme.design import Design
from ncs.verdict.monitor import Disagreement, Monitor
from ncs.verdict.report import (
    format_check,
    format_loops,
    format_summary,
    loop_bounds,
    loops_summary,
    run_summary,
    shared_summary,
    with_realtime,
)
from ncs.verdict.summary import Check, LoopsSummary, RunSummary
from ncs.verdict.wallclock import RealtimeStats


@dataclass
class ModeSeries:
    """One channel mode over the run, for counting and plotting."""

    z: list[float] = field(default_factory=list)  # z(t_k), before receptions at t_k
    sent: list[tuple[int, float, int]] = field(default_factory=list)  # (tick, t_s, g)
    received: list[tuple[int, float]] = field(default_factory=list)  # (tick_c, z(t_c+))
    delays: list[float] = field(default_factory=list)  # t_c - t_s of each delivered packet, as the monitor paired it


@dataclass
class Series:
    x: list[tuple[float, ...]] = field(default_factory=list)
    xhat: list[tuple[float, ...]] = field(default_factory=list)  # x^(t_k+), the controller's
    modes: list[ModeSeries] = field(default_factory=list)


@dataclass(kw_only=True)
class Analysis:
    recording: record.Recording
    design: Design
    summary: RunSummary
    series: Series
    trace: Trace  # every whole tick, as arrays (ncs.open_recording's Run.trace)
    seconds: float  # wall time spent reading and replaying

    @property
    def dt(self) -> float:
        return self.design.dt

    @property
    def checks(self) -> list[Check]:
        """The run's checks with their counts, as the run itself printed them."""
        return list(self.summary.all_checks)


# (design, ticks, observe): the run's roles stepped through ticks 0 .. ticks-1, `observe` seeing each
# tick's frames (ncs.runtime.local.resimulate, passed in: the roles are built a layer above this one)
Resimulate = Callable[[Design, int, Callable[[int, dict[str, object]], None]], None]


@dataclass(kw_only=True)
class LoopsAnalysis:
    """A recorded run of many loops replayed: each loop's summary and checks, and the network's."""

    recording: record.Recording
    designs: list[Design]  # each loop's, rebuilt from the file
    summary: LoopsSummary
    seconds: float  # wall time spent reading and replaying

    @property
    def dt(self) -> float:
        return self.designs[0].dt


def analyze(path: str | Path, resimulate: Resimulate | None = None) -> Analysis:
    """Read a recording of one loop and replay it through the run's own bookkeeping, which counts
    every bound's violations. A recording of every Nth tick (record.every) is replayed by
    `resimulate`, each tick the file holds checked against it."""
    found = analyze_any(path, resimulate)
    if isinstance(found, LoopsAnalysis):
        raise record.RecordingError(f"{found.recording.path}: a recording of {found.recording.loops} loops; read "
                                    "it with ncs analyze or ncs.record.analysis.analyze_loops")
    return found


def analyze_loops(path: str | Path) -> LoopsAnalysis:
    """Read a recording of many loops (topics under /loop/<i> and /network) and replay every loop's
    checks and the network's: each loop's monitor reads the packets' fates from the network role
    replayed over the recorded steps, as in the run, so every summary, check and digest comes out
    as the run printed it."""
    found = analyze_any(path)
    if isinstance(found, Analysis):
        raise record.RecordingError(f"{found.recording.path}: a recording of one loop; read it with "
                                    "ncs.record.analysis.analyze")
    return found


def analyze_any(path: str | Path, resimulate: Resimulate | None = None) -> Analysis | LoopsAnalysis:
    """A recording of one loop (`analyze`) or of many (`analyze_loops`), replayed, as its metadata say."""
    start = time.perf_counter()
    rec, ticks = record.read(path)
    if rec.loops:
        return _analyze_loops(rec, ticks, start)
    try:
        # the recorded model, so an FMU plant's design is rebuilt without its FMU
        design = design_mod.build(scenario.from_dict(rec.scenario_json, f"{rec.path} (ncs.scenario)"), rec.model)
    except plugins.NotAllowed:
        raise  # not "does not rebuild": its scheme's module was not imported (ncs analyze says what it can)
    except ValueError as exc:
        raise record.RecordingError(f"{rec.path}: its scenario does not rebuild with this ncs version: {exc}") from None
    series = Series(modes=[ModeSeries() for _ in design.channel_modes])
    trace = Trace(design.dt, tuple(design.scenario.plant.names), len(design.channel_modes), design.header_bits)
    monitor = Monitor(design, on_delivery=lambda slot, delay: series.modes[slot].delays.append(delay))
    # a realtime run's wall times: the same figures and checks as its recorder computed
    clock = None if rec.wall_t0 is None else RealtimeStats(design.scenario, rec.wall_t0)
    if rec.every > 1:
        ticks = _resimulated(design, rec, ticks, resimulate)
    try:
        for tick in ticks:
            monitor.observe(tick.tick, tick.frames)
            _collect(series, tick.tick, tick.frames, design.header_bits)
            trace.observe(tick.tick, tick.frames)
            if clock is not None and tick.walls is not None:
                clock.observe(tick.tick, tick.frames, tick.walls)
    except Disagreement as exc:
        raise record.RecordingError(f"{rec.path}: tick {exc.tick} differs from the run rebuilt from its scenario "
                                    f"({exc}): {_why_differs(design)}") from None
    _some_tick(rec)
    summary = run_summary(design, monitor)
    if clock is not None:
        summary = with_realtime(summary, clock.summary())
    return Analysis(recording=rec, design=design, summary=summary, series=series, trace=trace,
                    seconds=time.perf_counter() - start)


def _some_tick(rec: record.Recording) -> None:
    """A RecordingError if the file holds no whole tick, saying why."""
    if rec.ticks == 0:
        why = ("it was cut before its first chunk was written" if rec.cut and not rec.damaged
               else f"its first chunk is damaged or out of place: {rec.damaged[0]['reason']}" if rec.damaged
               else "the run recorded no tick")
        raise record.RecordingError(f"{rec.path}: holds no whole tick ({why}); nothing to analyze")


def _analyze_loops(rec: record.Recording, ticks: Iterator[record.Tick], start: float) -> LoopsAnalysis:
    """Every loop's monitor over its recorded frames; on a shared network, the network role replayed
    over the recorded steps in place of the model (its frames checked against the recorded ones)."""
    sc, designs = _recorded_loops(rec)
    net = sc.network
    monitors: list[Monitor]
    role = None
    if net.kind == "ideal":
        monitors = [Monitor(d) for d in designs]
        bounds = []
    else:
        bounds = loop_bounds(net, designs)
        replayed = Replayed(fixed_point.model(net, len(designs), sc.dt, sc.seed))
        role = shared_role(net, designs, bounds, replayed)
        monitors = [Monitor(d, network=port) for d, port in zip(designs, role.ports)]
    try:
        for tick in ticks:
            if role is not None:
                assert tick.network is not None
                replayed.give(tick.tick, tick.network)
                carried, _ = role.step(tick.tick, [cast(SensorFrame, frames["sensor"]) for frames in tick.loops])
                for n, (mine, frames) in enumerate(zip(carried, tick.loops)):
                    if mine != frames["channel"]:
                        raise Disagreement(tick.tick, f"loop {n}'s channel frame is not what the recorded network "
                                                      "steps deliver")
            for monitor, frames in zip(monitors, tick.loops):
                monitor.observe(tick.tick, frames)
    except KeyError as exc:  # a delivery or drop of a packet no loop offered
        raise record.RecordingError(f"{rec.path}: the network's steps name a packet no loop sent ({exc}): the file "
                                    "was not written by this ncs version, or was altered") from None
    except Disagreement as exc:
        raise record.RecordingError(f"{rec.path}: tick {exc.tick} differs from the run rebuilt from its scenario "
                                    f"({exc}): the file was not written by this ncs version, or was altered") from None
    _some_tick(rec)
    if role is None:
        summary = loops_summary(sc, [run_summary(d, m) for d, m in zip(designs, monitors)], None)
    else:
        summary = shared_summary(sc, designs, monitors, role, bounds)[1]
    return LoopsAnalysis(recording=rec, designs=designs, summary=summary, seconds=time.perf_counter() - start)


def _recorded_loops(rec: record.Recording) -> tuple[scenario.Scenario, list[Design]]:
    """The run's scenario and each loop's design, from the file alone (ncs.loops: every loop's
    scenario and model), built as the run built them (ncs.plants.model.loop_designs)."""
    try:
        sc = scenario.from_dict(rec.scenario_json, f"{rec.path} (ncs.scenario)")
        found = rec.metadata["ncs.loops"]
        loops = [scenario.from_dict(data, f"{rec.path} (ncs.loops)") for data in json.loads(found["scenarios"])]
        models = json.loads(found["models"])
        if not sc.loop:  # copies of one loop share its design, as in the run
            first = design_mod.build(sc, models[0])
            return sc, [dataclasses.replace(first, scenario=loop) for loop in loops]
        return sc, [design_mod.build(loop, model) for loop, model in zip(loops, models)]
    except plugins.NotAllowed:
        raise
    except (KeyError, ValueError) as exc:
        raise record.RecordingError(f"{rec.path}: its loops do not rebuild with this ncs version: {exc}") from None


def _why_differs(design: Design) -> str:
    """What makes a recording differ from the run its scenario rebuilds: the file, or a file the
    scenario reads (its delay trace, read again from the recorded path)."""
    sc = design.scenario
    trace = f", or the delay trace it reads again (channel.trace = {sc.channel.trace}) changed since the run" \
        if sc.channel.delay == "trace" else ""
    return f"the file was not written by this ncs version, or was altered{trace}"


def _resimulated(design: Design, rec: record.Recording, recorded: Iterator[record.Tick],
                 resimulate: Resimulate | None) -> Iterator[record.Tick]:
    """Every tick of a recording of every Nth tick: the run re-simulated from its recorded scenario
    up to the file's last whole tick, each tick the file holds equal to the re-simulation's to the bit
    (ncs sim is deterministic: the same scenario gives the same frames), else a RecordingError naming it."""
    if resimulate is None:
        raise record.RecordingError(f"{rec.path}: holds every {rec.every}th tick (record.every); replay it with "
                                    "ncs analyze or ncs.open_recording, which re-simulate the ticks between")
    kept = list(recorded)  # first: how far the run got is known at the file's end
    if not kept:
        return iter(())
    wanted = {t.tick: t.frames for t in kept}
    ticks: list[record.Tick] = []

    def check(tick: int, frames: dict[str, object]) -> None:
        found = wanted.get(tick)
        if found is not None and found != frames:
            role = next(r for r in found if found[r] != frames[r])
            raise record.RecordingError(f"{rec.path}: tick {tick} ({role}) differs from the run re-simulated from "
                                        f"its scenario: {_why_differs(design)}")
        ticks.append(record.Tick(tick, frames))

    resimulate(design, kept[-1].tick + 1, check)
    return iter(ticks)


def _collect(series: Series, tick: int, frames: dict[str, object], header: int) -> None:
    plant, sensor, ctrl = frames["plant"], frames["sensor"], frames["controller"]
    assert isinstance(plant, PlantFrame) and isinstance(sensor, SensorFrame) and isinstance(ctrl, ControllerFrame)
    series.x.append(plant.x)
    series.xhat.append(ctrl.xhat)
    modes = series.modes
    for s, z in enumerate(sensor.z):
        modes[s].z.append(z)
    for s, z_post in sensor.z_post:
        modes[s].received.append((tick - 1, z_post))  # acknowledged at k: received at k - 1
    for p in sensor.packets:
        modes[p.slot].sent.append((tick, p.t_s, len(p.bits) + header))


def _histogram(values: list[float], lo: float, hi: float, bins: int) -> dict[str, Any]:
    width = (hi - lo) / bins
    counts = [0] * bins
    for v in values:
        counts[min(bins - 1, max(0, int((v - lo) / width)))] += 1
    return {"edges": [lo + i * width for i in range(bins + 1)], "counts": counts}


def file_status(a: Analysis | LoopsAnalysis) -> dict[str, Any]:
    """What the file holds and how whole it is (ncs analyze's first line, its JSON's "file")."""
    return recording_status(a.recording, a.dt, a.seconds)


def unreplayed_status(path: str | Path) -> dict[str, Any]:
    """What a recording says read without its design (a scheme whose module was not imported): the
    file's status, its ticks counted but not held against any bound."""
    start = time.perf_counter()
    rec, ticks = record.read(path)
    for _ in ticks:
        pass
    return recording_status(rec, float(rec.metadata["ncs.run"]["dt"]), time.perf_counter() - start)


def recording_status(rec: record.Recording, dt: float, seconds: float) -> dict[str, Any]:
    """The status of a recording read to its end in `seconds`, its ticks `dt` apart."""
    planned = int(rec.metadata["ncs.run"]["ticks_planned"])
    status: dict[str, Any] = {
        "path": str(rec.path), "bytes": rec.size, "messages": rec.messages, "ticks": rec.ticks,
        "ticks_planned": planned, "complete": rec.complete, "cut": rec.cut, "damage": rec.damage,
        "end": _end_record(rec.end), "topics": rec.topics, "versions": rec.metadata.get("ncs.versions", {}),
        "read_seconds": seconds, "messages_per_second": rec.messages / seconds if seconds > 0 else None,
    }
    status["every"] = rec.every  # record.every: 1, or every Nth tick in the file and the rest re-simulated
    status["partial"] = rec.partial
    status["damaged_chunks"] = rec.damaged
    status["ticks_after_damage"] = rec.ticks_after_damage
    if rec.partial:
        status["note"] = (f"partial: {len(rec.damaged)} damaged chunk(s), " + "; ".join(map(_damaged, rec.damaged))
                          + f"; replayed {rec.ticks} whole ticks ({rec.ticks * dt:g} s) before the first, "
                          f"{rec.ticks_after_damage} more read after it but not replayed"
                          + (" (and the file was cut)" if rec.cut else ""))
    elif rec.cut:
        status["note"] = (f"file cut: the recorder died without finishing it; read {rec.ticks} whole ticks "
                          f"({rec.ticks * dt:g} s) of {planned} planned, up to byte {rec.bytes_read} of "
                          f"{rec.size}" + (f" ({rec.damage})" if rec.damage else "") + "; what follows is lost")
    elif rec.end and rec.end.get("complete") != "true":
        status["note"] = (f"run stopped early at tick {rec.ticks} of {planned} ({rec.end.get('reason')}); "
                          "the file was finished")
    else:
        status["note"] = f"complete: {rec.ticks} ticks"
    if rec.every > 1:
        status["note"] += (f" (every {rec.every}th tick and every tick with a packet in the file, each equal to the "
                           "run re-simulated from its scenario, which gave the rest)")
    return status


def _end_record(end: dict[str, str] | None) -> dict[str, Any] | None:
    """The end record typed (MCAP metadata are strings; it lies after the metadata's SHA-256)."""
    if end is None:
        return None
    ticks = end.get("ticks", "")
    return {"ticks": int(ticks) if ticks.isdigit() else None, "complete": end.get("complete") == "true",
            "reason": end.get("reason", "")}


def _damaged(chunk: dict[str, Any]) -> str:
    topics = ", ".join(sorted(set(chunk["topics"]))) or "topics unknown"
    return f"t = {chunk['t_start']:g} to {chunk['t_end']:g} s ({topics}; {chunk['reason']})"


def histograms(a: Analysis) -> list[dict[str, Any]]:
    out = []
    for cm, ms, m in zip(a.design.channel_modes, a.series.modes, a.summary.modes):
        out.append({
            "mode": m.mode,
            "packet_size": dict(sorted(Counter(g for _, _, g in ms.sent).items())),
            "delay_ticks": dict(m.delay_ticks),  # t_c minus the tick the packet left at
            "delay": _histogram(ms.delays, 0.0, cm.gamma, 20),  # t_c - t_s with the encoded t_s
        })
    return out


def to_dict(a: Analysis | LoopsAnalysis) -> dict[str, Any]:
    if isinstance(a, LoopsAnalysis):
        return {"file": file_status(a), "summary": a.summary.to_dict()}
    return {"file": file_status(a), "summary": a.summary.to_dict(), "histograms": histograms(a)}


def format_loops_analysis(a: LoopsAnalysis) -> str:
    """The file, every loop's line and the network's (format_loops), then each loop's network checks."""
    f = file_status(a)
    lines = [f"{f['path']}: {f['bytes']} bytes, {f['messages']} messages, {f['ticks']} ticks; {f['note']}",
             format_loops(a.summary)]
    if (net := a.summary.network) is not None:
        lines.append("network checks per loop (each delivered packet's delay against its derived bound; delays past "
                     "the loop's gamma; drops):")
        for p in net.per_loop:
            drops = ", ".join(f"{k} {v}" for k, v in p.dropped.items()) or "none"
            lines.append(f"  loop {p.loop}: {p.delivered} delivered, delay max {p.delay_max:.6g} s against the bound "
                         f"{p.delay_bound:.6g} s: {p.over_bound} past it; {p.delays_past_gamma} delays past gamma = "
                         f"{p.gamma:g} s; dropped: {drops}")
    lines.append(f"read in {f['read_seconds']:.3g} s ({_rate(f['messages_per_second'])} messages/s)")
    return "\n".join(lines)


def format_analysis(a: Analysis) -> str:
    f = file_status(a)
    lines = [f"{f['path']}: {f['bytes']} bytes, {f['messages']} messages, {f['ticks']} ticks; {f['note']}",
             format_summary(a.summary), "", "guarantees (violations / cases):", *map(format_check, a.checks)]
    for h in histograms(a):
        lines.append(f"mode {h['mode']}: packet sizes (bits: count) "
                     + ", ".join(f"{g}: {n}" for g, n in h["packet_size"].items()))
        lines.append(f"mode {h['mode']}: delay in ticks (ticks: count) "
                     + ", ".join(f"{d}: {n}" for d, n in h["delay_ticks"].items()))
    lines.append(f"read in {f['read_seconds']:.3g} s ({_rate(f['messages_per_second'])} messages/s)")
    return "\n".join(lines)


def _rate(v: float | None) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:,.0f}"
