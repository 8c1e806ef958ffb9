"""`ncs sweep`: one scenario over a grid of values and seeds, in-process, one MCAP per run.

`--set key=START:STOP:N` is an axis (N values from START to STOP, ends included); any other
`--set key=value` is applied to every run. Runs are independent: they go to an engine
(`ncs.studies.engines`: inline, a local process pool, or a Dask cluster) that runs each with
`ncs.studies.points`. The result is one row per run, in grid order, and one point per grid value
(R_s over seeds: mean, spread) with the theory values of that point. A run that failed is a row
with its error; a sweep stopped by Ctrl-C keeps the rows it has and says it is partial.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, get_args

from pydantic import BaseModel

from ncs import scenario
from ncs.errors import ScenarioError
from ncs.paper import cite
from ncs.verdict.report import combined, format_verdict
from ncs.verdict.summary import Bound, Check, LoopsSummary, ModeSummary, RunSummary


@dataclass(frozen=True)
class Axis:
    key: str  # dotted scenario key, e.g. channel.gamma
    values: tuple[float, ...]


def parse_axis(assignment: str) -> Axis | None:
    """`channel.gamma=0.01:0.2:20` -> Axis; None if the value is not START:STOP:N."""
    key, sep, raw = assignment.partition("=")
    parts = raw.split(":")
    if not sep or len(parts) != 3:
        return None
    try:
        start, stop = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError:
        raise ScenarioError(f"--set {assignment!r}: a range is START:STOP:N with numbers START, STOP "
                            "and a whole number N, e.g. channel.gamma=0.01:0.2:20") from None
    if n < 1 or not (math.isfinite(start) and math.isfinite(stop)):
        raise ScenarioError(f"--set {assignment!r}: N must be at least 1 and START, STOP finite")
    values = (start,) if n == 1 else tuple(start + (stop - start) * i / (n - 1) for i in range(n))
    if whole_number(key.strip()):  # network.loops=1:8:4 is 1, 3, 6, 8 loops
        values = tuple(dict.fromkeys(float(round(v)) for v in values))
    return Axis(key.strip(), values)


def whole_number(key: str) -> bool:
    """Whether a dotted scenario key takes a whole number (network.loops, scheme.bits): its axis is
    rounded to whole numbers, repeats dropped."""
    model: Any = scenario.Scenario
    *tables, leaf = key.split(".")
    for name in tables:
        field = model.model_fields.get(name) if isinstance(model, type) and issubclass(model, BaseModel) else None
        if field is None:
            return False
        model = next((a for a in (field.annotation, *get_args(field.annotation))
                      if isinstance(a, type) and issubclass(a, BaseModel)), None)
    field = model.model_fields.get(leaf) if isinstance(model, type) and issubclass(model, BaseModel) else None
    return field is not None and int in (field.annotation, *get_args(field.annotation))


Point = tuple[tuple[str, float | str], ...]  # a run's axis values by dotted key (a string: a scheme's kind)


@dataclass(frozen=True, kw_only=True)
class Task:
    """One run of the sweep; plain data, so it pickles to a spawned worker or a Dask one."""

    index: int
    # the run's scenario, validated with its point and seed, as its lossless JSON
    # (Scenario.model_dump_json, as the run spec of `ncs up` holds it): a worker reads no file
    scenario: str
    text: str  # the scenario file as written, for the recording's metadata
    point: Point
    seed: int
    record: str | None  # MCAP path, or None to skip recording
    # columns of the run's row that are no scenario key (a comparison's disturbance: "scenario", "worst")
    tags: tuple[tuple[str, str], ...] = ()


def at_point(base: scenario.Scenario, point: Point) -> scenario.Scenario:
    """The scenario with the point's keys set to its values, validated once."""
    return scenario.with_values(base, dict(point), f"sweep point {dict(point)}")


def make_task(index: int, at: scenario.Scenario, text: str, point: Point, seed: int, record: str | None,
              tags: tuple[tuple[str, str], ...] = ()) -> Task:
    """The run of the validated point `at` with `seed` (its only key a run changes: a whole number
    the worker's reading of the JSON checks again); `tags`: columns of its row besides the point's."""
    return Task(index=index, scenario=at.model_copy(update={"seed": seed}).model_dump_json(), text=text, point=point,
                seed=seed, record=record, tags=tags)


