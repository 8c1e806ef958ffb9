"""`ncs compare`: the same points (plant, channel, disturbance, seeds) through several schemes.

What the paper's thesis is about: how many bits per second the loop needs when the controller
uses the timing of events ("timing"), when it does not ("no-timing", ncs.scheme.cells), and when
the sensor samples on a schedule ("periodic", designed per point as the lowest-rate periodic
design with the same worst-case |z| as the paper's, ncs.studies.baseline). A user's scheme is a
"module:Class" among them. Every run goes through the engine of `ncs sweep`
(ncs.studies.engines: this process, a local pool, or a Dask cluster), and each is held to its own
scheme's guarantees; the result is a row per (scheme, axis value): R_s over the seeds, packets,
bits per packet, the worst |z(t_c+)|/(rho0 J), the scheme's own rate bound, and whether every run
held every guarantee.
"""

from __future__ import annotations

import copy
import math
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ncs import scenario
from ncs.errors import ScenarioError
from ncs.numeric.ticks import in_ticks
from ncs.paper import cite
from ncs.plants.model import design_for
from ncs.record.summary import Check
from ncs.scheme import schemes as schemes_module
from ncs.scheme.design import single_event_mode
from ncs.studies.baseline import lowest_rate
from ncs.studies.sweep import NOT_RUN, Engine, Progress, Task, scenario_of, sweep

SCHEMES = ("timing", "no-timing", "periodic")
KIND = "scheme.kind"
LONGEST_PERIOD = 2.0  # s: the periodic design's longest period searched (as `ncs baseline`)


@dataclass(frozen=True, kw_only=True)
class CompareRow:
    """One scheme at one axis value, over the seeds."""

    scheme: str
    key: str  # the axis, a dotted scenario key
    value: float
    seeds: int  # runs that gave a summary
    R_s_mean: float  # bit/s; nan without runs
    R_s_std: float
    R_s_min: float
    R_s_max: float
    packets: float  # mean over the runs
    bits_per_packet: str  # g of each channel mode, "/"-joined
    worst_post_ratio: float | None  # max |z(t_c+)|/(rho0 J) over the runs; None: the scheme has no such bound
    bound: float  # the scheme's own rate bound: g/tau (eq. uppertrig1234 x g, eq. nt-rate), R/T when periodic
    data_rate: float  # A/ln 2, summed over the channel modes
    lost: float  # packets the channel lost, mean over the runs (channel.loss)
    delays_over_gamma: float  # packets delayed past gamma, mean over the runs
    assumptions_held: int  # runs in which every assumption of the paper held (no loss, no delay past gamma)
    designed: bool  # the scheme has a design at this point (else `error` says why: a row, not a run)
    ok: bool  # it has, and every run ran and held every guarantee
    error: str  # why not, when a run failed or the scheme has no design at this point
    label: str = ""  # what its numbers hold under: the stamp's H, the period's floor (ChannelMode.label)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"scheme": self.scheme, self.key: self.value}
        out.update({k: getattr(self, k) for k in ("seeds", "R_s_mean", "R_s_std", "R_s_min", "R_s_max", "packets",
                                                  "bits_per_packet", "worst_post_ratio", "bound", "data_rate",
                                                  "lost", "delays_over_gamma", "assumptions_held", "designed", "ok",
                                                  "error", "label")})
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in out.items()}


@dataclass(frozen=True, kw_only=True)
class Comparison:
    """`ncs.compare`'s result: a row per (scheme, axis value), every run's row, and the checks summed."""

    scenario: str
    key: str
    values: tuple[float, ...]
    schemes: tuple[str, ...]
    rows: tuple[CompareRow, ...]
    runs: list[dict[str, Any]]  # the sweep engine's rows, a column `scheme.kind` naming the scheme
    checks: list[Check]
    wall_seconds: float
    partial: bool

    @property
    def ok(self) -> bool:
        """Every run of every scheme ran and held its own guarantees (a point a scheme has no design
        for is a row saying so, not a failure)."""
        return not self.partial and all(r.ok for r in self.rows if r.designed)

    def row(self, scheme: str, value: float) -> CompareRow:
        return next(r for r in self.rows if r.scheme == scheme and r.value == value)

    def to_dict(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "axis": self.key, "schemes": list(self.schemes),
                "rows": [r.to_dict() for r in self.rows], "checks": [c.to_dict() for c in self.checks],
                "wall_seconds": self.wall_seconds, "partial": self.partial, "ok": self.ok}


def parse_schemes(text: str) -> tuple[str, ...]:
    """`timing,no-timing,periodic` (or a user's module:Class among them) as a tuple, checked."""
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names or len(set(names)) != len(names):
        raise ScenarioError(f"--schemes {text!r}: name each scheme once, e.g. timing,no-timing,periodic")
    return names


