"""`ncs compare`: the same points (plant, channel, disturbance, seeds) through several schemes.

What the paper's thesis is about: how many bits per second the loop needs when the controller
uses the timing of events ("timing"), when it does not ("no-timing", ncs.scheme.cells), and when
the sensor samples on a schedule ("periodic", designed per point as the lowest-rate periodic
design with the same worst-case |z| as the paper's, ncs.studies.baseline). A user's scheme is a
"module:Class" among them. Every run goes through the engine of `ncs sweep`
(ncs.studies.engines: this process, a local pool, or a Dask cluster), and each is held to its own
scheme's guarantees; the result is a row per (disturbance, scheme, axis value): R_s over the seeds, packets,
bits per packet, the worst |z(t_c+)|/(rho0 J), the scheme's own rate bound over the run, and whether
every run held every guarantee.

Every point runs under the scenario's own disturbance and delays ("scenario") and under the worst
ncs has against each scheme ("worst", `worst_case`): a comparison under a benign draw alone says
nothing about what a scheme needs when the disturbance is as bad as the paper allows, and there the
ranking can flip (docs/compare.md). Each row names its disturbance, the conditions it
stands for, and the run's length H (`horizon_s`): the whole-run stamp's size (no-timing-stamp)
grows with H, so its rows' `label` names the H it was designed for; no-timing's does not.
"""

from __future__ import annotations

import itertools
import math
import statistics
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ncs import scenario
from ncs.errors import ScenarioError
from ncs.numeric.ticks import in_ticks
from ncs.paper import cite
from ncs.plants.model import design_for
from ncs.scheme import schemes as schemes_module
from ncs.scheme.design import single_event_mode
from ncs.studies.baseline import lowest_rate
from ncs.studies.sweep import NOT_RUN, Engine, Point, Progress, Task, at_point, make_task, sweep
from ncs.verdict import display
from ncs.verdict.report import delay_model, format_verdict
from ncs.verdict.summary import Check

if TYPE_CHECKING:
    import pandas
    from matplotlib.figure import Figure

SCHEMES = ("timing", "no-timing", "periodic")
DISTURBANCES = ("scenario", "worst")  # the scenario's own disturbance and delays; the worst ncs has (worst_case)
KIND = "scheme.kind"
DISTURBANCE = "disturbance"  # the run row's column naming which of DISTURBANCES it ran under
LONGEST_PERIOD = 2.0  # s: the periodic design's longest period searched (as `ncs baseline`)


