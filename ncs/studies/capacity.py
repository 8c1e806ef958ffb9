"""`ncs capacity`: how many copies of a loop a network carries, per scheme, confirmed by runs.

Per scheme (`scheme.kind`; the periodic baseline designed as `ncs compare` designs it: the lowest
rate R/T whose |z| bound is the timing design's), the analytic count of ncs.network.fixed_point:
the largest number of loops N for which a gamma <= the scenario's channel.gamma exists whose
design's packets the network's derived bound delivers within it (the fixed point gamma*). Then
confirmed: `ncs sim` of N loops designed at gamma* must hold every guarantee with no delay past
gamma (`ok`); at N + 1 there is no such gamma (the row says why). A run of many loops at that
size can be slow (thousands of loops): `duration` sets the run length T for both the count and
its runs, and the report states it (the count is for runs of T: the no-timing scheme's stamp
covers [0, T), so its packets grow with T).

`network.kind = "ideal"` with a `network.capacity` is taken as a FIFO link (the question is
"how many loops does my link carry"); without a capacity it is an error naming the key.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ncs import scenario
from ncs.errors import ScenarioError
from ncs.network import fixed_point
from ncs.plants.model import design_for
from ncs.runtime.local import simulate_network
from ncs.studies.compare import KIND, SCHEMES, periodic_point
from ncs.studies.sweep import at_point
from ncs.verdict import display

if TYPE_CHECKING:
    import pandas
    from matplotlib.figure import Figure


@dataclass(frozen=True, kw_only=True)
class CapacityRow:
    """One scheme: the most loops the network carries, the gamma designed there, and the runs' verdict."""

    scheme: str
    max_loops: int
    gamma: float | None  # the fixed point gamma* at max_loops (None: not even one loop)
    delay_bound: float | None  # s, the largest derived bound there
    R_s_per_loop: float | None  # bit/s, the mean over the confirmation run's loops
    utilization: float | None  # of the network, in the confirmation run
    confirmed: str  # what the run at max_loops showed ("" when none ran)
    beyond: str  # why max_loops + 1 loops fail: "no design for N loops: ..." (no gamma covers the bound there)
    ok: bool  # a design at max_loops, its run held every guarantee with no delay past gamma, none at + 1

    def to_dict(self) -> dict[str, Any]:
        """The row as `ncs capacity --json` prints it."""
        return {f: getattr(self, f) for f in self.__dataclass_fields__}


@dataclass(frozen=True, kw_only=True)
class CapacityReport:
    """`ncs.capacity`'s result (what `ncs capacity` prints): per scheme a CapacityRow, the most
    loops the network carries, confirmed by runs of `duration` s; `network` its conditions."""

    scenario: str
    network: str  # the network's conditions: kind, capacity, framing or overhead, propagation
    duration: float  # s of each confirmation run
    rows: tuple[CapacityRow, ...]

    @property
    def ok(self) -> bool:
        """Every scheme's count was confirmed (CapacityRow.ok)."""
        return all(r.ok for r in self.rows)

    def to_pandas(self) -> pandas.DataFrame:
        """A row per scheme (CapacityRow's fields): max_loops, gamma, delay_bound, R_s_per_loop,
        utilization numbers; confirmed and beyond the runs' and the count's own words."""
        return display.pandas_module().DataFrame([r.to_dict() for r in self.rows])

    def plot(self) -> Figure:
        """The most loops each scheme carries, a bar each, its gamma* written on it
        (ncs.plot.capacity.report_figure)."""
        from ncs.plot.capacity import report_figure

        return report_figure(self)

    def __repr__(self) -> str:
        counts = ", ".join(f"{r.scheme} {r.max_loops}" for r in self.rows)
        return f"<ncs.CapacityReport {self.scenario}: {counts} loops; {'ok' if self.ok else 'NOT ok'}>"

    def __str__(self) -> str:
        return format_report(self)

    def _repr_html_(self) -> str:
        head = ("scheme", "max_loops", "gamma* (s)", "derived bound (s)", "R_s per loop (bit/s)", "utilization", "ok",
                "one more")
        rows = [(r.scheme, r.max_loops, display.number(r.gamma), display.number(r.delay_bound),
                 display.number(r.R_s_per_loop), display.number(r.utilization), "yes" if r.ok else "NO", r.beyond)
                for r in self.rows]
        return display.card(f"{repr(self)[1:-1]}; on {self.network}; runs of T = {self.duration:g} s",
                            [display.table(head, rows)])

    def to_dict(self) -> dict[str, Any]:
        """The report as `ncs capacity --json` prints it."""
        return {"scenario": self.scenario, "network": self.network, "duration": self.duration, "ok": self.ok,
                "rows": [r.to_dict() for r in self.rows]}


def on_a_link(sc: scenario.Scenario) -> scenario.Scenario:
    """The scenario's network, a FIFO link when it names only a capacity (module docstring)."""
    if sc.loop:
        raise ScenarioError("loop: ncs capacity counts copies of one loop; leave out the [[loop]] tables")
    if sc.network.kind != "ideal":
        return sc
    if sc.network.capacity is None:
        raise ScenarioError('network.capacity: ncs capacity needs a network to fill: set network.capacity = <bit/s> '
                            '(a FIFO link) or a [network] table with its kind')
    return scenario.with_values(sc, {"network.kind": "link"}, "ncs capacity")


