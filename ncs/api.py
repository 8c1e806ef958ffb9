"""ncs as a Python library: load a scenario, run it (in this process or as `ncs up`), open a
recording, sweep a grid, ask for the theory. The `ncs` command is a layer of parsing and printing
over these functions; each returns a typed value, never prints, and raises `ScenarioError`
(a user's mistake, naming the key) or `RunError` (the run failed).

    import ncs
    run = ncs.simulate(ncs.load("pendulum", {"channel.gamma": 0.05}))
    run.summary.R_s, run.summary.digest, run.ok
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import numbers
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, SupportsFloat, cast

from ncs import scenario as scenario_module
from ncs.errors import ScenarioError
from ncs.runtime.timing import JOIN_TIMEOUT, STALL_TIMEOUT
from ncs.scenario import Scenario
from ncs.verdict import display
from ncs.verdict import summary as summary_module
from ncs.verdict.report import format_summary, theory_report
from ncs.verdict.summary import Check, LoopsSummary, RunSummary, Transport

if TYPE_CHECKING:
    import pandas
    from matplotlib.figure import Figure

    from ncs.record.mcap import LoopsRecorder, Recorder
    from ncs.record.trace import Trace
    from ncs.runtime.local import Loops
    from ncs.scheme.design import Design
    from ncs.studies.capacity import CapacityReport
    from ncs.studies.compare import Comparison
    from ncs.studies.sweep import Progress, SweepResult
    from ncs.transport.memory import Observer


@dataclass(frozen=True, kw_only=True)
class Run:
    """One run's result: its summary (figures, checks, digest), and its ticks when asked for."""

    summary: RunSummary
    planned: int  # ticks the scenario asked for; fewer ran when a recording was cut or stopped
    trace: Trace | None = None
    recording: Path | None = None
    warnings: tuple[str, ...] = ()  # what went wrong after the result was in (ncs up: a session that did not close)

    @property
    def checks(self) -> list[Check]:
        """Every guarantee with its counts (a real-time run's wall-clock ones last)."""
        return list(self.summary.all_checks)

    @property
    def ok(self) -> bool:
        """The run completed and every guarantee held."""
        return self.summary.ticks == self.planned and self.summary.ok

    def _kept(self) -> Trace:
        if self.trace is None:
            raise ValueError("this run kept no trace: run it with ncs.simulate(..., trace=True)")
        return self.trace

    def to_pandas(self) -> pandas.DataFrame:
        """One row per tick (ncs.record.trace.Trace.to_pandas); the run must have a trace."""
        display.pandas_module()
        return self._kept().to_pandas()

    def plot(self) -> Figure:
        """Each channel mode's |z| against J and rho0 J, with the packets sent, over the plant's states
        (ncs.plot.run.trace_figure); the run must have a trace."""
        from ncs.plot.run import trace_figure

        return trace_figure(self.summary, self._kept())

    def __repr__(self) -> str:
        s = self.summary
        return (f"<ncs.Run {s.scenario}, scheme {s.scheme}: {s.ticks} of {self.planned} ticks, R_s {s.R_s:.4g} bit/s, "
                f"{'ok' if self.ok else 'NOT ok'}, digest {s.digest}>")

    def __str__(self) -> str:
        return format_summary(self.summary)

    def _repr_html_(self) -> str:
        return display.run_card(self.summary, self.planned, self.ok)


def _toml_value(key: str, value: Any) -> str:
    """A Python value as the TOML text `--set KEY=VALUE` reads (floats to the last bit)."""
    value = _plain(key, value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(key, v) for v in value) + "]"
    if isinstance(value, float):
        return repr(float(value)) if math.isfinite(value) else "nan" if math.isnan(value) else \
            ("inf" if value > 0 else "-inf")
    if isinstance(value, int):
        return str(int(value))
    if isinstance(value, str):
        return json.dumps(str(value))  # a JSON string is a TOML string
    raise ScenarioError(f"{key}: give a number, a string or a list (a table key by key, as {key}.NAME), "
                        f"not a {type(value).__name__}")


def _plain(key: str, value: Any) -> Any:
    """A numpy scalar or array, a Decimal, a Fraction or UTF-8 bytes as the Python value it is
    exactly (numpy.float32(0.1) is the float 0.10000000149011612); a ScenarioError naming `key`
    when there is none (Decimal("0.1") is no binary float: give 0.1)."""
    if isinstance(value, (bytes, bytearray)):
        try:
            return bytes(value).decode()
        except UnicodeDecodeError:
            raise ScenarioError(f"{key}: bytes that are not UTF-8 text; give a str or a number") from None
    if isinstance(value, (bool, int, float, str, list, tuple)):
        return value
    if getattr(value, "ndim", None) == 0 and hasattr(value, "item"):  # a numpy scalar, or a 0-d array
        return value.item()
    if hasattr(value, "tolist"):  # a numpy array
        return value.tolist()
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Number):  # Decimal, Fraction: a float only if it is one exactly
        try:
            near = float(cast(SupportsFloat, value))
        except TypeError:  # a complex number: no key takes one
            return value
        if near != value:
            raise ScenarioError(f"{key}: the {type(value).__name__} {value} is no binary floating-point number; "
                                f"give the float {near!r} if that is what is meant")
        return near
    return value