def tasks_for(base: scenario.Scenario, text: str, axes: list[Axis], seeds: int, record_dir: Path | None) -> list[Task]:
    """Every run of the grid of `axes` over `seeds` seeds (scenario.seed, +1, ...), each grid point
    validated once, here, before any runs."""
    out: list[Task] = []
    for values in itertools.product(*(a.values for a in axes)):
        point = tuple((a.key, v) for a, v in zip(axes, values))
        at = at_point(base, point)
        for seed in range(base.seed, base.seed + seeds):
            path = None
            if record_dir is not None:
                label = "-".join(f"{k.rsplit('.', 1)[-1]}{v:.6g}" for k, v in point)
                path = str(record_dir / f"{base.name}-{label}-seed{seed}.mcap")
            out.append(make_task(len(out), at, text, point, seed, path))
    return out


def scenario_of(task: Task) -> scenario.Scenario:
    """The task's scenario, read back from its JSON (no file, no TOML)."""
    return scenario.Scenario.model_validate_json(task.scenario)


def check_recordings(tasks: list[Task]) -> None:
    """Before any point runs: a point's recording path that names a file already is refused (a
    ScenarioError), unless the scenario says record.overwrite (`--force`; ncs.record.mcap.refuse_existing)."""
    from ncs.record.mcap import cannot_record, refuse_existing

    for task in tasks:
        if task.record and (at := scenario_of(task)) and (at.network.shared or at.loop):
            raise ScenarioError("record: a sweep does not record a run of many loops or on a shared network "
                                "(network.loops, [network]); run it with --no-record")
        if task.record and os.path.lexists(task.record):
            try:
                refuse_existing(Path(task.record), scenario_of(task).record.overwrite)
            except OSError as exc:
                raise cannot_record(task.record, exc) from None


def row_of(task: Task, s: RunSummary) -> dict[str, Any]:
    """A run's table row; rates summed over the channel modes (the pendulum has one)."""
    modes = s.modes

    def total(pick: Callable[[ModeSummary], float | None]) -> float:
        return sum(math.nan if (v := pick(m)) is None else v for m in modes)

    def bound(pick: Callable[[ModeSummary], Bound | None]) -> float:
        # a complex mode has its own sufficient rate and data-rate bound, and no necessary one: nan
        return total(lambda m: None if (b := pick(m)) is None else b.value)

    return {
        **dict(task.point), **dict(task.tags), "seed": task.seed, "scheme": s.scheme, "duration": s.duration,
        "R_s": s.R_s, "R_tr": s.R_tr, "packets": s.packets, "payload_bits": s.payload_bits,
        "g": "/".join(str(m.g) for m in modes), "J": "/".join(repr(m.J) for m in modes),  # to the last bit
        "label": "; ".join(m.label for m in modes if m.label),  # a stamp's H, a period's floor
        "R_s_bound_run": total(lambda m: m.R_s_bound_run),
        "R_s_bound_finite": total(lambda m: m.R_s_bound_finite),
        "R_s_sufficient": bound(lambda m: m.sufficient_rate),  # eq. (21) (complex: (42))
        "R_s_necessary": bound(lambda m: m.necessary_rate),  # eq. (34)
        "R_s_necessary_valid": all(m.necessary_rate is not None and m.necessary_rate.valid for m in modes),
        # the largest |z(t_c+)|/(rho0 J) of the modes that have the bound (a periodic one has none)
        "max_post_ratio": max((m.max_post_ratio for m in modes if m.max_post_ratio is not None), default=None),
        "data_rate": bound(lambda m: m.data_rate),
        # the channel past the paper's assumptions, and the worst error it left (|z|/J, 1 at the trigger)
        "lost": sum(m.lost for m in modes), "delays_over_gamma": sum(m.delays_over_gamma for m in modes),
        "retransmissions": sum(m.retransmissions for m in modes), "assumptions_held": s.assumptions_held,
        "max_z_over_J": max((m.max_abs_z / m.J for m in modes), default=0.0),
        "diverged": s.diverged_at is not None, "diverged_at": s.diverged_at,  # the plant check's rule
        "ok": s.ok, "broken": "; ".join(c.name for c in s.broken),
        "digest": s.digest, "mcap": task.record or "", "error": "",
        "checks": list(s.checks),  # summed over the runs by `sweep`, not a table column
    }


# a many-loop run's row: these of its loops' rows summed, the rest the loops' mean, worst or all
SUMMED = ("packets", "payload_bits", "lost", "delays_over_gamma", "retransmissions")
WORST = ("max_post_ratio", "max_z_over_J")