def _periodic_point(data: dict[str, Any], point: tuple[tuple[str, Any], ...]) -> tuple[tuple[str, Any], ...]:
    """The periodic design of lowest rate R/T whose |z| bound is the timing design's at this point
    (as `ncs baseline`'s "same |z| guarantee"), as the keys that select it."""
    sc = scenario_of(Task(index=0, data=data, text="", point=point, seed=1, record=None))
    cm = single_event_mode(design_for(sc), "--schemes periodic")
    shortest = sc.shortest_period_ticks
    choice = lowest_rate(cm.A, cm.M, cm.gamma, sc.dt, shortest, max(shortest, in_ticks(LONGEST_PERIOD, sc.dt)),
                         cm.limits().z)
    if choice is None:
        raise ScenarioError(f"no periodic design with a period up to {LONGEST_PERIOD:g} s holds |z| within the "
                            f"timing scheme's bound {cm.limits().z:.4g}")
    return ((KIND, "periodic"), ("scheme.period", choice.period_ticks * sc.dt), ("scheme.bits", choice.bits))


def plan(data: dict[str, Any], text: str, key: str, values: Sequence[float], schemes: Sequence[str], seeds: int,
         record_dir: Path | None, overrides: tuple[str, ...] = ()) -> tuple[list[Task], dict[tuple[str, float], str]]:
    """The runs of every (scheme, value, seed), each validated; and the (scheme, value) that have no
    design, with why (the scheme's own ScenarioError): those are rows, not runs."""
    base_seed, name = int(data.get("seed", 1)), str(data.get("name", "scenario"))
    for kind in schemes:
        if kind != "periodic":  # its period and bits are chosen per point
            checked = scenario.apply_overrides(copy.deepcopy(data), [f"{KIND}={kind!r}"])
            schemes_module.load(scenario.from_dict(checked, f"--schemes {kind}"))  # names no scheme: the command's error
    tasks: list[Task] = []
    undesigned: dict[tuple[str, float], str] = {}
    for kind in schemes:
        for value in values:
            point: tuple[tuple[str, Any], ...] = ((KIND, kind), (key, value))
            try:
                if kind == "periodic":
                    point = (*_periodic_point(data, ((key, value),)), (key, value))
                design_for(scenario_of(Task(index=0, data=data, text="", point=point, seed=base_seed, record=None)))
            except ScenarioError as exc:
                undesigned[(kind, value)] = str(exc)
                continue
            for i in range(seeds):
                label = f"{kind.replace(':', '.')}-{key.rsplit('.', 1)[-1]}{value:.6g}-seed{base_seed + i}"
                tasks.append(Task(index=len(tasks), data=data, text=text, point=point, seed=base_seed + i,
                                  record=None if record_dir is None else str(record_dir / f"{name}-{label}.mcap"),
                                  overrides=overrides))
    return tasks, undesigned


def _bound(run: dict[str, Any]) -> float:
    """The scheme's own rate bound: g/tau with the integer g sent, or (periodic) its R/T."""
    bound = run["R_s_bound_run"]
    return run["R_s_sufficient"] if math.isnan(bound) else bound


def _mean(runs: list[dict[str, Any]], field: str) -> float:
    """The mean of one figure over the runs that ran; NaN where none did."""
    return statistics.fmean(r[field] for r in runs) if runs else math.nan


def rows(runs: list[dict[str, Any]], key: str, values: Sequence[float], schemes: Sequence[str],
         undesigned: dict[tuple[str, float], str]) -> tuple[CompareRow, ...]:
    """A row per (scheme, value), in the order asked for: the runs' figures over the seeds."""
    out = []
    for kind in schemes:
        for value in values:
            group = [r for r in runs if r[KIND] == kind and r[key] == value]
            good = [r for r in group if not r["error"]]
            errors = [r["error"] for r in group if r["error"] and r["error"] != NOT_RUN]
            error = undesigned.get((kind, value), errors[0] if errors else "")
            rates = [r["R_s"] for r in good]
            ratios = [r["max_post_ratio"] for r in good if r["max_post_ratio"] is not None]
            nan = math.nan
            out.append(CompareRow(
                scheme=kind, key=key, value=value, seeds=len(good),
                R_s_mean=_mean(good, "R_s"),
                R_s_std=statistics.stdev(rates) if len(rates) > 1 else (0.0 if rates else nan),
                R_s_min=min(rates, default=nan), R_s_max=max(rates, default=nan),
                packets=_mean(good, "packets"),
                bits_per_packet=good[0]["g"] if good else "", worst_post_ratio=max(ratios, default=None),
                bound=_bound(good[0]) if good else nan, data_rate=good[0]["data_rate"] if good else nan,
                lost=_mean(good, "lost"), delays_over_gamma=_mean(good, "delays_over_gamma"),
                assumptions_held=sum(bool(r["assumptions_held"]) for r in good),
                designed=(kind, value) not in undesigned,
                ok=bool(good) and len(good) == len(group) and all(r["ok"] for r in good), error=error,
                label=good[0]["label"] if good else ""))
    return tuple(out)