def _named_classes(overrides: Mapping[str, Any]) -> dict[str, Any]:
    """`overrides` with each class given as the value of a key that takes one (`{"scheme.kind": MyScheme}`,
    a subclass of ncs.Scheme) as its "module:Class", and that module allowed (ncs.plugins): the class
    given is what this process and those it starts run. A class of another base is refused, nothing allowed."""
    from ncs import plugins as plugins_module
    from ncs.network.delay import DelayLaw
    from ncs.network.loss import LossLaw
    from ncs.network.models import NetworkModel
    from ncs.plants.disturbance import DisturbanceLaw
    from ncs.scheme.schemes import Scheme

    bases: dict[str, type] = {  # the keys whose value may be a class, and its base
        "scheme.kind": Scheme, "plant.disturbance.kind": DisturbanceLaw, "network.kind": NetworkModel,
        "channel.delay.kind": DelayLaw, "channel.loss.kind": LossLaw}
    out = dict(overrides)
    for key, value in out.items():
        if isinstance(value, type) and key in bases:
            if not issubclass(value, bases[key]):
                raise ScenarioError(f"{key}: {value.__qualname__} is not a subclass of ncs.{bases[key].__name__}")
            out[key], module = plugins_module.named(value)
            plugins_module.allow([module], key)
    return out


def assignments(overrides: Mapping[str, Any] | None) -> list[str]:
    """`{"channel.gamma": 0.05}` -> `["channel.gamma=0.05"]`, what `ncs ... --set` takes."""
    return [f"{key}={_toml_value(key, value)}" for key, value in (overrides or {}).items()]


def load(source: str | Path | Mapping[str, Any], overrides: Mapping[str, Any] | Sequence[str] | None = None,
         plugins: Sequence[str] = ()) -> Scenario:
    """`source`: a scenario file (or the name of one ncs ships: "pendulum", or the scenario's tables
    as a dict, as its TOML would hold them), validated, with `overrides` applied as dotted keys
    (`{"channel.gamma": 0.05}` is `--set channel.gamma=0.05`; a list of such "KEY=VALUE"
    strings is taken as written; a class, `{"scheme.kind": MyScheme}`, is set as its "module:Class",
    its module allowed). `plugins` are modules its "module:Class" values may import,
    which runs their code: allowed from here on, in this process and those it starts (ncs.plugins)."""
    _allow(plugins)
    sets = assignments(_named_classes(overrides)) if isinstance(overrides, Mapping) else list(overrides or ())
    if isinstance(source, Mapping):
        data = scenario_module.apply_overrides(copy.deepcopy(dict(source)), sets)
        return scenario_module.from_dict(data, "the scenario given as a dict")
    sc, _ = scenario_module.load(source, sets)
    return sc


def _text(sc: Scenario) -> str:
    """The scenario as its file was written, for a recording's metadata and `ncs up` of a sweep's
    point (ncs.runtime.local.scenario_text)."""
    from ncs.runtime.local import scenario_text

    return scenario_text(sc)


def save(scenario: Scenario, path: str | Path, *, overwrite: bool = False) -> Path:
    """Write `scenario` as a TOML file (`Scenario.to_toml`: every key resolved) that `ncs.load`
    reads back to the same scenario, so the same digest. `path`: the file to write; one that exists
    already is refused (a ScenarioError) unless `overwrite`. Returns the path written."""
    from ncs.files import open_regular

    target = Path(path)
    try:
        with open_regular(target, write=True, exclusive=not overwrite) as f:
            f.write(scenario.to_toml().encode())
    except FileExistsError:
        raise ScenarioError(f"{target}: the file exists already; give another path, or overwrite=True to "
                            "replace it") from None
    except OSError as exc:
        raise ScenarioError(f"{target}: cannot write the scenario ({exc.strerror or exc})") from None
    return target


def design(sc: Scenario) -> Design:
    """The run's design (modes, J, g, the discrete model), an FMU plant's model from its FMU."""
    from ncs.plants.model import design_for

    return design_for(sc)


def _trace(d: Design, scenario: Scenario) -> Trace:
    """An empty trace of the run of `d`; imported here, numpy is for a run that keeps its ticks only."""
    from ncs.record.trace import Trace

    return Trace(d.dt, tuple(scenario.plant.names), len(d.channel_modes), d.header_bits)


