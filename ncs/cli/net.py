"""`ncs up` and `ncs role`: the distributed run, over Zenoh. Thin: the work is in ncs.launcher/ncs.node."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING

import click

from ncs.cli import options, signals
from ncs.cli.errors import fail, finish, reported
from ncs.runtime.placement import CHOICES as PLACEMENTS
from ncs.runtime.placement import FEW
from ncs.runtime.timing import JOIN_TIMEOUT, STALL_TIMEOUT

if TYPE_CHECKING:
    from ncs.api import LoopsRun
    from ncs.verdict.summary import RunSummary, Transport


def _progress() -> Callable[[int, int, float], None] | None:
    """Ticks, simulated time and ticks/s on one line of a terminal; nothing when not a TTY."""
    if not sys.stderr.isatty():
        return None
    shown = [0.0]

    def show(tick: int, ticks: int, elapsed: float) -> None:
        if elapsed - shown[0] < 0.1:
            return
        shown[0] = elapsed
        rate = tick / elapsed if elapsed > 0 else 0.0
        sys.stderr.write(f"\r  tick {tick}/{ticks}  {rate:,.0f} ticks/s  ")
        sys.stderr.flush()

    return show


def _started(run_id: str, endpoints: list[str]) -> None:
    click.echo(f"ncs up: run {run_id} started (router {', '.join(endpoints)})", err=True)


def _waiting_for(role: str, command: str, endpoints: list[str]) -> None:
    click.echo(f"ncs up: waiting for {role}; on its host run: {command}  (router at {', '.join(endpoints)})", err=True)


def _secret(secret_file: str | None, create: bool) -> bytes | None:
    """The run's secret from --secret-file (created 0600 with a new secret if `create` and missing)
    or else from NCS_RUN_SECRET, which is then taken out of this process's environment (the
    children it starts do not need it); None if neither."""
    from ncs.transport import zenoh as zt

    from_env = os.environ.pop(zt.SECRET_ENV, None)
    try:
        if secret_file is not None:
            if create and not os.path.exists(secret_file):
                zt.write_secret_file(secret_file, zt.new_secret())
            return zt.read_secret_file(secret_file)
        return zt.secret_from_hex(from_env, zt.SECRET_ENV) if from_env is not None else None
    except (zt.TransportError, OSError) as exc:
        fail(str(exc))


def format_up(summary: RunSummary) -> str:
    """`ncs sim`'s summary, then what only a distributed run has: real-time figures, transport."""
    from ncs.verdict.report import format_check, format_summary

    lines = [format_summary(summary)]  # its verdict counts a real-time run's wall-clock checks too
    rt = summary.realtime
    if rt:
        lines.append(f"real time: lateness p50 {rt.lateness_p50 * 1e3:.3g} ms, p99 {rt.lateness_p99 * 1e3:.3g} ms, "
                     f"max {rt.lateness_max * 1e3:.3g} ms; {rt.packets} packets, longest wall-clock delay "
                     f"{rt.delay_max * 1e3:.4g} ms")
        lines += [format_check(c) for c in rt.checks]
    if summary.transport:
        lines.append(_transport_line(summary.transport))
    return "\n".join(lines)


def format_up_loops(run: LoopsRun) -> str:
    """`ncs sim`'s summary of many loops, then the transport's line."""
    from ncs.verdict.report import format_loops

    return "\n".join([format_loops(run.summary), *([_transport_line(run.transport)] if run.transport else [])])


def _transport_line(tr: Transport) -> str:
    dropped = tr.dropped
    return (f"transport: run {tr.run_id}, {tr.ticks_per_s:,.0f} ticks/s over {tr.wall_s:.3g} s; "
            + (f"dropped {dropped}" if dropped else "no message dropped"))


def _free_to_serve(host: str, port: int) -> int:
    """`port` if this machine can listen on it now (0: a free one, chosen here), for the recorder
    to serve on; else a usage error before any process starts."""
    import socket

    try:
        with socket.create_server((host, port)) as probe:
            return int(probe.getsockname()[1])
    except OSError as exc:
        fail(f"--live: cannot serve on {host}:{port} ({exc.strerror or exc}); choose another port")