def loops_row(task: Task, s: LoopsSummary) -> dict[str, Any]:
    """The row of a run of many loops (docs/network.md): R_s and R_tr the mean per loop, packets and
    broken assumptions summed over the loops, the worst |z| ratios, every loop's checks; the design
    columns (g, J, bounds) those of loop 0 (copies share them); and the network's measured and
    derived delays."""
    rows = [row_of(task, r) for r in s.loops]
    first = rows[0]
    out = {**first, "loops": len(rows), "R_s": statistics.fmean(r["R_s"] for r in rows),
           "R_tr": statistics.fmean(r["R_tr"] for r in rows),
           **{k: sum(r[k] for r in rows) for k in SUMMED},
           **{k: max((r[k] for r in rows if r[k] is not None), default=None) for k in WORST},
           "assumptions_held": s.assumptions_held, "diverged": any(r["diverged"] for r in rows),
           "diverged_at": min((r["diverged_at"] for r in rows if r["diverged_at"] is not None), default=None),
           "ok": s.ok, "broken": "; ".join(f"loop {n}: {r['broken']}" for n, r in enumerate(rows) if r["broken"]),
           "digest": s.digest, "checks": [c for r in rows for c in r["checks"]]}
    net = s.network
    if net is not None:
        out |= {"network": net.kind, "delay_max": net.delay_max, "delay_bound": net.delay_bound,
                "design_bound": net.design_bound, "network_delays_past_gamma": net.delays_past_gamma,
                "network_dropped": sum(net.dropped.values()), "utilization": net.utilization,
                "queue_max": net.queue_max}
    return out


def failed_row(task: Task, error: str) -> dict[str, Any]:
    """The row of a run that gave no summary: its point, its seed and why (and not ok, so that a
    table of failed rows alone still has the column)."""
    return {**dict(task.point), **dict(task.tags), "seed": task.seed, "ok": False, "mcap": task.record or "", "error": error}


@dataclass(frozen=True)
class Outcome:
    """A task's row and where it ran: `worker` (a Dask worker's address, or the local process) and
    `host`; `retries` counts the times the cluster started it again after losing its worker."""

    index: int
    row: dict[str, Any]
    worker: str
    host: str
    retries: int = 0


@dataclass(frozen=True)
class Progress:
    total: int
    done: int  # rows in, failed ones included
    failed: int
    running: int


def moves(bar: Any) -> Callable[[Progress], None]:
    """A sweep's `progress` callback that moves a tqdm `bar`: runs done of all, running and failed ones."""
    def show(p: Progress) -> None:
        bar.total = p.total
        bar.update(p.done - bar.n)
        bar.set_postfix_str(f"running {p.running}, failed {p.failed}", refresh=False)

    return show


class Engine(Protocol):
    """Runs a sweep's tasks somewhere (ncs.studies.engines); `sweep` drives it."""

    def submit(self, tasks: list[Task]) -> None: ...
    def collect(self, timeout: float) -> list[Outcome]: ...  # those finished since the last call
    def running(self) -> int: ...
    def stop(self) -> None: ...  # running tasks stop at their next tick check; queued ones end unrun


def aggregate(rows: list[dict[str, Any]], keys: list[str]) -> list[dict[str, Any]]:
    """One point per grid value: R_s over seeds (mean, std, min, max) and that point's theory."""
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    failed: dict[tuple[Any, ...], int] = {}
    for row in rows:
        where = tuple(row[k] for k in keys)
        if row["error"]:
            failed[where] = failed.get(where, 0) + 1
        else:
            groups.setdefault(where, []).append(row)
    points = []
    for values, group in sorted(groups.items()):
        rates = [r["R_s"] for r in group]
        first = group[0]
        points.append({
            **dict(zip(keys, values)), "seeds": len(group),
            "R_s_mean": statistics.fmean(rates), "R_s_std": statistics.stdev(rates) if len(rates) > 1 else 0.0,
            "R_s_min": min(rates), "R_s_max": max(rates),
            "R_tr_mean": statistics.fmean(r["R_tr"] for r in group),
            "g": first["g"], "J": first["J"], "label": first["label"],
            **{k: first[k] for k in ("R_s_bound_run", "R_s_bound_finite", "R_s_sufficient", "R_s_necessary",
                                     "R_s_necessary_valid", "data_rate")},
            "runs_over_bound": sum(r["R_s"] > r["R_s_bound_finite"] for r in group),
            "runs_not_ok": sum(bool(r["broken"]) for r in group),
            "runs_failed": failed.get(values, 0),
        })
    return points


NOT_RUN = "not run: the sweep was stopped before this point started"
STOP_WAIT = 30.0  # s a stopped sweep waits for its running points to finish their recordings