@dataclass(frozen=True, kw_only=True)
class CompareRow:
    """One scheme at one axis value, over the seeds."""

    scheme: str
    key: str  # the axis, a dotted scenario key
    value: float
    disturbance: str  # "scenario" or "worst" (DISTURBANCES)
    conditions: str  # what that is here: the disturbance kind and bound, and the delay law (`conditions`)
    horizon_s: float  # H, the length of each run (s)
    seeds: int  # runs that gave a summary
    R_s_mean: float  # bit/s; nan without runs
    R_s_std: float
    R_s_min: float
    R_s_max: float
    packets: float  # mean over the runs
    bits_per_packet: str  # g of each channel mode, "/"-joined
    worst_post_ratio: float | None  # max |z(t_c+)|/(rho0 J) over the runs; None: the scheme has no such bound
    # the scheme's own rate bound over a run of length H, the one each run is held to: g (1/tau + 1/H)
    # (eq. uppertrig1234 x g, eq. nt-rate), R (1/T + 1/H) when periodic: N packets span N - 1 gaps
    bound: float
    data_rate: float  # A/ln 2, summed over the channel modes
    lost: float  # packets the channel lost, mean over the runs (channel.loss)
    delays_over_gamma: float  # packets delayed past gamma, mean over the runs
    assumptions_held: int  # runs in which every assumption of the paper held (no loss, no delay past gamma)
    designed: bool  # the scheme has a design at this point (else `error` says why: a row, not a run)
    ok: bool  # it has, every run ran and held every guarantee, and R_s stayed within `bound`
    error: str  # why not, when a run failed or the scheme has no design at this point
    label: str = ""  # what its numbers hold under: the stamp's H, the period's floor (ChannelMode.label)
    name: str = ""  # the scheme's own name (Scheme.name), which the table and figure show; "": `scheme`

    @property
    def shown(self) -> str:
        """The scheme as a person reads it: its own name, not the "module:Class" that selected it."""
        return self.name or self.scheme

    def to_dict(self) -> dict[str, Any]:
        """The row as JSON holds it: the axis key's column named by the key, nan as None."""
        out: dict[str, Any] = {"scheme": self.scheme, "name": self.shown, self.key: self.value, "disturbance": self.disturbance,
                               "conditions": self.conditions, "horizon_s": self.horizon_s}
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
    disturbances: tuple[str, ...]
    rows: tuple[CompareRow, ...]
    runs: list[dict[str, Any]]  # the sweep engine's rows, a column `scheme.kind` naming the scheme
    checks: list[Check]
    wall_seconds: float
    partial: bool

    @property
    def ok(self) -> bool:
        """Something ran, and every run of every scheme ran and held its own guarantees (a point a
        scheme has no design for is a row saying so, not a failure; a comparison of no runs shows nothing)."""
        return bool(self.runs) and not self.partial and all(r.ok for r in self.rows if r.designed)

    def row(self, scheme: str, value: float, disturbance: str | None = None) -> CompareRow:
        """The row of `scheme` at `value` under `disturbance` (default: the first run, "scenario")."""
        under = disturbance or self.disturbances[0]
        return next(r for r in self.rows if r.scheme == scheme and r.value == value and r.disturbance == under)

    @property
    def horizon_s(self) -> float:
        """H, the length of every run (the largest, should the axis be the duration itself)."""
        return max(r.horizon_s for r in self.rows)

    def to_pandas(self) -> pandas.DataFrame:
        """A row per (disturbance, scheme, axis value), as `rows` (CompareRow.to_dict); bits_per_packet
        a number (a column per channel mode, bits_per_packet1, ..., on a plant of several)."""
        return display.frame([r.to_dict() for r in self.rows])

    def plot(self) -> Figure:
        """R_s of each scheme against the axis, a panel per disturbance (ncs.record.compare_plot)."""
        from ncs.record.compare_plot import draw_compare_figure

        return draw_compare_figure(*_figure_parts(self, f"{self.scenario}: R_s of each scheme"))[0]

    def __repr__(self) -> str:
        stopped = ", stopped early" if self.partial else ""
        shown = ", ".join(dict.fromkeys(r.shown for r in self.rows))
        return (f"<ncs.Comparison {self.scenario}: {shown} against {self.key}, {len(self.rows)} rows "
                f"of {len(self.runs)} runs{stopped}, {'ok' if self.ok else 'NOT ok'}>")

    def __str__(self) -> str:
        return format_text(self)

    def _repr_html_(self) -> str:
        head = ("disturbance", "scheme", self.key, "seeds", "R_s mean (bit/s)", "its bound", "A/ln 2", "bits/packet", "ok")
        rows = [(r.disturbance, r.shown, display.number(r.value, 6), r.seeds, display.number(r.R_s_mean),
                 display.number(r.bound), display.number(r.data_rate), r.bits_per_packet,
                 "yes" if r.ok else "NO" if r.designed else f"- ({r.error})") for r in self.rows]
        return display.card(f"{repr(self)[1:-1]}; runs of H = {self.horizon_s:g} s",
                            [display.table(head, rows), f"<div>{display.verdict(self.checks)}</div>",
                             display.broken_checks(self.checks)])

    def to_dict(self) -> dict[str, Any]:
        """The comparison as JSON holds it (`ncs compare --json`)."""
        return {"scenario": self.scenario, "axis": self.key, "schemes": list(self.schemes),
                "disturbances": list(self.disturbances), "horizon_s": self.horizon_s,
                "rows": [r.to_dict() for r in self.rows], "checks": [c.to_dict() for c in self.checks],
                "wall_seconds": self.wall_seconds, "partial": self.partial, "ok": self.ok}


