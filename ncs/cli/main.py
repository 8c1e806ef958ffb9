"""The `ncs` command: a thin layer over the runners; errors for people, never a traceback."""

from __future__ import annotations

import gc
import importlib
import json
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from typing import Any

import click

from ncs.cli import options
from ncs.cli.errors import INTERRUPTED, fail, finish, finish_loops, located, reported
from ncs.errors import VIOLATED, ScenarioError
from ncs.paper import cite
from ncs.version import __version__


def _from_scenario(scenario_file: str, overrides: tuple[str, ...], work: Callable[[Any], Any]) -> Any:
    """Load and validate the scenario, then `work` on it; a user's mistake ends in one line, exit 2."""
    from ncs import api

    try:
        return work(api.load(scenario_file, list(overrides)))
    except ScenarioError as exc:
        fail(located(scenario_file, exc))


def _print(data: Any, as_json: bool, text: Callable[[Any], str]) -> None:
    """A result as text, or as JSON (a typed result by its to_dict, a report already a dict)."""
    click.echo(json.dumps(data.to_dict() if hasattr(data, "to_dict") else data, indent=2) if as_json else text(data))


PROGRESS_EVERY = 1000  # ticks between updates: a bar costs nothing next to the run


@contextmanager
def _progress(ticks: int, dt: float, quiet: bool) -> Iterator[list[Callable[[int, dict[str, object]], None]]]:
    """On a terminal, a bar of ticks done, simulated time and ticks/s (on stderr); nothing when
    stderr is piped or the output is JSON."""
    if quiet or not sys.stderr.isatty():
        yield []
        return
    from tqdm import tqdm

    with tqdm(total=ticks, unit="tick", desc="sim", file=sys.stderr, leave=False) as bar:
        def tick(k: int, frames: dict[str, object]) -> None:
            if (k + 1) % PROGRESS_EVERY == 0 or k + 1 == ticks:
                bar.update(k + 1 - bar.n)
                bar.set_postfix_str(f"t = {(k + 1) * dt:.6g} s", refresh=False)

        yield [tick]


# the commands of the other modules of ncs.cli, each imported when it is named (or for --help):
# `ncs role`, one process per role of every `ncs up`, then imports only its own
ELSEWHERE = {"fmu": "ncs.cli.fmu", "up": "ncs.cli.net", "role": "ncs.cli.net", "analyze": "ncs.cli.record",
             "sweep": "ncs.cli.record", "compare": "ncs.cli.compare", "figures": "ncs.cli.figures",
             "list": "ncs.cli.scenarios", "show": "ncs.cli.scenarios", "layout": "ncs.cli.layout"}