def simulate(scenario: Scenario | Design, *, record: str | Path | Recorder | None = None, trace: bool = False,
             observers: Sequence[Observer] = (), live: tuple[str, int] | int | None = None,
             pace: float | None = None, wait_viewer: bool = False,
             notify: Callable[[str], None] | None = None) -> Run:
    """`ncs sim`: every role in this process over the in-memory transport. `scenario`: the
    scenario, or its design when the caller made it already (`ncs.design(sc)`): the design is built
    once per run. `record`: an MCAP path (by default the scenario's record.mcap, if it names one;
    or an open `ncs.record.mcap.Recorder`); `trace`: keep every tick (`Run.trace`, `Run.to_pandas`);
    `observers` see every tick's frames after the recorder. As for `up`: `live` (host, port), or a
    port on 127.0.0.1, of a live server (Foxglove WebSocket; port 0: a free one), with `wait_viewer`
    the run starts once a viewer has subscribed; `pace`, virtual time held to this many times real
    time. A scenario of clock.mode = "realtime" runs in real time (tick k at k dt after its start)
    and its summary says what the wall clock saw (`RunSummary.realtime`), as `up`'s does. `notify`
    (e.g. `print`) is told where the run is served, that it waits for a viewer, where it recorded."""
    from ncs.runtime.local import simulate as run_local
    from ncs.scheme.design import Design

    d = scenario if isinstance(scenario, Design) else design(scenario)
    scenario = d.scenario
    address = _live_address(scenario, live, wait_viewer)
    kept = _trace(d, scenario) if trace else None
    result = run_local(d, [*([kept.observe] if kept is not None else []), *observers],
                       record=record if record is not None else scenario.record.mcap, text=_text(scenario),
                       live=address, pace=pace, wait_viewer=wait_viewer, notify=notify)
    return Run(summary=result.summary, planned=scenario.ticks, trace=kept, recording=result.recording)


def _live_address(sc: Scenario, live: tuple[str, int] | int | None, wait_viewer: bool) -> tuple[str, int] | None:
    """(host, port) of `live` (a port alone: on 127.0.0.1), checked with `wait_viewer`."""
    address = ("127.0.0.1", live) if isinstance(live, int) else live
    if wait_viewer and address is None:
        raise ScenarioError("wait_viewer: a run waits for a viewer of its live server; give live=(host, port) too")
    check_wait_viewer(sc, wait_viewer)
    return address


@dataclass(frozen=True, kw_only=True)
class LoopsRun:
    """A run of many loops on one network (network.loops, [network]): each loop's summary, the network's."""

    summary: LoopsSummary
    planned: int
    recording: Path | None = None
    layout: Path | None = None  # the Foxglove layout written beside the recording (ncs.record.layout)
    transport: Transport | None = None  # ncs up: the run's wall time, ticks/s, CPU s of each process, drops
    warnings: tuple[str, ...] = ()  # ncs up: what went wrong after the result was in

    @property
    def loops(self) -> tuple[RunSummary, ...]:
        """Each loop's own summary, in loop order."""
        return self.summary.loops

    @property
    def ok(self) -> bool:
        """Every loop completed and every guarantee of every loop held."""
        return all(s.ticks == self.planned for s in self.loops) and self.summary.ok

    def to_pandas(self) -> pandas.DataFrame:
        """A row per loop: its seed, digest, R_s, packets, verdict, and what the network did to its
        packets (delay_max, the delay_bound it was held to, design_bound, delays_past_gamma, dropped)."""
        from ncs.verdict.display import loops_rows

        return display.pandas_module().DataFrame(loops_rows(self.summary))

    def plot(self) -> Figure:
        """Each loop's longest delay against the bound it was held to and its gamma, and its R_s
        (ncs.plot.run.loops_figure)."""
        from ncs.plot.run import loops_figure

        return loops_figure(self.summary)

    def __repr__(self) -> str:
        s = self.summary
        where = "each on its own channel" if s.network is None else f"on one {s.network.kind}"
        return f"<ncs.LoopsRun {s.scenario}: {len(s.loops)} loops {where}, digest {s.digest}, {'ok' if self.ok else 'NOT ok'}>"

    def __str__(self) -> str:
        from ncs.verdict.report import format_loops

        return format_loops(self.summary)

    def _repr_html_(self) -> str:
        from ncs.verdict.display import loops_card

        return loops_card(repr(self)[1:-1], self.summary)