def parse_schemes(text: str) -> tuple[str, ...]:
    """`timing,no-timing,periodic` (or a user's module:Class among them) as a tuple, checked."""
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names or len(set(names)) != len(names):
        raise ScenarioError(f"--schemes {text!r}: name each scheme once, e.g. timing,no-timing,periodic")
    return names


def parse_disturbances(text: str) -> tuple[str, ...]:
    """`scenario,worst` (either, or both) as a tuple, checked."""
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names or len(set(names)) != len(names) or not set(names) <= set(DISTURBANCES):
        raise ScenarioError(f"--disturbance {text!r}: give scenario, worst or scenario,worst (each once)")
    return names


def worst_case(sc: scenario.Scenario) -> tuple[tuple[str, str], ...]:
    """The strongest disturbance and delay ncs has against the scheme of `sc`, as the keys that select them.

    The closed-loop adversary (`plant.disturbance.kind = "adversarial"`, ncs.roles.adversary) for
    every scheme whose w acts on the state: against an event-triggered scheme (timing, no-timing) it
    makes |z| reach J soonest and leaves the largest error at each reception, the most events;
    measured, it sends at least what the worst constant corner sends, timing and no-timing, on both
    shipped plants (docs/compare.md). A periodic scheme's rate does not depend on w, and the
    adversary pushes its |z| up as hard as the box allows. Where w enters with u (plant.fmu.w =
    "input") the adversary does not apply, and the worst constant corner ("worst") is the strongest
    there is. The channel: `channel.delay = "adversarial"`, the delay up to gamma that leaves each
    decoder its largest timing error, the longest among equals; for the built-in schemes that is
    always the longest delay D (their |t_s - q| does not depend on it, or grows with it)."""
    return (("plant.disturbance.kind", "worst" if sc.plant.w_through_u else "adversarial"),
            ("channel.delay", "adversarial"))


def conditions(sc: scenario.Scenario) -> str:
    """A run's disturbance and channel in words: "w uniform, M = 0.1; delays uniform up to gamma"."""
    d, channel = sc.plant.disturbance, sc.channel
    w = "no w" if d.kind == "none" or d.bound == 0 else f"w {d.kind}, M = {d.bound:g}"
    named = str(delay_model(channel))
    delays = {"uniform": "uniform up to gamma", "adversarial": "adversarial up to gamma", "max": "the longest within gamma",
              "fixed": f"fixed {channel.fixed} s", "trace": f"from the trace {channel.trace}"}.get(named, named)
    loss = "" if not channel.lossy else f", loss {channel.loss}"
    return f"{w}; delays {delays}{loss}"


def check_axis(base: scenario.Scenario, key: str, values: Sequence[float]) -> None:
    """Every value of the axis makes a valid scenario, or the command's error before anything runs:
    an axis that names no scenario key would run nothing and show nothing."""
    for value in values:
        try:
            at_point(base, ((key, value),))
        except ScenarioError as exc:
            if key in scenario.dotted_keys():
                raise ScenarioError(f"compare: --set {key}={value:g}: {exc}") from None
            close = scenario.closest_key(key)
            hint = f" (did you mean '{close}'?)" if close else ""
            raise ScenarioError(f"compare: the axis {key!r} is no scenario key{hint}; give the axis as --set "
                                f"{close or 'channel.gamma'}=START:STOP:N") from None


def periodic_point(base: scenario.Scenario, point: Point) -> Point:
    """The periodic design of lowest rate R/T whose |z| bound is the timing design's at this point
    (as `ncs baseline`'s "same |z| guarantee"), as the keys that select it."""
    sc = at_point(base, point)
    cm = single_event_mode(design_for(sc), "--schemes periodic")
    shortest = sc.shortest_period_ticks
    choice = lowest_rate(cm.A, cm.M, cm.gamma, sc.dt, shortest, max(shortest, in_ticks(LONGEST_PERIOD, sc.dt)),
                         cm.limits().z)
    if choice is None:
        raise ScenarioError(f"no periodic design with a period up to {LONGEST_PERIOD:g} s holds |z| within the "
                            f"timing scheme's bound {cm.limits().z:.4g}")
    return ((KIND, "periodic"), ("scheme.period", choice.period_ticks * sc.dt), ("scheme.bits", choice.bits))