@dataclass(kw_only=True)
class SweepResult:
    rows: list[dict[str, Any]]  # grid order
    points: list[dict[str, Any]]
    wall_seconds: float
    placement: list[dict[str, Any]]  # per row: where it ran, and its retries
    partial: bool  # stopped before every run was in
    not_run: int
    checks: list[Check]  # every run's checks, counts summed by name


def sweep(tasks: list[Task], keys: list[str], engine: Engine, progress: Callable[[Progress], Any] | None = None,
          stop_requested: Callable[[], bool] = lambda: False) -> SweepResult:
    """Every task through `engine`; once `stop_requested()`, the running ones stop (their files
    finished) and the result has the rows that came in."""
    start = time.perf_counter()
    check_recordings(tasks)
    outcomes: dict[int, Outcome] = {}
    failed = 0
    stopping_at: float | None = None
    engine.submit(tasks)
    while len(outcomes) < len(tasks):
        if stopping_at is None and stop_requested():
            engine.stop()
            stopping_at = time.monotonic()
        if stopping_at is not None and time.monotonic() - stopping_at > STOP_WAIT:
            break
        for outcome in engine.collect(0.2):
            outcomes[outcome.index] = outcome
            failed += bool(outcome.row["error"])
        if progress:
            progress(Progress(len(tasks), len(outcomes), failed, engine.running()))
    # a stop that came during the last run, which it cut short, leaves the sweep partial too
    partial = stopping_at is not None or stop_requested()
    ran = [outcomes[t.index] for t in tasks if t.index in outcomes and outcomes[t.index].row["error"] != NOT_RUN]
    rows = [o.row for o in ran]
    checks = combined(row.pop("checks", []) for row in rows)
    placement = [{**{k: o.row[k] for k in keys}, "seed": o.row["seed"], "worker": o.worker, "host": o.host,
                  "retries": o.retries} for o in ran]
    return SweepResult(rows=rows, points=aggregate(rows, keys), wall_seconds=time.perf_counter() - start,
                       placement=placement, partial=partial, not_run=len(tasks) - len(ran),
                       checks=checks)


def write_tables(result: SweepResult, out: Path, meta: dict[str, Any]) -> tuple[Path, Path]:
    import csv

    out.mkdir(parents=True, exist_ok=True)
    csv_path, json_path = out / "sweep.csv", out / "sweep.json"
    with open(csv_path, "w", newline="") as f:
        complete_first = sorted(result.rows, key=lambda r: bool(r["error"]))  # a failed row has fewer columns
        writer = csv.DictWriter(f, fieldnames=list(dict.fromkeys(k for r in complete_first for k in r)))
        writer.writeheader()
        writer.writerows(result.rows)
    json_path.write_text(json.dumps({**meta, "wall_seconds": result.wall_seconds, "partial": result.partial,
                                     "not_run": result.not_run, "points": result.points,
                                     "checks": [c.to_dict() for c in result.checks], "rows": result.rows,
                                     "placement": result.placement}, indent=1))
    return csv_path, json_path


def format_points(points: list[dict[str, Any]], keys: list[str]) -> str:
    head = "".join(f"{k:>16}" for k in keys)
    lines = [f"{head} {'seeds':>5} {'R_s mean':>9} {'std':>7} {'min':>7} {'max':>7} {'g':>4} {'bound run':>10} "
             f"{'sufficient':>11} {'necessary':>14} {'A/ln2':>7} {'not ok':>6}"]
    for p in points:
        nec = f"{p['R_s_necessary']:.3g}{'' if p['R_s_necessary_valid'] else ' (n/a)'}"
        lines.append("".join(f"{p[k]:>16.6g}" for k in keys)
                     + f" {p['seeds']:>5} {p['R_s_mean']:>9.4g} {p['R_s_std']:>7.3g} {p['R_s_min']:>7.4g} "
                       f"{p['R_s_max']:>7.4g} {p['g']:>4} {p['R_s_bound_run']:>10.4g} {p['R_s_sufficient']:>11.4g} "
                       f"{nec:>14} {p['data_rate']:>7.4g} {p['runs_not_ok']:>6}"
                     + (f"  [{p['label']}]" if p["label"] else ""))
    lines.append(f"sufficient: the paper's R_s with real g, {cite('inftranrate')}; necessary: {cite('necessT')}, "
                 "(n/a) where its hypotheses (M <= AJ, beta <= gamma) fail: there it bounds nothing")
    return "\n".join(lines)



def format_result(result: SweepResult, keys: list[str]) -> str:
    """What `ncs sweep` prints of a sweep over `keys`: its points, then the verdict on every check
    summed over the runs."""
    return "\n".join([format_points(result.points, keys), *format_verdict(result.checks, "guarantees, summed over the runs")])
