"""`ncs analyze`: a recorded run held against the paper, from the MCAP file alone.

The recorded frames are replayed through the same `Monitor` and `run_summary` the run used, so
R_s, the packet count, the digest and every guarantee come out exactly as the run printed them
(no second implementation). What the summary does not keep — how many ticks or packets broke
each bound, the packet-size and delay histograms, the time series for plots — is counted here
from the same frames.
"""

from __future__ import annotations

import itertools
import math
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ncs import scenario
from ncs.record import mcap as record
from ncs.record.report import format_summary, run_summary
from ncs.roles.frames import ControllerFrame, PlantFrame, SensorFrame
from ncs.roles.monitor import Monitor
from ncs.scheme import design as design_mod
from ncs.scheme.design import Design


@dataclass
class ModeSeries:
    """One channel mode over the run, for counting and plotting."""

    z: list[float] = field(default_factory=list)  # z(t_k), before receptions at t_k
    sent: list[tuple[int, float, int]] = field(default_factory=list)  # (tick, t_s, g)
    received: list[tuple[int, float]] = field(default_factory=list)  # (tick_c, z(t_c+))
    delays: list[float] = field(default_factory=list)  # t_c - t_s of each delivered packet


@dataclass
class Series:
    x: list[tuple[float, ...]] = field(default_factory=list)
    xhat: list[tuple[float, ...]] = field(default_factory=list)  # x^(t_k+), the controller's
    modes: list[ModeSeries] = field(default_factory=list)


@dataclass
class Analysis:
    recording: record.Recording
    design: Design
    summary: dict[str, Any]
    series: Series
    guarantees: list[dict[str, Any]]
    seconds: float  # wall time spent reading and replaying

    @property
    def dt(self) -> float:
        return self.design.dt


def analyze(path: str | Path) -> Analysis:
    """Read a recording, replay it through the run's own bookkeeping, count every bound's violations."""
    start = time.perf_counter()
    rec, ticks = record.read(path)
    try:
        # the recorded model, so an FMU plant's design is rebuilt without its FMU
        design = design_mod.build(scenario.from_dict(rec.scenario_json, f"{rec.path} (ncs.scenario)"), rec.model)
    except ValueError as exc:
        raise record.RecordingError(f"{rec.path}: its scenario does not rebuild with this ncs version: {exc}") from None
    monitor = Monitor(design)
    series = Series(modes=[ModeSeries() for _ in design.channel_modes])
    in_flight: list[float | None] = [None] * len(design.channel_modes)
    dt, header = design.dt, design.header_bits
    for tick in ticks:
        monitor.observe(tick.tick, tick.frames)
        _collect(series, in_flight, tick.tick, tick.frames, dt, header)
    if rec.ticks == 0:
        why = "it was cut before its first chunk was written" if rec.cut else "the run recorded no tick"
        raise record.RecordingError(f"{rec.path}: holds no whole tick ({why}); nothing to analyze")
    summary = run_summary(design, monitor)
    return Analysis(rec, design, summary, series, _guarantees(design, summary, series),
                    time.perf_counter() - start)


def _collect(series: Series, in_flight: list[float | None], tick: int, frames: dict[str, object],
             dt: float, header: int) -> None:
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
        in_flight[p.slot] = p.t_s
    for s in ctrl.received:
        t_s = in_flight[s]
        if t_s is not None:  # one packet in flight per mode (eq. eq:ets), so pairs are unambiguous
            modes[s].delays.append(tick * dt - t_s)
            in_flight[s] = None


def _guarantee(name: str, violations: int, of: int, unit: str, detail: str) -> dict[str, Any]:
    return {"name": name, "ok": violations == 0, "violations": violations, "of": of, "unit": unit, "detail": detail}