@click.command()
@options.scenario
@options.run_id
@click.option("--listen", multiple=True, metavar="ENDPOINT",
              help="Router endpoint for roles on other hosts, e.g. tcp/10.0.0.1:7447 (with --remote, default: "
                   "a free port on 127.0.0.1). Without --listen and --remote the run opens no TCP port.")
@click.option("--remote", multiple=True, type=options.role_name,
              help="A role started on another host with `ncs role … --connect`; not spawned here.")
@click.option("--stall-timeout", default=STALL_TIMEOUT, show_default=True, metavar="S",
              help="Seconds without progress before the run is called stalled.")
@click.option("--join-timeout", default=JOIN_TIMEOUT, show_default=True, metavar="S",
              help="Seconds for every role to be ready.")
@click.option("--secret-file", metavar="PATH", default=None,
              help="The run's secret (hex, mode 0600), created if missing; copy it to the hosts of --remote "
                   "roles. Default: NCS_RUN_SECRET, else a new secret the spawned roles get privately.")
@click.option("--placement", type=click.Choice(PLACEMENTS), default="auto", show_default=True,
              help="Where the local roles run: split puts the loop's four roles on one CPU and the recorder on "
                   "the others (one wake-up per hand-over on the same CPU); auto splits on 2 to "
                   f"{FEW} CPUs when the run is in windows (not in real time); off leaves it to the OS.")
@options.record
@options.live
@options.keep_time
@options.allow_violations
def up(scenario_file: str, overrides: tuple[str, ...], as_json: bool, run_id: str | None, listen: tuple[str, ...],
       remote: tuple[str, ...], stall_timeout: float, join_timeout: float, secret_file: str | None,
       record_path: str | None, force: bool, live_port: int | None, live_host: str, pace: float | None, wait_viewer: bool,
       sched_fifo: int | None, mlock: bool, allow_violations: bool, placement: str) -> None:
    """Run every role as its own process over Zenoh and print the summary (as `ncs sim` does).

    With --live, the recorder serves the run over the Foxglove WebSocket protocol while it goes
    on (held to real time unless --pace says otherwise); with --wait-viewer, the run starts once a
    viewer has subscribed. Ctrl-C (exit 130), SIGTERM (143) and SIGHUP (129) stop every role, finish
    the recording and remove the run's folder.

    Not protected (docs/distributed.md, "Who can speak in a run"): other users cannot join or
    forge the run, but a process of your own user can read the run's secret (from
    /proc/<pid>/environ of a role) and forge anything, the summary included; and --live is
    readable by every local user (the Foxglove server has no login)."""
    import json

    from ncs import api
    from ncs.transport import zenoh as zt

    secret = _secret(secret_file, create=True)
    if remote and secret is None:
        fail("--remote: the remote roles need the run's secret: add --secret-file PATH (created if missing; "
             "copy it to their hosts) or set NCS_RUN_SECRET (hex) on every host")
    hint = f"--secret-file {secret_file}" if secret_file else f"(with {zt.SECRET_ENV} as set here)"
    live = options.live_address(live_port, live_host, wait_viewer)
    live = None if live is None else (live[0], _free_to_serve(*live))
    if live is not None and pace is None:
        pace = 1.0  # a person follows it in real time
    progress = _progress()
    try:
        with signals.raising(), reported(scenario_file):
            sc = api.load(scenario_file, options.forced(overrides, force))
            api.check_wait_viewer(sc, wait_viewer)
            if live is not None:
                when = "once a viewer has subscribed (--wait-viewer)" if wait_viewer else "once it starts"
                click.echo(f"serving the run live on ws://{live[0]}:{live[1]} {when} "
                           "(Foxglove: Open connection)", err=True)
            run = api.up(sc, record=record_path, run_id=run_id, listen=listen, remote=remote,
                         stall_timeout=stall_timeout, join_timeout=join_timeout, secret=secret, secret_hint=hint,
                         live=live, pace=pace, wait_viewer=wait_viewer, progress=progress, on_start=_started,
                         on_waiting=_waiting_for, placement=placement, sched_fifo=sched_fifo, mlock=mlock)
    except signals.Stopped as exc:
        fail(f"interrupted by {exc.signal}: every role stopped", exc.code)
    finally:
        if progress is not None:
            sys.stderr.write("\r\033[K")
    if isinstance(run, api.LoopsRun):  # many loops (docs/network.md)
        loops = {**run.summary.to_dict(), "transport": None if run.transport is None else run.transport.to_dict()}
        click.echo(json.dumps(loops, indent=2) if as_json else format_up_loops(run))
    else:
        click.echo(json.dumps(run.summary.to_dict(), indent=2) if as_json else format_up(run.summary))
        if run.recording is not None:
            click.echo(f"recorded to {run.recording}", err=True)
    for warning in run.warnings:  # after the result, never instead of it: the exit code is the run's
        click.echo(warning, err=True)
    finish(run.summary.broken, allow_violations)