def _axis_point(base: scenario.Scenario, key: str, value: float, under: str) -> Point:
    """The keys of one axis value under one disturbance: the value, after the worst case's keys for "worst"."""
    axis: Point = ((key, value),)
    return axis if under == "scenario" else (*worst_case(at_point(base, axis)), *axis)


Where = tuple[str, str, float]  # (disturbance, scheme, axis value): a row of the comparison


def plan(base: scenario.Scenario, text: str, key: str, values: Sequence[float], schemes: Sequence[str], seeds: int,
         record_dir: Path | None,
         disturbances: Sequence[str] = DISTURBANCES) -> tuple[list[Task], dict[Where, str]]:
    """The runs of every (disturbance, scheme, value, seed), each validated; and the rows that have
    no design, with why (the scheme's own ScenarioError): those are rows, not runs."""
    check_axis(base, key, values)
    scheme_names(base, schemes)  # naming no scheme is the command's error
    tasks: list[Task] = []
    undesigned: dict[Where, str] = {}
    for under, kind, value in itertools.product(disturbances, schemes, values):
        axis = _axis_point(base, key, value, under)
        point: Point = ((KIND, kind), *axis)
        try:
            if kind == "periodic":
                point = (*periodic_point(base, ((key, value),)), *axis)
            at = at_point(base, point)
            design_for(at)  # a point without a design is a row saying why, not a run
        except ScenarioError as exc:
            undesigned[(under, kind, value)] = str(exc)
            continue
        for seed in range(base.seed, base.seed + seeds):
            label = f"{kind.replace(':', '.')}-{key.rsplit('.', 1)[-1]}{value:.6g}-{under}-seed{seed}"
            tasks.append(make_task(len(tasks), at, text, point, seed,
                                   None if record_dir is None else str(record_dir / f"{base.name}-{label}.mcap"),
                                   tags=((DISTURBANCE, under),)))
    return tasks, undesigned


def scheme_names(base: scenario.Scenario, schemes: Sequence[str]) -> dict[str, str]:
    """Each scheme.kind of `schemes` and the scheme's own name (Scheme.name); a ScenarioError for one
    that names no scheme. The periodic baseline is that kind: its period and bits are chosen per point."""
    return {kind: kind if kind == "periodic" else
            schemes_module.name_of(scenario.with_values(base, {KIND: kind}, f"--schemes {kind}")) for kind in schemes}


def _bound(run: dict[str, Any]) -> float:
    """The scheme's own rate bound over the run, the one the run is held to (ncs.verdict.report):
    g (1/tau + 1/H) with the integer g sent, or (periodic) R (1/T + 1/H); a user's scheme without
    one: its sufficient rate."""
    bound = run["R_s_bound_finite"]
    return run["R_s_sufficient"] if math.isnan(bound) else bound


def _mean(runs: list[dict[str, Any]], field: str) -> float:
    """The mean of one figure over the runs that ran; NaN where none did."""
    return statistics.fmean(r[field] for r in runs) if runs else math.nan


def _over_bound(good: list[dict[str, Any]]) -> str:
    """Why a row fails although its runs held: a run's R_s above the scheme's own bound ("" if none)."""
    over = [r for r in good if not r["R_s"] <= _bound(r)]
    return "" if not over else (f"R_s {over[0]['R_s']:.4g} bit/s above its own bound {_bound(over[0]):.4g} "
                                f"(seed {over[0]['seed']}; {len(over)} of {len(good)} runs)")


