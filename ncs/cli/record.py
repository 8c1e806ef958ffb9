"""The recording side of the `ncs` command: `ncs analyze` and `ncs sweep`."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, TypeVar

import click

from ncs.cli import options
from ncs.cli.errors import FAILED, INCOMPLETE, INTERRUPTED, fail, finish, finish_loops
from ncs.cli.signals import StopOnSignals
from ncs.errors import ScenarioError

if TYPE_CHECKING:
    from ncs.plugins import NotAllowed
    from ncs.verdict.summary import Check

T = TypeVar("T")


@click.command()
@click.argument("mcap_file", type=click.Path(dir_okay=False))
@options.allow_plugin
@options.as_json
@click.option("--plots", "plots_dir", type=click.Path(file_okay=False), default=None,
              help="Write PNG figures (Fig. 6 (a)-(c), delay and packet-size histograms) here.")
@options.allow_violations
def analyze(mcap_file: str, as_json: bool, plots_dir: str | None, allow_violations: bool) -> None:
    """Hold a recorded run against the paper, from the MCAP file alone.

    Exits 3 if a guarantee broke in what was read, else 4 if the recording holds less than the
    whole run (damaged or out-of-order chunks, a cut file, a run stopped early)."""
    from ncs.plugins import NotAllowed
    from ncs.record.analysis import Analysis, analyze_any, file_status, format_analysis, format_loops_analysis, to_dict
    from ncs.record.mcap import RecordingError
    from ncs.runtime.local import resimulate
    try:
        a = analyze_any(mcap_file, resimulate)
    except NotAllowed as exc:
        _unreplayed(mcap_file, exc, as_json)
    except (RecordingError, ScenarioError) as exc:
        fail(str(exc))
    written: list[Path] = []
    if plots_dir is not None and not isinstance(a, Analysis):
        fail(f"--plots: {mcap_file} holds {a.recording.loops} loops; the figures are of one loop's recording "
             f"(open it in Foxglove with the layout beside it)")
    if plots_dir is not None and isinstance(a, Analysis):
        from ncs.record.plots import run_figures

        written = run_figures(a, plots_dir)
    if as_json:
        click.echo(json.dumps({**to_dict(a), "plots": [str(p) for p in written]}, indent=2))
    else:
        click.echo(format_analysis(a) if isinstance(a, Analysis) else format_loops_analysis(a))
        for p in written:
            click.echo(f"wrote {p}")
    if isinstance(a, Analysis):
        finish(a.summary.broken, allow_violations)
    else:
        finish_loops(a.summary, allow_violations)
    if not a.recording.complete:
        note = file_status(a)["note"]
        click.echo(f"ncs: the recording holds less than the whole run ({note}); exit {INCOMPLETE}", err=True)
        sys.exit(INCOMPLETE)


def _unreplayed(mcap_file: str, refused: NotAllowed, as_json: bool) -> NoReturn:
    """What a recording whose scheme's module was not imported says without it (the file, its ticks),
    then the refusal (what was not imported, how to allow it): exit 2, nothing held against a bound."""
    from ncs.record.analysis import unreplayed_status
    from ncs.record.mcap import RecordingError

    try:
        status = unreplayed_status(mcap_file)
    except RecordingError as exc:
        fail(str(exc))
    if as_json:
        click.echo(json.dumps({"file": status, "summary": None, "not_imported": [refused.module]}, indent=2))
    else:
        click.echo(f"{status['path']}: {status['bytes']} bytes, {status['messages']} messages, {status['ticks']} "
                   f"ticks; {status['note']}\nnot replayed: no guarantee was checked, since module "
                   f"{refused.module!r} was not imported")
    fail(str(refused))


@click.command()
@options.scenario_file
@click.option("--set", "assignments", multiple=True, metavar="KEY=START:STOP:N|KEY=VALUE",
              help="An axis of the grid (N values, ends included) or a fixed override (repeatable).")
@click.option("--seeds", type=click.IntRange(min=1), default=1, show_default=True,
              help="Runs per grid point, seeds scenario.seed, scenario.seed + 1, ...")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=1, show_default=True,
              help="Worker processes on this machine (without --cluster).")
@click.option("--cluster", default=None, metavar="ADDRESS|local[:N]",
              help="Run every point as a task on this Dask scheduler (tcp://HOST:PORT), or on a LocalCluster "
                   "of N worker processes (default one per core). --out must then be where every worker writes.")
@click.option("--runner", type=click.Choice(["sim", "up"]), default="sim", show_default=True,
              help="Each point in one process (sim), or as `ncs up`: every role its own process (up).")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Output folder [default: runs/sweep-NAME-STAMP].")
@click.option("--no-record", is_flag=True, help="Skip the per-run MCAP files (tables and plot only).")
@options.force
@options.as_json
@options.allow_violations
def sweep(scenario_file: str, assignments: tuple[str, ...], seeds: int, jobs: int, cluster: str | None, runner: str,
          out_dir: str | None, no_record: bool, force: bool, as_json: bool, allow_violations: bool) -> None:
    """Run a scenario over a grid and seeds; CSV + JSON table and the R_s-vs-gamma figure."""
    from ncs import api
    from ncs.studies import sweep as sw

    try:
        axes, fixed = [], options.forced((), force)
        for a in assignments:
            axis = sw.parse_axis(a)
            if axis is None:
                fixed.append(a)
            else:
                axes.append(axis)
        if not axes:
            raise ScenarioError("sweep: give at least one axis, e.g. --set channel.gamma=0.01:0.2:20")
        if cluster is not None and jobs != 1:
            raise ScenarioError("sweep: -j is the local pool's size; with --cluster the workers run the points "
                                "(local:N for N local workers)")
        base = api.load(scenario_file, fixed)
        from ncs.scheme import schemes

        schemes.load(base)  # a plug-in that is not allowed is the command's error, not every point's
    except ScenarioError as exc:
        fail(str(exc))
    keys = [a.key for a in axes]
    out = Path(out_dir or f"runs/sweep-{base.name}-{datetime.now().strftime('%Y%m%d-%H%M%S')}")
    result = run_engine(lambda progress, stopped: api.sweep(
        base, {a.key: a.values for a in axes}, seeds=seeds, jobs=jobs, cluster=cluster, runner=runner,
        record=None if no_record else out / "runs", progress=progress, stopped=stopped),
        math.prod(len(a.values) for a in axes) * seeds).result
    meta = {"scenario": base.name, "file": scenario_file, "axes": {a.key: list(a.values) for a in axes},
            "fixed": fixed, "seeds": seeds, "jobs": jobs, "cluster": cluster, "runner": runner,
            "duration": base.duration}
    csv_path, json_path = sw.write_tables(result, out, meta)
    figures = _figures(result.points, keys, out, f"{base.name}: {seeds} seed(s) x {base.duration:g} s per point")
    cpu = sum(r.get("cpu_seconds", 0.0) for r in result.rows)
    retries = sum(p["retries"] for p in result.placement)
    files = [str(p) for p in (csv_path, json_path, *figures)]
    if as_json:
        click.echo(json.dumps({"points": result.points, "checks": [c.to_dict() for c in result.checks],
                               "wall_seconds": result.wall_seconds, "cpu_seconds": cpu,
                               "partial": result.partial, "not_run": result.not_run, "retries": retries,
                               "failed": [r for r in result.rows if r["error"]], "placement": result.placement,
                               "files": files}, indent=2))
    else:
        click.echo(sw.format_result(result, keys))
        where = f"on {cluster}" if cluster else f"with {jobs} job(s)"
        click.echo(f"{len(result.rows)} runs in {result.wall_seconds:.3g} s wall {where} (the runs used {cpu:.3g} s "
                   f"of CPU; {retries} retried after a lost worker); wrote " + ", ".join(files))
    failed = [r for r in result.rows if r["error"]]
    for r in failed:
        click.echo(f"ncs sweep: {dict((k, r[k]) for k in keys)} seed {r['seed']} failed: {r['error']}", err=True)
    end_of_runs(result.rows, result.checks, result.partial, allow_violations, f", {result.not_run} not run",
                "their rows say why")


def end_of_runs(rows: list[dict[str, Any]], checks: list[Check], partial: bool, allow_violations: bool,
                partial_note: str, failed_note: str) -> None:
    """How a command of many runs (`ncs sweep`, `ncs compare`) exits: interrupted, some runs failed,
    a guarantee broke (3, or 0 with --allow-violations), or 0."""
    if partial:
        fail(f"interrupted: the table is partial ({len(rows)} runs in{partial_note})", INTERRUPTED)
    failed = sum(bool(r["error"]) for r in rows)
    if failed:
        fail(f"{failed} of {len(rows)} runs failed ({failed_note})", FAILED)
    broke = sum(bool(r["broken"]) for r in rows)
    finish([c for c in checks if not c.held], allow_violations, (broke, len(rows)))


def run_engine(run: Callable[[Callable[[Any], None], Callable[[], bool]], T], total: int, desc: str = "sweep") -> T:
    """`run(progress, stopped)` (an `ncs.sweep` or `ncs.compare`) with a progress bar; Ctrl-C or SIGTERM stops it with
    a partial table; a grid point's mistake is a usage error, a lost engine a failed run."""
    from tqdm import tqdm

    from ncs.errors import RunError
    from ncs.studies import sweep as sw

    with StopOnSignals().installed() as stop, \
            tqdm(total=total, desc=desc, unit="run", disable=None, file=sys.stderr) as bar:
        try:
            return run(sw.moves(bar), lambda: stop.signum is not None)  # read by the inline engine between ticks
        except ScenarioError as exc:
            fail(str(exc))
        except RunError as exc:
            fail(str(exc), FAILED)


def _figures(points: list[dict[str, Any]], keys: list[str], out: Path, title: str) -> list[Path]:
    """R_s against the first axis: one figure, or one per combination of the other axes' values."""
    from ncs.record.plots import rate_vs_key

    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for p in points:
        groups.setdefault(tuple(p[k] for k in keys[1:]), []).append(p)
    figures = []
    for others, group in groups.items():
        label = "".join(f"-{k.rsplit('.', 1)[-1]}{v:.6g}" for k, v in zip(keys[1:], others))
        where = "".join(f", {k} = {v:.6g}" for k, v in zip(keys[1:], others))
        figures.append(rate_vs_key(sorted(group, key=lambda p: p[keys[0]]), keys[0],
                                   out / f"rate_vs_{keys[0].rsplit('.', 1)[-1]}{label}.png", title + where))
    return figures