@click.command()
@click.argument("name", type=options.role_name)
@click.argument("scenario_file", type=click.Path(dir_okay=False), required=False)
@options.allow_plugin
@options.overrides
@options.run_id
@click.option("--connect", multiple=True, default=("tcp/127.0.0.1:7447",), show_default=True, metavar="ENDPOINT",
              help="The run's router (`ncs up` prints it).")
@click.option("--join-timeout", default=JOIN_TIMEOUT, show_default=True, metavar="S",
              help="Seconds to wait for the rest of the run.")
@click.option("--listen", multiple=True, metavar="ENDPOINT",
              help="Own endpoint for direct links from other roles (makes this role a Zenoh peer).")
@click.option("--peer", "peers", multiple=True, metavar="ENDPOINT",
              help="Another role's --listen endpoint to link to directly (needs --listen).")
@click.option("--secret-file", metavar="PATH", default=None,
              help="The run's secret (a 0600 file, as `ncs up --secret-file` wrote it). Default: NCS_RUN_SECRET.")
@options.keep_time
@click.option("--managed", is_flag=True, hidden=True)
@click.option("--cpus", type=options.cpu_list, hidden=True, default="",
              help="The CPUs this role runs on once it is up, e.g. 0,1 (`ncs up --placement`); default anywhere.")
@click.option("--spec", "spec_file", hidden=True, default=None, help="The run spec `ncs up` wrote (its local roles).")
def role(name: str, scenario_file: str | None, overrides: tuple[str, ...], run_id: str | None,
         connect: tuple[str, ...], join_timeout: float, listen: tuple[str, ...], peers: tuple[str, ...],
         secret_file: str | None, sched_fifo: int | None, mlock: bool, managed: bool, cpus: frozenset[int],
         spec_file: str | None) -> None:
    """Run one role of a distributed run in this process (the others may be on other hosts).

    SCENARIO_FILE and --set must give the scenario of the run's `ncs up`: it refuses a role whose
    validated scenario differs."""
    from ncs import scenario
    from ncs.plants.model import design_for, linear_model_elsewhere
    from ncs.runtime.keeptime import KeepTime
    from ncs.runtime.node import NodeOptions, run_node
    from ncs.runtime.roster import parse_member
    from ncs.runtime.spec import RunSpec
    from ncs.scheme import design as design_mod

    if run_id is None:
        fail("--run-id is required: use the one `ncs up` printed")
    if peers and not listen:
        fail("--peer needs --listen: a Zenoh peer without a listener is not heard by the others")
    if (scenario_file is None) == (spec_file is None) or (spec_file is not None and overrides):
        fail("give the run's scenario file (and its --set options), as `ncs up` printed them")
    with reported(scenario_file or str(spec_file)):
        if spec_file is not None:  # started by `ncs up`: the scenario it validated, no TOML read here
            spec = RunSpec.read(spec_file)
            sc, text = spec.scenario, spec.text
        else:
            sc, text = scenario.load(str(scenario_file), list(overrides))
        # the rules that need the modes, checked before joining the run (a mistake in the file is
        # named first); only the plant's process loads an FMU plant's binary (ncs.plants.model)
        plant = parse_member(name)[0] == "plant"
        design = design_for(sc) if plant else design_mod.build(sc, linear_model_elsewhere(sc, check=False))
        secret = _secret(secret_file, create=False)
        if secret is None:
            fail("the run's secret is missing: set NCS_RUN_SECRET (hex) or give --secret-file PATH, "
                 "the secret of the run's `ncs up`")
        KeepTime(sched_fifo, mlock).apply()  # before the session opens: its threads inherit the policy
        code = run_node(name, design, text, NodeOptions(str(run_id), connect, managed, join_timeout, listen, peers,
                                                        secret, cpus))
    sys.exit(code)