def rows(runs: list[dict[str, Any]], key: str, values: Sequence[float], schemes: Sequence[str],
         undesigned: dict[Where, str], conditions_of: Callable[[str, float], str],
         horizon_of: Callable[[float], float], disturbances: Sequence[str] = DISTURBANCES,
         names: Mapping[str, str] | None = None) -> tuple[CompareRow, ...]:
    """A row per (disturbance, scheme, value), in the order asked for: the runs' figures over the
    seeds; `conditions_of(disturbance, value)` and `horizon_of(value)` say what each ran under;
    `names` the schemes' own names by scheme.kind (`scheme_names`)."""
    out = []
    for under, kind, value in itertools.product(disturbances, schemes, values):
        where = (under, kind, value)
        group = [r for r in runs if r[DISTURBANCE] == under and r[KIND] == kind and r[key] == value]
        good = [r for r in group if not r["error"]]
        errors = [r["error"] for r in group if r["error"] and r["error"] != NOT_RUN]
        over = _over_bound(good)
        error = undesigned.get(where, errors[0] if errors else over)
        rates = [r["R_s"] for r in good]
        ratios = [r["max_post_ratio"] for r in good if r["max_post_ratio"] is not None]
        nan = math.nan
        out.append(CompareRow(
            scheme=kind, key=key, value=value, disturbance=under, conditions=conditions_of(under, value),
            horizon_s=good[0]["duration"] if good else horizon_of(value), seeds=len(good),
            R_s_mean=_mean(good, "R_s"),
            R_s_std=statistics.stdev(rates) if len(rates) > 1 else (0.0 if rates else nan),
            R_s_min=min(rates, default=nan), R_s_max=max(rates, default=nan),
            packets=_mean(good, "packets"),
            bits_per_packet=good[0]["g"] if good else "", worst_post_ratio=max(ratios, default=None),
            bound=_bound(good[0]) if good else nan, data_rate=good[0]["data_rate"] if good else nan,
            lost=_mean(good, "lost"), delays_over_gamma=_mean(good, "delays_over_gamma"),
            assumptions_held=sum(bool(r["assumptions_held"]) for r in good),
            designed=where not in undesigned,
            ok=bool(good) and len(good) == len(group) and all(r["ok"] for r in good) and not over, error=error,
            label=good[0]["label"] if good else "", name=(names or {}).get(kind, kind)))
    return tuple(out)


def axis_value(sc: scenario.Scenario, key: str) -> float:
    """The scenario's own value of `key` (the one point of a comparison given no axis)."""
    node: Any = sc
    for part in key.split("."):
        node = getattr(node, part, None)
    if not isinstance(node, (int, float)) or isinstance(node, bool):
        raise ScenarioError(f"compare: {key} is not a number of the scenario; give --set {key}=START:STOP:N")
    return float(node)


def run(base: scenario.Scenario, text: str, key: str, values: Sequence[float], schemes: Sequence[str],
        seeds: int, engine: Engine, *, record_dir: Path | None = None,
        progress: Callable[[Progress], Any] | None = None, stopped: Callable[[], bool] = lambda: False,
        disturbances: Sequence[str] = DISTURBANCES) -> Comparison:
    """Every (disturbance, scheme, value, seed) of `base` through `engine` (ncs.studies.engines), and
    the rows of their runs; `text` is the scenario's file as written, for the recordings' metadata."""
    start = time.perf_counter()
    tasks, undesigned = plan(base, text, key, values, schemes, seeds, record_dir, disturbances)
    result = sweep(tasks, [DISTURBANCE, KIND, key], engine, progress, stopped)

    def point(under: str, value: float) -> scenario.Scenario:
        return at_point(base, _axis_point(base, key, value, under))

    return Comparison(scenario=base.name, key=key, values=tuple(values), schemes=tuple(schemes),
                      disturbances=tuple(disturbances),
                      rows=rows(result.rows, key, values, schemes, undesigned,
                                lambda under, value: conditions(point(under, value)),
                                lambda value: point("scenario", value).duration, disturbances,
                                scheme_names(base, schemes)),
                      runs=result.rows, checks=result.checks, wall_seconds=time.perf_counter() - start,
                      partial=result.partial)


def figure(c: Comparison, stem: Path, formats: Sequence[str], title: str) -> list[Path]:
    """R_s of each scheme against the axis, a panel per disturbance, with its own bound and the
    data-rate line (ncs.record.compare_plot); the title ends with the run length H."""
    from ncs.record.compare_plot import compare_figure

    return compare_figure(*_figure_parts(c, title), stem, formats)


