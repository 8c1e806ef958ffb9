"""`ncs sweep`: one scenario over a grid of values and seeds, in-process, one MCAP per run.

`--set key=START:STOP:N` is an axis (N values from START to STOP, ends included); any other
`--set key=value` is applied to every run. Runs are independent, so with jobs > 1 they go to a
pool of worker processes started with "spawn" (never fork: a forked child would inherit
whatever sessions or threads the parent holds). The result is one row per run and one point per
grid value (R_s over seeds: mean, spread) with the theory values of that point.
"""

from __future__ import annotations

import copy
import itertools
import math
import statistics
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ncs import scenario
from ncs.errors import ScenarioError
from ncs.record.report import Check, broken_guarantees, combined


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
    return Axis(key.strip(), values)


@dataclass(frozen=True)
class Task:
    """One run of the sweep; plain data, so it pickles to a spawned worker."""

    index: int
    data: dict[str, Any]  # the scenario's TOML data with the fixed overrides applied
    text: str  # the scenario file as written, for the recording's metadata
    point: tuple[tuple[str, float], ...]  # this run's axis values
    seed: int
    record: str | None  # MCAP path, or None to skip recording


def tasks_for(data: dict[str, Any], text: str, axes: list[Axis], seeds: int,
              record_dir: Path | None) -> list[Task]:
    base_seed = int(data.get("seed", 1))
    name = str(data.get("name", "scenario"))
    grid = list(itertools.product(*(a.values for a in axes)))
    out: list[Task] = []
    for values in grid:
        point = tuple((a.key, v) for a, v in zip(axes, values))
        for i in range(seeds):
            seed = base_seed + i
            path = None
            if record_dir is not None:
                label = "-".join(f"{k.rsplit('.', 1)[-1]}{v:.6g}" for k, v in point)
                path = str(record_dir / f"{name}-{label}-seed{seed}.mcap")
            out.append(Task(len(out), data, text, point, seed, path))
    return out


def scenario_of(task: Task) -> scenario.Scenario:
    data = copy.deepcopy(task.data)
    for key, value in task.point:
        scenario.apply_overrides(data, [f"{key}={value!r}"])
    data["seed"] = task.seed
    return scenario.from_dict(data, f"sweep point {dict(task.point)}, seed {task.seed}")


def run_task(task: Task) -> dict[str, Any]:
    """Run one point (in a worker or inline): its table row, with its checks under "checks"."""
    from ncs.plants.model import design_for
    from ncs.record.mcap import Recorder
    from ncs.runtime.local import simulate

    sc = scenario_of(task)
    cpu = time.process_time()
    design = design_for(sc)
    if task.record is None:
        result = simulate(design)
    else:
        with Recorder(task.record, design, task.text) as rec:
            result = simulate(design, [rec.observe])
    # CPU time beside the sweep's wall time says what a shared machine's load did to it
    return {**row_of(task, result.summary), "cpu_seconds": time.process_time() - cpu,
            "checks": result.summary["checks"]}


def row_of(task: Task, s: dict[str, Any]) -> dict[str, Any]:
    """A run's table row; rates summed over the channel modes (the pendulum has one)."""
    modes = s["modes"]

    def total(pick: Callable[[dict[str, Any]], Any]) -> float:
        return sum(_float(pick(m)) for m in modes)

    return {
        **dict(task.point), "seed": task.seed, "duration": s["duration"],
        "R_s": s["R_s"], "R_tr": s["R_tr"], "packets": s["packets"], "payload_bits": s["payload_bits"],
        "g": "/".join(str(m["g"]) for m in modes), "J": "/".join(f"{m['J']:.6g}" for m in modes),
        "R_s_bound_run": total(lambda m: m["R_s_bound_run"]),
        "R_s_bound_finite": total(lambda m: m["R_s_bound_finite"]),
        "inftranrate": total(lambda m: m["theory"]["inftranrate"]["value"]),
        "necessT": total(lambda m: m["theory"]["necessT"]["value"]),
        "necessT_valid": all(m["theory"]["necessT"]["valid"] for m in modes),
        "data_rate": total(lambda m: m["theory"]["A/ln2"]["value"]),
        "ok": s["ok"], "broken": "; ".join(c.name for c in broken_guarantees(s)),
        "digest": s["digest"], "mcap": task.record or "",
    }