def _guarantees(design: Design, summary: dict[str, Any], series: Series) -> list[dict[str, Any]]:
    """Each guarantee of the paper with how often it broke, using the summary's own bounds and tolerances."""
    out = []
    for cm, m, ms in zip(design.channel_modes, summary["modes"], series.modes):
        label = f"mode {m['mode']}"
        delays = _guarantee(f"{label}: t_c - t_s <= gamma", sum(d > cm.gamma * (1 + 1e-12) for d in ms.delays),
                            len(ms.delays), "packets", f"longest {m['max_delay']:.6g} s, gamma {cm.gamma:g} s")
        if cm.quantizer is not None:  # the periodic baseline: its ranges instead of the trigger's bounds
            out += [
                _guarantee(f"{label}: z(t_s) inside the quantizer range at every sample", m["overflows"],
                           m["packets"], "samples", f"{m['overflows']} outside"),
                _guarantee(f"{label}: |z| <= e^(A gamma) L + (M/A)(e^(A gamma) - 1)",
                           sum(abs(z) > m["z_bound"] for z in ms.z), len(ms.z), "ticks",
                           f"max |z| {m['max_abs_z']:.6g}, bound {m['z_bound']:.6g}"),
                delays,
            ]
            continue
        z_bound, tau = m["z_bound"], m["inter_event_bound"]
        t_s = [t for _, t, _ in ms.sent]
        gaps = [b - a for a, b in itertools.pairwise(t_s)]
        out += [
            _guarantee(f"{label}: |z| <= J e^(A gamma) + (M/A)(e^(A gamma) - 1) (Lemma lem:uperboundz)",
                       sum(abs(z) > z_bound for z in ms.z), len(ms.z), "ticks",
                       f"max |z| {m['max_abs_z']:.6g}, bound {z_bound:.6g}"),
            _guarantee(f"{label}: |z(t_c+)| <= rho0 J at every reception (eq:jump-upp-suffpart)",
                       m["post_over"], m["receptions"], "receptions",
                       f"largest |z(t_c+)|/(rho0 J) {m['max_post_ratio']:.4g}"),
            _guarantee(f"{label}: inter-event time >= Lemma le:mine", sum(g < tau * (1 - 1e-9) for g in gaps),
                       len(gaps), "intervals", f"shortest {_num(m['min_inter_event'])} s, bound {tau:.6g} s"),
            delays,
            _guarantee(f"{label}: R_s <= the bound the run obeys (uppertrig1234 x g, finite T)",
                       int(m["R_s"] > m["R_s_bound_finite"]), 1, "run",
                       f"R_s {m['R_s']:.4g} bit/s, bound {m['R_s_bound_finite']:.4g} bit/s"),
        ]
    return out


def _num(v: Any) -> str:
    return "-" if v is None else f"{v:.6g}"


def _histogram(values: list[float], lo: float, hi: float, bins: int) -> dict[str, Any]:
    width = (hi - lo) / bins
    counts = [0] * bins
    for v in values:
        counts[min(bins - 1, max(0, int((v - lo) / width)))] += 1
    return {"edges": [lo + i * width for i in range(bins + 1)], "counts": counts}


def file_status(a: Analysis) -> dict[str, Any]:
    rec = a.recording
    planned = int(rec.metadata["ncs.run"]["ticks_planned"])
    status: dict[str, Any] = {
        "path": str(rec.path), "bytes": rec.size, "messages": rec.messages, "ticks": rec.ticks,
        "ticks_planned": planned, "cut": rec.cut, "damage": rec.damage,
        "end": rec.end, "topics": rec.topics, "versions": rec.metadata.get("ncs.versions", {}),
        "read_seconds": a.seconds, "messages_per_second": rec.messages / a.seconds if a.seconds > 0 else None,
    }
    if rec.cut:
        status["note"] = (f"file cut: the recorder died without finishing it; read {rec.ticks} whole ticks "
                          f"({rec.ticks * a.dt:g} s) of {planned} planned, up to byte {rec.bytes_read} of "
                          f"{rec.size}" + (f" ({rec.damage})" if rec.damage else "") + "; what follows is lost")
    elif rec.end and rec.end.get("complete") != "true":
        status["note"] = (f"run stopped early at tick {rec.ticks} of {planned} ({rec.end.get('reason')}); "
                          "the file was finished")
    else:
        status["note"] = f"complete: {rec.ticks} ticks"
    return status


def histograms(a: Analysis) -> list[dict[str, Any]]:
    out = []
    for cm, ms, m in zip(a.design.channel_modes, a.series.modes, a.summary["modes"]):
        out.append({
            "mode": m["mode"],
            "packet_size": dict(sorted(Counter(g for _, _, g in ms.sent).items())),
            "delay_ticks": m["delay_ticks"],  # t_c minus the tick the packet left at
            "delay": _histogram(ms.delays, 0.0, cm.gamma, 20),  # t_c - t_s with the encoded t_s
        })
    return out


def to_dict(a: Analysis) -> dict[str, Any]:
    return {"file": file_status(a), "summary": a.summary, "guarantees": a.guarantees, "histograms": histograms(a)}


def format_analysis(a: Analysis) -> str:
    f = file_status(a)
    lines = [f"{f['path']}: {f['bytes']} bytes, {f['messages']} messages, {f['ticks']} ticks; {f['note']}",
             format_summary(a.summary), "", "guarantees (violations / cases):"]
    for g in a.guarantees:
        lines.append(f"  {'ok  ' if g['ok'] else 'FAIL'} {g['violations']:>6} / {g['of']:<6} {g['unit']:<10} "
                     f"{g['name']}: {g['detail']}")
    for h in histograms(a):
        lines.append(f"mode {h['mode']}: packet sizes (bits: count) "
                     + ", ".join(f"{g}: {n}" for g, n in h["packet_size"].items()))
        lines.append(f"mode {h['mode']}: delay in ticks (ticks: count) "
                     + ", ".join(f"{d}: {n}" for d, n in h["delay_ticks"].items()))
    lines.append(f"read in {f['read_seconds']:.3g} s ({_rate(f['messages_per_second'])} messages/s)")
    return "\n".join(lines)


def _rate(v: float | None) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:,.0f}"