def _figure_parts(c: Comparison, title: str) -> tuple[str, str, list[Any]]:
    """The figure's title (ending with the run length H), x label and panels."""
    from ncs.record.compare_plot import Panel, SchemeCurve

    panels = []
    for under in c.disturbances:
        curves = []
        for kind in c.schemes:
            rows = [c.row(kind, v, under) for v in c.values]
            curves.append(SchemeCurve(scheme=rows[0].shown, x=list(c.values), mean=[r.R_s_mean for r in rows],
                                      low=[r.R_s_min for r in rows], high=[r.R_s_max for r in rows],
                                      bound=[r.bound for r in rows], seeds=max(r.seeds for r in rows),
                                      labels=[r.label for r in rows]))
        mine = [r for r in c.rows if r.disturbance == under]
        data_rate = sorted(dict((r.value, r.data_rate) for r in mine if math.isfinite(r.data_rate)).items())
        panels.append(Panel(name=under, conditions=f"{mine[0].conditions}; H = {c.horizon_s:g} s", curves=curves,
                            data_rate=([x for x, _ in data_rate], [y for _, y in data_rate])))
    x_label = r"delay bound $\gamma$ (s)" if c.key == "channel.gamma" else c.key
    return f"{title}; runs of H = {c.horizon_s:g} s", x_label, panels


def format_text(c: Comparison) -> str:
    """What `ncs compare` prints: the rows (`format_rows`), then the verdict on every check summed over the runs."""
    return "\n".join([format_rows(c), *format_verdict(c.checks, "guarantees, summed over the runs")])


def format_rows(c: Comparison) -> str:
    """The table a person reads: a line per (disturbance, scheme, axis value), after the conditions
    each disturbance stands for and the run length H."""
    head = (f"{'disturbance':<11} {'scheme':<12} {c.key:>14} {'seeds':>5} {'R_s mean':>9} {'std':>7} {'min':>7} "
            f"{'max':>7} {'packets':>8} {'bits/pkt':>8} {'|z+|/rho0J':>10} {'bound':>8} {'A/ln2':>7} {'ok':>3}")
    # a channel worse than the paper assumes (channel.loss, delays past gamma): what it did, per row
    network = any(r.lost > 0 or r.delays_over_gamma > 0 or r.assumptions_held < r.seeds for r in c.rows)
    stated = dict.fromkeys(f"{r.disturbance}: {r.conditions}" for r in c.rows)
    lines = [f"{c.scenario}: R_s of each scheme against {c.key}, runs of H = {c.horizon_s:g} s",
             *(f"  {line}" for line in stated),
             head + (f" {'lost':>6} {'late':>6} {'held':>5}" if network else "")]
    for r in c.rows:
        ratio = "-" if r.worst_post_ratio is None else f"{r.worst_post_ratio:.3g}"
        channel = f" {r.lost:>6.3g} {r.delays_over_gamma:>6.3g} {r.assumptions_held:>5}" if network else ""
        lines.append(f"{r.disturbance:<11} {r.shown:<12} {r.value:>14.6g} {r.seeds:>5} {r.R_s_mean:>9.4g} "
                     f"{r.R_s_std:>7.3g} {r.R_s_min:>7.4g} {r.R_s_max:>7.4g} {r.packets:>8.4g} {r.bits_per_packet:>8} "
                     f"{ratio:>10} {r.bound:>8.4g} {r.data_rate:>7.4g} "
                     f"{'yes' if r.ok else 'NO' if r.designed else '-':>3}{channel}"
                     + (f"  [{r.label}]" if r.label else "") + (f"  ({r.error})" if r.error else ""))
    lines.append(f"bound: the scheme's own rate bound over a run of length H, the one each run is held to: "
                 f"g (1/tau + 1/H) with its integer g ({cite('uppertrig1234 x g')}; no-timing: docs/no-timing.md's "
                 "nt-rate), R (1/T + 1/H) for periodic (its first sample is at t = 0); a run above it is not ok; "
                 "|z+|/rho0J: the worst |z(t_c+)|/(rho0 J) (periodic: no such bound); ok -: no design there"
                 + ("; lost, late: packets lost and delayed past gamma, mean per run; held: runs in which every "
                    "assumption of the paper held" if network else ""))
    return "\n".join(lines)