def simulate_network(scenario: Scenario | Design | Loops, *, record: str | Path | LoopsRecorder | None = None,
                     observers: Sequence[Observer] = (), live: tuple[str, int] | int | None = None,
                     pace: float | None = None, wait_viewer: bool = False,
                     notify: Callable[[str], None] | None = None) -> LoopsRun:
    """`ncs sim` of `scenario` (or its design, or its loops: ncs.runtime.local.loops_of), whose loops share a
    network (docs/network.md): network.loops copies of its loop, seeds seed, seed + 1, ..., each with its own
    roles, guarantees and summary, their packets through the one [network] model. `record`: an MCAP path (by
    default the scenario's record.mcap, if it names one; or an open `ncs.record.mcap.LoopsRecorder` of these
    loops): loop i's topics under /loop/<i>, the network's under /network (docs/network.md), with a Foxglove
    layout of the run beside a file (ncs.record.layout; an existing one is kept unless record.overwrite);
    `observers` see the last loop's frames every tick. `live`, `pace`, `wait_viewer` and `notify` as for
    `simulate`; clock.mode = "realtime" is refused (ScenarioError): many loops run in virtual time."""
    from ncs.runtime.local import Loops, loops_of
    from ncs.runtime.local import simulate_network as run_network
    from ncs.scheme.design import Design

    loops = scenario if isinstance(scenario, Loops) else loops_of(scenario if isinstance(scenario, Design)
                                                                  else design(scenario))
    sc = loops.design.scenario
    address = _live_address(sc, live, wait_viewer)
    result = run_network(loops, record if record is not None else sc.record.mcap, observers, text=_text(sc),
                         live=address, pace=pace, wait_viewer=wait_viewer, notify=notify)
    return LoopsRun(summary=result.summary, planned=sc.ticks, recording=result.recording, layout=result.layout)


def capacity(scenario: Scenario, schemes: Sequence[str] = ("timing", "no-timing", "periodic"), *,
             duration: float | None = None, run: bool = True) -> CapacityReport:
    """`ncs capacity`: per scheme of `schemes`, the most copies of the loop the [network] of `scenario`
    carries (a design whose gamma covers the derived bound), confirmed by `ncs sim` of that many loops (every
    guarantee held, no delay past gamma) and refused at one more (no design). `duration`: the run
    length T of the count and its runs; `run` False: the analytic count alone (ncs.studies.capacity)."""
    from ncs.studies import capacity as cap

    return cap.capacity(scenario, schemes, duration, run)


