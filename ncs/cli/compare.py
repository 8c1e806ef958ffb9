"""`ncs compare`: the same points through several schemes; a table, a figure, or JSON of `ncs.compare`."""

from __future__ import annotations

import json
from datetime import datetime
from pathlib import Path

import click

from ncs.cli import options
from ncs.cli.errors import fail
from ncs.cli.record import end_of_runs, run_engine
from ncs.errors import ScenarioError


@click.command()
@options.scenario_file
@click.option("--set", "assignments", multiple=True, metavar="KEY=START:STOP:N|KEY=VALUE",
              help="The axis (N values, ends included; one at most) or a fixed override (repeatable). "
                   "Without an axis: the scenario's own channel.gamma.")
@click.option("--seeds", type=click.IntRange(min=1), default=1, show_default=True,
              help="Runs per point and scheme, seeds scenario.seed, scenario.seed + 1, ...")
@click.option("--schemes", default="timing,no-timing,periodic", show_default=True, metavar="KIND,KIND,...",
              help="The schemes to run (scheme.kind values; a user's as module:Class).")
@click.option("--disturbance", "disturbances", default="scenario,worst", show_default=True,
              metavar="scenario,worst",
              help="Run every point under the scenario's own disturbance and delays, under the worst ncs has "
                   "against each scheme (the closed-loop adversary and the adversarial channel), or both.")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=1, show_default=True,
              help="Worker processes on this machine (without --cluster).")
@click.option("--cluster", default=None, metavar="ADDRESS|local[:N]",
              help="Run every point as a task on this Dask scheduler, or on a LocalCluster of N workers.")
@click.option("--runner", type=click.Choice(["sim", "up"]), default="sim", show_default=True,
              help="Each run in one process (sim), or as `ncs up`: every role its own process (up).")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Folder for compare.json and the figure [default: runs/compare-NAME-STAMP].")
@click.option("--record", "record", is_flag=True, help="Also write one MCAP per run, in OUT/runs.")
@options.force
@options.as_json
@options.allow_violations
def compare(scenario_file: str, assignments: tuple[str, ...], seeds: int, schemes: str, disturbances: str, jobs: int,
            cluster: str | None, runner: str, out_dir: str | None, record: bool, force: bool, as_json: bool,
            allow_violations: bool) -> None:
    """R_s of each scheme on the same plant, channel, disturbance and seeds, against one axis: the
    paper's timing scheme, no-timing (t_s sent as tolerance cells since the last packet) and periodic
    sampling, by default; each point under the scenario's disturbance and under the worst one for each
    scheme."""
    from ncs import api
    from ncs.studies import compare as cmp
    from ncs.studies import sweep as sw

    try:
        axes = [a for a in map(sw.parse_axis, assignments) if a is not None]
        fixed = options.forced(tuple(a for a in assignments if sw.parse_axis(a) is None), force)
        if len(axes) > 1:
            raise ScenarioError("compare: one axis at most (--set KEY=START:STOP:N once); use ncs sweep for grids")
        kinds = cmp.parse_schemes(schemes)
        unders = cmp.parse_disturbances(disturbances)
        base = api.load(scenario_file, fixed)
    except ScenarioError as exc:
        fail(str(exc))
    out = Path(out_dir or f"runs/compare-{base.name}-{datetime.now().strftime('%Y%m%d-%H%M%S')}")
    axis = {axes[0].key: list(axes[0].values)} if axes else None
    points = len(axes[0].values) if axes else 1
    result = run_engine(lambda progress, stopped: api.compare(
        base, axis, schemes=kinds, seeds=seeds, jobs=jobs, cluster=cluster, runner=runner,
        record=out / "runs" if record else None, progress=progress, stopped=stopped, disturbances=unders),
        points * len(kinds) * len(unders) * seeds, "compare")
    out.mkdir(parents=True, exist_ok=True)
    table = out / "compare.json"
    table.write_text(json.dumps({**result.to_dict(), "runs": result.runs}, indent=1, default=str))
    title = f"{base.name}: R_s of each scheme, {seeds} seed(s) per point"
    files = [table, *cmp.figure(result, out / "compare", ("png", "pdf", "csv"), title)]
    if as_json:
        click.echo(json.dumps({**result.to_dict(), "files": [str(p) for p in files]}, indent=2))
    else:
        click.echo(cmp.format_text(result))
        click.echo(f"{len(result.runs)} runs in {result.wall_seconds:.3g} s; wrote " + ", ".join(map(str, files)))
    if not result.runs and not result.partial:  # every row without a design: nothing held, nothing was shown
        fail(f"compare: nothing ran: no scheme has a design at any point ({result.rows[0].error})")
    end_of_runs(result.runs, result.checks, result.partial, allow_violations, "", "compare.json's runs say why")