def conditions(net: scenario.Network) -> str:
    framing = f"framing {net.framing}" if net.framing else f"overhead {net.overhead or 0} bits"
    if net.kind == "ns3":
        framing = f"model {net.model or 'p2p'} (ns-3's own headers)"
    return (f"{net.kind}, capacity {net.capacity:g} bit/s, {framing}, propagation {net.propagation:g} s"
            + (f", {net.queue} queue" if net.kind == "link" else ""))


def for_scheme(sc: scenario.Scenario, kind: str) -> scenario.Scenario:
    """The scenario under scheme `kind` (periodic: the design `ncs compare` picks)."""
    if kind == "periodic":
        return at_point(sc, periodic_point(sc, ()))
    return scenario.with_values(sc, {KIND: kind}, f"--schemes {kind}")


def row(sc: scenario.Scenario, kind: str, run: Callable[[int], bool]) -> CapacityRow:
    """One scheme's capacity, its confirmation run at max_loops (when `run(max_loops)`), and the failure at + 1."""
    try:
        at = for_scheme(sc, kind)
    except ScenarioError as exc:
        return CapacityRow(scheme=kind, max_loops=0, gamma=None, delay_bound=None, R_s_per_loop=None,
                           utilization=None, confirmed="", beyond=f"no design: {exc}", ok=False)
    cap = fixed_point.capacity(at)
    point = cap.point
    beyond = (f"no design for {cap.beyond.loops} loops: {cap.beyond.why}" if not cap.beyond.found else
              f"{cap.beyond.loops} loops: the largest count ncs searches, not shown failing")
    if point is None or point.gamma is None:
        return CapacityRow(scheme=kind, max_loops=0, gamma=None, delay_bound=None, R_s_per_loop=None,
                           utilization=None, confirmed="", beyond=beyond, ok=False)
    bound = point.worst.seconds
    if not run(cap.max_loops):
        return CapacityRow(scheme=kind, max_loops=cap.max_loops, gamma=point.gamma, delay_bound=bound,
                           R_s_per_loop=None, utilization=None, confirmed="not run", beyond=beyond,
                           ok=not cap.beyond.found)
    confirm = scenario.with_values(at, {"network.loops": cap.max_loops, "channel.gamma": point.gamma},
                                   f"ncs capacity, {kind} at {cap.max_loops} loops")
    s = simulate_network(design_for(confirm)).summary
    assert s.network is not None
    past = s.network.delays_past_gamma
    broken = sum(not r.ok for r in s.loops)
    held = s.ok and past == 0
    verdict = "every guarantee held, 0 delays past gamma" if held else \
        f"{broken} loops broke a guarantee, {past} delays past gamma"
    within = "<=" if s.network.delay_max <= s.network.delay_bound else "PAST"
    confirmed = (f"{cap.max_loops} loops at gamma = {point.gamma:g} s: {verdict}; "
                 f"longest delay {s.network.delay_max:.6g} s {within} the bound {s.network.delay_bound:.6g} s")
    return CapacityRow(scheme=kind, max_loops=cap.max_loops, gamma=point.gamma, delay_bound=bound,
                       R_s_per_loop=sum(r.R_s for r in s.loops) / len(s.loops), utilization=s.network.utilization,
                       confirmed=confirmed, beyond=beyond, ok=held and not cap.beyond.found)


def capacity(sc: scenario.Scenario, schemes: Sequence[str] = SCHEMES, duration: float | None = None,
             run: bool = True) -> CapacityReport:
    """Per scheme, the most copies of the loop the scenario's network carries (module docstring)."""
    sc = on_a_link(sc if duration is None else scenario.with_values(sc, {"duration": duration}, "--duration"))
    rows = tuple(row(sc, kind, lambda n: run) for kind in schemes)
    return CapacityReport(scenario=sc.name, network=conditions(sc.network), duration=sc.duration, rows=rows)


def format_report(c: CapacityReport) -> str:
    lines = [f"{c.scenario}: loops carried on {c.network}; runs of T = {c.duration:g} s",
             f"  {'scheme':<10} {'max_loops':>9} {'gamma*':>8} {'bound':>10} {'R_s/loop':>9} {'util':>6}  ok"]
    for r in c.rows:
        def num(v: float | None, spec: str) -> str:
            return "-" if v is None else format(v, spec)
        lines.append(f"  {r.scheme:<10} {r.max_loops:>9} {num(r.gamma, 'g'):>8} {num(r.delay_bound, '.4g'):>10} "
                     f"{num(r.R_s_per_loop, '.4g'):>9} {num(r.utilization, '.3g'):>6}  {'ok' if r.ok else 'NOT OK'}")
        if r.confirmed:
            lines.append(f"    run: {r.confirmed}")
        lines.append(f"    one more: {r.beyond}")
    return "\n".join(lines)