def up(scenario: Scenario, *, record: str | Path | None = None, run_id: str | None = None,
       listen: Sequence[str] = (), remote: Sequence[str] = (), stall_timeout: float = STALL_TIMEOUT,
       join_timeout: float = JOIN_TIMEOUT, secret: bytes | None = None, secret_hint: str = "",
       live: tuple[str, int] | None = None, pace: float | None = None, wait_viewer: bool = False,
       progress: Callable[[int, int, float], None] | None = None,
       on_start: Callable[[str, list[str]], None] | None = None,
       on_waiting: Callable[[str, str, list[str]], None] | None = None, placement: str = "auto",
       sched_fifo: int | None = None, mlock: bool = False) -> Run | LoopsRun:
    """`ncs up`: every role of `scenario` its own process over Zenoh, on this machine (or `remote`
    roles started elsewhere with `ncs role`); the same summary and digest as `simulate`. Keywords as
    `ncs up`'s options: `record` (an MCAP path), `run_id`, `listen` (router endpoints), the
    `stall_timeout` and `join_timeout` (s), the run's `secret` (and `secret_hint`, how a remote role
    is told to find it), `live` (host, port) of a live server (`wait_viewer`: the run starts once a
    viewer has subscribed), `pace` (virtual time held to this many times real time). `progress`
    (called with tick, ticks, elapsed s), `on_start` (run id, router endpoints; at the start) and
    `on_waiting` (role, command, endpoints; for a remote role not yet there) are told how it goes.
    Where the local roles run: `placement`, "auto", "split" or "off" (ncs.runtime.placement); in
    real time the host's means to keep it: `sched_fifo`, the local roles' SCHED_FIFO priority, and
    `mlock` (ncs.runtime.keeptime). The roles get the scenario as validated here (ncs.runtime.spec),
    never a file to read. A scenario of many loops (network.loops, [network]) runs one process per
    role per loop and one network process (docs/network.md), and returns a `LoopsRun`."""
    from ncs.plants.model import laws_checked, linear_model_elsewhere, model_overrides
    from ncs.record.mcap import check_target
    from ncs.roles.promises import windows_off_reason
    from ncs.runtime import placement as placement_module
    from ncs.runtime.keeptime import KeepTime
    from ncs.runtime.launcher import LaunchOptions, launch
    from ncs.runtime.spec import RunSpec
    from ncs.scheme import design as design_module
    from ncs.scheme import schemes

    if scenario.network.shared:
        _up_loops_refusals(scenario, record, remote)
    # the scheme the roles import, found here first: a class they could not import is refused before any process starts
    schemes.load_elsewhere(scenario, "ncs up")
    check_wait_viewer(scenario, wait_viewer)
    keep_time = KeepTime(sched_fifo, mlock)
    if keep_time.args() and scenario.clock.mode != "realtime":
        raise ScenarioError('--sched-fifo, --mlock: for clock.mode = "realtime" only (a run in virtual time computes '
                            "as fast as it can, and under SCHED_FIFO would hold the CPUs from every other process)")
    origin = scenario.origin
    if remote and origin is None:
        raise ScenarioError("remote: a role on another host reads the scenario from its file; load the scenario "
                            "from a file (ncs.load(path)) to run roles elsewhere")
    sets = [f"record.mcap={json.dumps(str(record))}"] if record is not None else []  # the recorder role records it
    sc = scenario_module.overridden(scenario, sets)
    # an FMU plant is checked and linearized by a child process: the launcher never loads it, and
    # every role gets the same A and B (ncs.plants.model)
    sc = scenario_module.overridden(sc, model_overrides(sc, linear_model_elsewhere(sc, check=True)))
    design = laws_checked(design_module.build(sc))  # the rules that need the modes, checked before any process starts
    windows = sc.clock.mode != "realtime" and windows_off_reason(design) is None
    plan = placement_module.plan(placement, windows, placement_module.available())
    check_target(sc)
    # what a remote role types: the file, and every assignment applied to it here (sc.origin has them)
    options = LaunchOptions(scenario_file=origin.source if origin is not None else sc.name,
                            overrides=sc.origin.overrides if sc.origin is not None else (),
                            run_id=run_id, listen=tuple(listen), remote=tuple(remote), stall_timeout=stall_timeout,
                            join_timeout=join_timeout, progress=progress, on_start=on_start, on_remote=on_waiting,
                            secret=secret, secret_hint=secret_hint, live=live, pace=pace, wait_viewer=wait_viewer,
                            placement=plan, keep_time=keep_time)
    result = launch(RunSpec(sc, _text(scenario)), options)
    if sc.network.shared:
        recorded = result.summary["transport"].get("recording")
        return LoopsRun(summary=LoopsSummary.from_dict(result.summary), planned=sc.ticks,
                        recording=Path(recorded) if recorded else None,
                        layout=_up_layout(design, Path(recorded)) if recorded else None,
                        transport=Transport.from_dict(result.summary["transport"]), warnings=tuple(result.warnings))
    summary = RunSummary.from_dict(result.summary)  # the recorder node's JSON, read back
    recording = summary.transport.recording if summary.transport is not None else None
    return Run(summary=summary, planned=sc.ticks, recording=None if not recording else Path(recording),
               warnings=tuple(result.warnings))


def _up_loops_refusals(sc: Scenario, record: str | Path | None, remote: Sequence[str]) -> None:
    """What `ncs up` of many loops does not do yet: one clear line each, before any process starts."""
    what = f"network.loops = {sc.network.loops}"
    if (record is not None or sc.record.mcap) and sc.record.every != 1:
        raise ScenarioError(f"record.every = {sc.record.every}: a run of many loops is recorded at every tick "
                            f"({what}); leave record.every at 1")
    if remote:
        raise ScenarioError(f"--remote: roles of many loops on other hosts: not yet ({what}); run every role here")
    if sc.clock.mode == "realtime":
        raise ScenarioError(f'clock.mode = "realtime": many loops under ncs up run in virtual time only ({what})')
    if sc.network.kind == "ns3":
        # ns-3 says when an acknowledgement came only once it has simulated it (Step.acked), and the
        # network process's promises (NetworkRole.quiet_through) do not yet read a mode held for one
        raise ScenarioError('network.kind = "ns3": not under ncs up yet (its promises would assume acknowledgements '
                            "ns-3 has not decided); run it with ncs sim, the same digest")


def _up_layout(design: Design, recording: Path) -> Path | None:
    """The Foxglove layout of many loops written beside the recording `ncs up` made, as `ncs sim`
    writes it (None: a file there is kept)."""
    from ncs.runtime.local import layout_beside, loops_of

    return layout_beside(loops_of(design), recording)


def check_wait_viewer(sc: Scenario, wait_viewer: bool) -> None:
    """`ncs up --wait-viewer` runs in virtual time only: in real time the recorder would open its
    file before the run's start time is set."""
    if wait_viewer and sc.clock.mode == "realtime":
        raise ScenarioError('--wait-viewer: not with clock.mode = "realtime" (the recorder would open its file before '
                            "the run's start time is set); run in virtual time with --pace instead")