def _float(v: Any) -> float:
    return float(v)  # the theory dicts write inf as the string "inf"


def run_all(tasks: list[Task], jobs: int, progress: Callable[[int], Any] | None = None) -> Iterator[dict[str, Any]]:
    """Every task's row, in completion order; `progress(1)` after each."""
    if jobs <= 1:
        for task in tasks:
            row = run_task(task)
            if progress:
                progress(1)
            yield row
        return
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(jobs) as pool:
        for row in pool.imap_unordered(run_task, tasks, chunksize=1):
            if progress:
                progress(1)
            yield row


def aggregate(rows: list[dict[str, Any]], keys: list[str]) -> list[dict[str, Any]]:
    """One point per grid value: R_s over seeds (mean, std, min, max) and that point's theory."""
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(tuple(row[k] for k in keys), []).append(row)
    points = []
    for values, group in sorted(groups.items()):
        rates = [r["R_s"] for r in group]
        first = group[0]
        points.append({
            **dict(zip(keys, values)), "seeds": len(group),
            "R_s_mean": statistics.fmean(rates), "R_s_std": statistics.stdev(rates) if len(rates) > 1 else 0.0,
            "R_s_min": min(rates), "R_s_max": max(rates),
            "R_tr_mean": statistics.fmean(r["R_tr"] for r in group),
            "g": first["g"], "J": first["J"],
            **{k: first[k] for k in ("R_s_bound_run", "R_s_bound_finite", "inftranrate", "necessT",
                                     "necessT_valid", "data_rate")},
            "runs_over_bound": sum(r["R_s"] > r["R_s_bound_finite"] for r in group),
            "runs_not_ok": sum(bool(r["broken"]) for r in group),
        })
    return points


@dataclass
class SweepResult:
    rows: list[dict[str, Any]]
    points: list[dict[str, Any]]
    checks: list[Check]  # every run's checks, counts summed by name
    wall_seconds: float


def sweep(tasks: list[Task], keys: list[str], jobs: int,
          progress: Callable[[int], Any] | None = None) -> SweepResult:
    start = time.perf_counter()
    rows = sorted(run_all(tasks, jobs, progress), key=lambda r: (tuple(r[k] for k in keys), r["seed"]))
    checks = combined([Check.from_dict(c) for c in row.pop("checks")] for row in rows)
    return SweepResult(rows, aggregate(rows, keys), checks, time.perf_counter() - start)


def write_tables(result: SweepResult, out: Path, meta: dict[str, Any]) -> tuple[Path, Path]:
    import csv
    import json

    out.mkdir(parents=True, exist_ok=True)
    csv_path, json_path = out / "sweep.csv", out / "sweep.json"
    with open(csv_path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(result.rows[0]))
        writer.writeheader()
        writer.writerows(result.rows)
    json_path.write_text(json.dumps({**meta, "wall_seconds": result.wall_seconds, "points": result.points,
                                     "checks": [c.to_dict() for c in result.checks], "rows": result.rows}, indent=1))
    return csv_path, json_path


def format_points(points: list[dict[str, Any]], keys: list[str]) -> str:
    head = "".join(f"{k:>16}" for k in keys)
    lines = [f"{head} {'seeds':>5} {'R_s mean':>9} {'std':>7} {'min':>7} {'max':>7} {'g':>4} {'bound run':>10} "
             f"{'inftranrate':>11} {'necessT':>14} {'A/ln2':>7} {'not ok':>6}"]
    for p in points:
        nec = f"{p['necessT']:.3g}{'' if p['necessT_valid'] else ' (n/a)'}"
        lines.append("".join(f"{p[k]:>16.6g}" for k in keys)
                     + f" {p['seeds']:>5} {p['R_s_mean']:>9.4g} {p['R_s_std']:>7.3g} {p['R_s_min']:>7.4g} "
                       f"{p['R_s_max']:>7.4g} {p['g']:>4} {p['R_s_bound_run']:>10.4g} {p['inftranrate']:>11.4g} "
                       f"{nec:>14} {p['data_rate']:>7.4g} {p['runs_not_ok']:>6}")
    lines.append("necessT (n/a): eq. necessT's hypotheses (M <= AJ, beta <= gamma) fail there; it bounds nothing")
    return "\n".join(lines)