def axis_data(data: dict[str, Any], key: str) -> float:
    """The scenario's own value of `key` (the one point of a comparison given no axis)."""
    sc = scenario.from_dict(copy.deepcopy(data), "compare")
    node: Any = sc
    for part in key.split("."):
        node = getattr(node, part, None)
    if not isinstance(node, (int, float)) or isinstance(node, bool):
        raise ScenarioError(f"compare: {key} is not a number of the scenario; give --set {key}=START:STOP:N")
    return float(node)


def run(name: str, data: dict[str, Any], text: str, key: str, values: Sequence[float], schemes: Sequence[str],
        seeds: int, engine: Engine, *, record_dir: Path | None = None, overrides: tuple[str, ...] = (),
        progress: Callable[[Progress], Any] | None = None, stopped: Callable[[], bool] = lambda: False) -> Comparison:
    """Every (scheme, value, seed) through `engine` (ncs.studies.engines), and the rows of their runs."""
    start = time.perf_counter()
    tasks, undesigned = plan(data, text, key, values, schemes, seeds, record_dir, overrides)
    result = sweep(tasks, [KIND, key], engine, progress, stopped)
    return Comparison(scenario=name, key=key, values=tuple(values), schemes=tuple(schemes),
                      rows=rows(result.rows, key, values, schemes, undesigned), runs=result.rows,
                      checks=result.checks, wall_seconds=time.perf_counter() - start, partial=result.partial)


def figure(c: Comparison, stem: Path, formats: Sequence[str], title: str) -> list[Path]:
    """R_s of each scheme against the axis, with its own bound and the data-rate line (ncs.record.compare_plot)."""
    from ncs.record.compare_plot import SchemeCurve, compare_figure

    curves = []
    for kind in c.schemes:
        rows = [c.row(kind, v) for v in c.values]
        curves.append(SchemeCurve(scheme=kind, x=list(c.values), mean=[r.R_s_mean for r in rows],
                                  low=[r.R_s_min for r in rows], high=[r.R_s_max for r in rows],
                                  bound=[r.bound for r in rows], seeds=max(r.seeds for r in rows),
                                  labels=[r.label for r in rows]))
    line = [(r.value, r.data_rate) for r in c.rows if math.isfinite(r.data_rate)]
    data_rate = sorted(dict(line).items())
    x_label = r"delay bound $\gamma$ (s)" if c.key == "channel.gamma" else c.key
    return compare_figure(title, x_label, curves, ([x for x, _ in data_rate], [y for _, y in data_rate]), stem, formats)


def format_rows(c: Comparison) -> str:
    """The table a person reads: a line per (scheme, axis value)."""
    head = (f"{'scheme':<12} {c.key:>14} {'seeds':>5} {'R_s mean':>9} {'std':>7} {'min':>7} {'max':>7} "
            f"{'packets':>8} {'bits/pkt':>8} {'|z+|/rho0J':>10} {'bound':>8} {'A/ln2':>7} {'ok':>3}")
    # a channel worse than the paper assumes (channel.loss, delays past gamma): what it did, per row
    network = any(r.lost > 0 or r.delays_over_gamma > 0 or r.assumptions_held < r.seeds for r in c.rows)
    lines = [f"{c.scenario}: R_s of each scheme against {c.key}",
             head + (f" {'lost':>6} {'late':>6} {'held':>5}" if network else "")]
    for r in c.rows:
        ratio = "-" if r.worst_post_ratio is None else f"{r.worst_post_ratio:.3g}"
        channel = f" {r.lost:>6.3g} {r.delays_over_gamma:>6.3g} {r.assumptions_held:>5}" if network else ""
        lines.append(f"{r.scheme:<12} {r.value:>14.6g} {r.seeds:>5} {r.R_s_mean:>9.4g} {r.R_s_std:>7.3g} "
                     f"{r.R_s_min:>7.4g} {r.R_s_max:>7.4g} {r.packets:>8.4g} {r.bits_per_packet:>8} {ratio:>10} "
                     f"{r.bound:>8.4g} {r.data_rate:>7.4g} {'yes' if r.ok else 'NO' if r.designed else '-':>3}{channel}"
                     + (f"  [{r.label}]" if r.label else "") + (f"  ({r.error})" if r.error else ""))
    lines.append(f"bound: the scheme's own rate bound, g/tau with its integer g ({cite('uppertrig1234 x g')}; no-timing: "
                 "docs/no-timing.md's nt-rate), R/T for periodic (a run of length T_run sends one sample more: R/T + R/T_run); "
                 "|z+|/rho0J: the worst |z(t_c+)|/(rho0 J) (periodic: no such bound); ok -: no design there"
                 + ("; lost, late: packets lost and delayed past gamma, mean per run; held: runs in which every "
                    "assumption of the paper held" if network else ""))
    return "\n".join(lines)