def _allow(modules: Sequence[str]) -> None:
    from ncs import plugins as plugins_module

    if isinstance(modules, str):
        raise ScenarioError(f"plugins = {modules!r}: give a list of module names, e.g. plugins=[{modules!r}]")
    plugins_module.allow(modules, "plugins")


def open_recording(path: str | Path, plugins: Sequence[str] = ()) -> Run:
    """The run recorded at `path` (MCAP), replayed through the run's own monitor: the summary the run
    printed (what `ncs analyze` reads), with its ticks as the trace. `plugins`: as for `load`; a recording whose
    scheme is a plug-in neither installed nor allowed is refused (a ScenarioError), nothing imported."""
    _allow(plugins)
    from ncs.record.analysis import analyze
    from ncs.runtime.local import resimulate

    a = analyze(path, resimulate)
    return Run(summary=a.summary, planned=int(a.recording.metadata["ncs.run"]["ticks_planned"]),
               trace=a.trace, recording=Path(path))


class TheoryReport(summary_module.TheoryReport):
    """`ncs.theory`'s result (the data of ncs.verdict.summary.TheoryReport), printed as `ncs theory`
    prints it and drawn by `plot`; the text and the figure are the report's and plots' own, which
    import the summary, so they are attached here, above both."""

    def plot(self) -> Figure:
        """Every rate bound in bit/s, a bar each (ncs.plot.run.theory_figure)."""
        from ncs.plot.run import theory_figure

        return theory_figure(self)

    def __str__(self) -> str:
        from ncs.verdict.report import format_theory

        return format_theory(self)


def theory(scenario: Scenario) -> TheoryReport:
    """The paper's bounds for each channel mode of `scenario`, with their validity (what `ncs theory` prints)."""
    report = theory_report(design(scenario))
    return TheoryReport(**{f.name: getattr(report, f.name) for f in dataclasses.fields(report)})


def _interactive() -> bool:
    """A person is watching: a Jupyter kernel (a notebook, JupyterLab, VS Code), or Python's or
    IPython's prompt on a terminal; not a script, a test or a pipe."""
    import sys

    if "ipykernel.zmqshell" in sys.modules:
        return True
    ipython = sys.modules.get("IPython")
    prompt = hasattr(sys, "ps1") or (ipython is not None and ipython.get_ipython() is not None)
    return prompt and sys.stderr.isatty()


@contextmanager
def _shown(progress: Callable[[Progress], Any] | None, desc: str) -> Iterator[Callable[[Progress], Any] | None]:
    """The caller's `progress`; without one, where a person is watching (`_interactive`), a
    progress bar of the runs (tqdm.auto: a widget in a notebook, text on a terminal); else none."""
    if progress is not None or not _interactive():
        yield progress
        return
    from tqdm.auto import tqdm

    from ncs.studies.sweep import moves

    with tqdm(desc=desc, unit="run") as bar:
        yield moves(bar)


