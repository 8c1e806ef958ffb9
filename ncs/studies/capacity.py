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

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ncs import scenario
from ncs.errors import ScenarioError
from ncs.network import fixed_point
from ncs.plants.model import design_for
from ncs.runtime.local import simulate_network
from ncs.studies.compare import KIND, SCHEMES, periodic_point
from ncs.studies.sweep import at_point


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
    beyond: str  # why max_loops + 1 loops have no design
    ok: bool  # a design at max_loops, its run held every guarantee with no delay past gamma, none at + 1

    def to_dict(self) -> dict[str, Any]:
        return {f: getattr(self, f) for f in self.__dataclass_fields__}


@dataclass(frozen=True, kw_only=True)
class CapacityReport:
    scenario: str
    network: str  # the network's conditions: kind, capacity, framing or overhead, propagation
    duration: float  # s of each confirmation run
    rows: tuple[CapacityRow, ...]

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.rows)

    def to_dict(self) -> dict[str, Any]:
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


def row(sc: scenario.Scenario, kind: str, run: bool) -> CapacityRow:
    """One scheme's capacity, its confirmation run at max_loops (when `run`), and the failure at + 1."""
    try:
        at = for_scheme(sc, kind)
    except ScenarioError as exc:
        return CapacityRow(scheme=kind, max_loops=0, gamma=None, delay_bound=None, R_s_per_loop=None,
                           utilization=None, confirmed="", beyond=f"no design: {exc}", ok=False)
    cap = fixed_point.capacity(at)
    point = cap.point
    beyond = cap.beyond.why or f"{cap.beyond.loops} loops: the largest count ncs searches"
    if point is None or point.gamma is None:
        return CapacityRow(scheme=kind, max_loops=0, gamma=None, delay_bound=None, R_s_per_loop=None,
                           utilization=None, confirmed="", beyond=beyond, ok=False)
    bound = point.worst.seconds
    if not run:
        return CapacityRow(scheme=kind, max_loops=cap.max_loops, gamma=point.gamma, delay_bound=bound,
                           R_s_per_loop=None, utilization=None, confirmed="not run (--no-run)", beyond=beyond,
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
    rows = tuple(row(sc, kind, run) for kind in schemes)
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