class _Commands(click.Group):
    """Ctrl-C ends any command with INTERRUPTED (click alone would say "Aborted!" and exit 1);
    the commands of ELSEWHERE join when first named."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*super().list_commands(ctx), *ELSEWHERE})

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        module = ELSEWHERE.get(cmd_name)
        if module is not None and cmd_name not in self.commands:
            found = vars(importlib.import_module(module)).values()  # the command of that name (`list` is no Python name)
            self.add_command(next(c for c in found if isinstance(c, click.Command) and c.name == cmd_name))
        return super().get_command(ctx, cmd_name)

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            fail("interrupted", INTERRUPTED)


def entry() -> None:
    """The `ncs` program (console script and `python -m ncs`). A process that loaded a plant's FMU
    ends without the interpreter's teardown, once every `finally` has freed instances and closed
    sessions: some FMU binaries corrupt the heap during that teardown (ncs.plants.fmu)."""
    try:
        main()
    except SystemExit as exit_:
        fmu = sys.modules.get("ncs.plants.fmu")
        if fmu is None or not fmu.loaded_in_this_process():
            # the command is over: the teardown's cycle collections over every object of the
            # imports (pydantic, mpmath, Zenoh) would find nothing that matters and cost ~0.1 s a
            # process, six times an `ncs up`. Frozen objects are still freed by reference count,
            # and atexit still runs, so a library that crashes at exit still shows in the exit code
            gc.freeze()
            raise
        code = exit_.code if isinstance(exit_.code, int) else 0 if exit_.code is None else 1
        if not isinstance(exit_.code, int | None):
            sys.stderr.write(f"{exit_.code}\n")
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


@click.group(cls=_Commands, context_settings={"help_option_names": ["-h", "--help"]})  # every command inherits it
@click.version_option(__version__, prog_name="ncs")
def main() -> None:
    """ncs: event-triggered control over a delayed, rate-limited channel.

    SCENARIO_FILE is a scenario's path, or the name of one ncs ships (e.g. `ncs sim pendulum`);
    a file of that name, when there is one, wins.

    Exit codes: 0 done and every guarantee held (or broke only after the channel broke an
    assumption: a packet lost, a delay past gamma), 1 the run failed, 2 a usage or scenario error,
    3 done but a guarantee broke or the plant diverged while every assumption held (0 with
    --allow-violations), 130 Ctrl-C;
    `ncs up` and a recording `ncs sim` stop as on Ctrl-C on SIGTERM (exit 143) and SIGHUP (129).
    """


@main.command()
@options.scenario
@options.record
@options.live
@options.allow_violations
def sim(scenario_file: str, overrides: tuple[str, ...], as_json: bool, record_path: str | None, force: bool,
        live_port: int | None, live_host: str, pace: float | None, wait_viewer: bool, allow_violations: bool) -> None:
    """Run every role in one process (in-memory transport) and print the summary."""
    from ncs import api
    from ncs.cli.signals import StopOnSignals, Stopped
    from ncs.verdict.report import format_loops, format_summary

    with reported(scenario_file):
        sc = api.load(scenario_file, options.forced(overrides, force))
        live = options.live_address(live_port, live_host, wait_viewer)
        if live is not None and pace is None:
            pace = 1.0  # a person follows it in real time
        # a run that writes a file or serves a view stops at a tick's end on a signal, and finishes them
        stops = StopOnSignals(at_once_before_ticks=True) if live is not None or (record_path or sc.record.mcap) else None
        # many loops or a shared network (docs/network.md): the same recorder set-up, a summary per loop
        run_of = api.simulate_network if sc.network.shared else api.simulate
        with stops.installed() if stops is not None else nullcontext(), \
                _progress(sc.ticks, sc.dt, quiet=as_json) as ticked:
            try:
                run = run_of(sc, record=record_path, live=live, pace=pace, wait_viewer=wait_viewer,
                             observers=[*([stops.check] if stops is not None else []), *ticked],
                             notify=lambda line: click.echo(line, err=True))
            except Stopped as exc:  # the recording is finished, and said so
                sys.exit(exc.code)
    if isinstance(run, api.LoopsRun):
        _print(run.summary, as_json, format_loops)
        finish_loops(run.summary, allow_violations)
    else:
        _print(run.summary, as_json, format_summary)
        finish(run.summary.broken, allow_violations)


@main.command()
@options.scenario
def theory(scenario_file: str, overrides: tuple[str, ...], as_json: bool) -> None:
    """The paper's bounds for each channel mode of a scenario, with their validity."""
    from ncs import api
    from ncs.verdict.report import format_theory

    _print(_from_scenario(scenario_file, overrides, api.theory), as_json, format_theory)


@main.command()
@options.scenario
@click.option("--schemes", default="timing,no-timing,periodic", show_default=True, metavar="KIND,KIND,...",
              help="The schemes to count loops for (scheme.kind values).")
@click.option("--duration", type=click.FloatRange(min=0, min_open=True), default=None, metavar="S",
              help="Run length T for the count and its confirmation runs (default: the scenario's duration).")
@click.option("--no-run", is_flag=True, help="Only the analytic count; no confirmation runs.")
def capacity(scenario_file: str, overrides: tuple[str, ...], as_json: bool, schemes: str, duration: float | None,
             no_run: bool) -> None:
    """How many copies of the scenario's loop its [network] carries, per scheme, confirmed by runs."""
    from ncs import api
    from ncs.studies import capacity as cap
    from ncs.studies.compare import parse_schemes

    report = _from_scenario(scenario_file, overrides,
                            lambda sc: api.capacity(sc, parse_schemes(schemes), duration=duration, run=not no_run))
    _print(report, as_json, cap.format_report)
    bad = [r.scheme for r in report.rows if not r.ok]
    if bad:
        fail(f"capacity: not confirmed for {', '.join(bad)} (the rows say why)", VIOLATED)


@main.command()
@options.scenario
def baseline(scenario_file: str, overrides: tuple[str, ...], as_json: bool) -> None:
    """Event-triggered R_s beside the lowest-rate periodic designs, all run on the same scenario."""
    from ncs.studies.baseline import compare, format_comparison

    _print(_from_scenario(scenario_file, overrides, compare), as_json, format_comparison)


@main.command()
@options.scenario
@click.option("--max-error", type=float, default=None,
              help=f"Bound on |z| to hold (default: the scenario's own {cite('lem:uperboundz')} bound).")
@click.option("--no-run", is_flag=True, help="Only search; do not confirm by running.")
def design(scenario_file: str, overrides: tuple[str, ...], as_json: bool, max_error: float | None, no_run: bool) -> None:
    """Search rho0, b and J for the lowest rate bound at the same error bound, and run both."""
    from ncs.studies.optimize import design_report, format_design

    report = _from_scenario(scenario_file, overrides, lambda sc: design_report(sc, max_error, run=not no_run))
    _print(report, as_json, format_design)