@contextmanager
def _ctrl_c_stops(stopped: Callable[[], bool]) -> Iterator[Callable[[], bool]]:
    """`stopped`, or else a Ctrl-C (SIGINT; a notebook's interrupt): a sweep or comparison then
    stops as on `stopped()`, its running points at their next tick with their recordings finished,
    and returns the rows already in, marked partial. A second Ctrl-C raises KeyboardInterrupt at
    once. Only where Python's own SIGINT handler is in place, on the main thread: a caller that
    handles SIGINT itself (`ncs sweep`) keeps doing so."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread() \
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield stopped
        return
    noted: list[int] = []

    def note(signum: int, frame: object) -> None:
        if noted:
            raise KeyboardInterrupt
        noted.append(signum)

    previous = signal.signal(signal.SIGINT, note)
    try:
        yield lambda: bool(noted) or stopped()
    finally:
        signal.signal(signal.SIGINT, previous)


@dataclass(frozen=True, kw_only=True)
class Sweep:
    """A sweep's runs: a row per run (its axis values, seed, R_s, bounds, digest, error if it
    failed), a point per grid value (R_s over seeds), and every guarantee summed over the runs."""

    result: SweepResult
    axes: dict[str, tuple[float, ...]]

    @property
    def rows(self) -> list[dict[str, Any]]:
        """A dict per run, in grid order: the axis values, seed, R_s, R_tr, packets, g and J (each
        channel mode's, "/"-joined), the bounds (R_s_bound_run, R_s_sufficient, R_s_necessary,
        data_rate), ok, broken, digest, and error ("" unless the run failed)."""
        return self.result.rows

    @property
    def points(self) -> list[dict[str, Any]]:
        """A dict per grid point: the axis values, seeds, R_s_mean, R_s_std, R_s_min, R_s_max, that
        point's bounds, and how many of its runs broke a check or failed."""
        return self.result.points

    @property
    def checks(self) -> list[Check]:
        """Every guarantee, its counts summed over the runs."""
        return self.result.checks

    @property
    def partial(self) -> bool:
        """The sweep was stopped (Ctrl-C, or `stopped()`) before every run was in: `rows` holds those
        that were, a run cut short with its error saying so; `not_run` counts the others."""
        return self.result.partial

    @property
    def not_run(self) -> int:
        """How many runs of the grid a stop kept from starting (0 unless `partial`)."""
        return self.result.not_run

    @property
    def ok(self) -> bool:
        """Every run of the grid ran (none stopped or failed) and held every guarantee."""
        return not self.result.partial and all(not r["error"] and r["ok"] for r in self.rows)

    def to_pandas(self) -> pandas.DataFrame:
        """One row per run, the digest among the columns; g and J are numbers (a column per
        channel mode, g1, g2, ..., on a plant of several)."""
        return display.frame(self.rows)

    def plot(self) -> Figure:
        """Measured R_s (mean, min-max over seeds) against the axis with the paper's bounds
        (ncs.plot.run.sweep_figure); a sweep of one axis."""
        from ncs.plot.run import sweep_figure

        if len(self.axes) != 1:
            raise ValueError(f"plot: a sweep of one axis (this one has {', '.join(self.axes)}); "
                             "to_pandas() has every run to draw from")
        key = next(iter(self.axes))
        return sweep_figure(sorted(self.points, key=lambda p: p[key]), key, f"R_s against {key}")

    def __repr__(self) -> str:
        axes = ", ".join(self.axes)
        stopped = ", stopped early" if self.result.partial else ""
        return (f"<ncs.Sweep over {axes}: {len(self.rows)} runs at {len(self.points)} points{stopped}, "
                f"{'ok' if self.ok else 'NOT ok'}>")

    def __str__(self) -> str:
        from ncs.studies.sweep import format_result

        return format_result(self.result, list(self.axes))

    def _repr_html_(self) -> str:
        return display.sweep_card(repr(self)[1:-1], self.points, list(self.axes), self.checks)


def sweep(scenario: Scenario, axes: Mapping[str, Sequence[float]], *, seeds: int = 1, jobs: int = 1,
          cluster: str | None = None, runner: str = "sim", record: str | Path | None = None,
          progress: Callable[[Progress], Any] | None = None, stopped: Callable[[], bool] = lambda: False) -> Sweep:
    """`scenario` at every combination of `axes` values (`{"channel.gamma": [0.01, 0.05]}`),
    `seeds` runs each (seeds scenario.seed, +1, ...), on the engine `ncs sweep` uses: this process,
    `jobs` local processes, or a Dask `cluster`; `runner` "up" runs each as `ncs up`. `record`: a
    folder for one MCAP per run. `progress` is called with each Progress (total, done, failed,
    running) as runs come in (without one, a progress bar where a person watches: a notebook, an
    interactive prompt; none in a script). `stopped`, a function, true stops it between ticks, and
    so does Ctrl-C (a notebook's interrupt): the result is then partial (`Sweep.partial`), with the
    rows of the runs already done, and every recording finished; a second Ctrl-C raises
    KeyboardInterrupt at once."""
    from ncs.studies import engines
    from ncs.studies import sweep as sw

    if not axes:
        raise ScenarioError("sweep: give at least one axis, e.g. {\"channel.gamma\": [0.01, 0.05]}")
    _check_engine("sweep", runner, seeds, jobs, cluster)
    _elsewhere("ncs.sweep", scenario, [scenario.scheme.kind], runner, jobs, cluster)
    grid = [sw.Axis(key, tuple(float(v) for v in values)) for key, values in axes.items()]
    base, out = _engine_inputs(scenario, record, runner, cluster)
    tasks = sw.tasks_for(base, _text(scenario), grid, seeds, out)  # every grid point validated before any run starts
    with _ctrl_c_stops(stopped) as stop, _shown(progress, "sweep") as shown:
        engine = engines.make(runner, jobs, cluster, stop)
        try:
            result = sw.sweep(tasks, [a.key for a in grid], engine, shown, stop)
        finally:
            engine.close()
    return Sweep(result=result, axes={a.key: a.values for a in grid})


def _check_engine(command: str, runner: str, seeds: int, jobs: int, cluster: str | None) -> None:
    if runner not in ("sim", "up") or seeds < 1:
        raise ScenarioError(f"{command}: runner is \"sim\" or \"up\" (not {runner!r}) and seeds at least 1 (not {seeds})")
    if cluster is not None and jobs != 1:
        raise ScenarioError(f"{command}: jobs is the local pool's size; with a cluster its workers run the points "
                            "(local:N for N local workers)")


def _elsewhere(command: str, sc: Scenario, kinds: Sequence[str], runner: str, jobs: int, cluster: str | None) -> None:
    """A class of `__main__` in `sc`, its scheme.kind read as the schemes `kinds` its points run, refused
    before a sweep or comparison whose points run in other processes (`jobs` > 1, a `cluster`,
    `runner` "up") starts one (ncs.plugins.refuse_main)."""
    from ncs import plugins as plugins_module

    where = ("runner \"up\"" if runner == "up" else f"cluster {cluster}" if cluster is not None
             else f"jobs = {jobs}" if jobs > 1 else None)
    if where is not None:
        tables = sc.model_dump()
        tables["scheme"]["kind"] = list(kinds)
        plugins_module.refuse_main_in(tables, f"{command} with {where}")


def _engine_inputs(sc: Scenario, record: str | Path | None, runner: str,
                   cluster: str | None) -> tuple[Scenario, Path | None]:
    """(the scenario, the recordings' folder) as the engine's tasks take them."""
    out = None if record is None else Path(record)
    if cluster is not None or runner == "up":
        # a worker, or `ncs up` in a folder of its own, reads these paths from elsewhere
        out = None if out is None else out.absolute()
        sc = scenario_module.absolute_paths(sc)
    return sc, out


def compare(scenario: Scenario, axis: Mapping[str, Sequence[float]] | None = None, *,
            schemes: Sequence[str | type] = ("timing", "no-timing", "periodic"), seeds: int = 1, jobs: int = 1,
            cluster: str | None = None, runner: str = "sim", record: str | Path | None = None,
            progress: Callable[[Progress], Any] | None = None,
            stopped: Callable[[], bool] = lambda: False,
            disturbances: Sequence[str] = ("scenario", "worst")) -> Comparison:
    """The same points of `scenario` through each of `schemes` (scheme.kind values, or a user's
    ncs.Scheme subclass itself, as `load` takes it; ncs.studies.compare): `axis` one
    key and its values (`{"channel.gamma": [0.01, 0.05]}`; none: the scenario's own gamma), `seeds`
    runs each, on the engine of `sweep` (`jobs`, `cluster`, `runner`, `record`, `progress` and
    `stopped` as there), under each of `disturbances`: "scenario" (its own
    disturbance and delays) and "worst" (the strongest ncs has against each scheme,
    ncs.studies.compare.worst_case). A row per (disturbance, scheme, value): its conditions and run
    length, R_s over the seeds, packets, bits per packet, the worst |z(t_c+)|/(rho0 J), the scheme's
    own rate bound over the run, ok. An axis that names no scenario key is a ScenarioError. Ctrl-C
    stops it as it stops `sweep`: a partial Comparison of the runs already done."""
    from ncs.studies import compare as cmp
    from ncs.studies import engines

    _check_engine("compare", runner, seeds, jobs, cluster)
    kinds = [str(_named_classes({"scheme.kind": s})["scheme.kind"]) for s in schemes]  # a class as its module:Class
    _elsewhere("ncs.compare", scenario, kinds, runner, jobs, cluster)
    if axis is not None and len(axis) != 1:
        raise ScenarioError(f"compare: one axis (got {len(axis)}), e.g. {{\"channel.gamma\": [0.01, 0.05]}}")
    cmp.parse_disturbances(",".join(disturbances))
    base, out = _engine_inputs(scenario, record, runner, cluster)
    key, values = next(iter(axis.items())) if axis else ("channel.gamma", [cmp.axis_value(base, "channel.gamma")])
    with _ctrl_c_stops(stopped) as stop, _shown(progress, "compare") as shown:
        engine = engines.make(runner, jobs, cluster, stop)
        try:
            return cmp.run(base, _text(scenario), key, [float(v) for v in values], kinds, seeds, engine,
                           record_dir=out, progress=shown, stopped=stop, disturbances=tuple(disturbances))
        finally:
            engine.close()


def with_overrides(scenario: Scenario, overrides: Mapping[str, Any]) -> Scenario:
    """`scenario` with the dotted keys of `overrides` set (`{"channel.gamma": 0.05}`), applied to its
    value (no file is read again; a loaded one keeps where it came from). A class given as a value
    (`{"scheme.kind": MyScheme}`) is set as its "module:Class" and its module allowed, as by `load`."""
    return scenario_module.overridden(scenario, assignments(_named_classes(overrides)))


__all__ = ["Check", "LoopsRun", "LoopsSummary", "Run", "RunSummary", "Scenario", "Sweep", "TheoryReport", "capacity",
           "compare", "load", "open_recording", "save", "simulate", "simulate_network", "sweep", "theory", "up",
           "with_overrides"]
