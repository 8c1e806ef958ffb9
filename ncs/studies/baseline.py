"""Event-triggered against periodic control on the same plant, channel and disturbance.

`compare` finds the periodic design (period T, R bits per sample) of lowest rate R/T that keeps
the same worst-case estimation error as the event-triggered design (Lemma lem:uperboundz), and
the lowest-rate periodic design that merely keeps the ranges bounded (e^{AT} < 2^R); then runs
all three with the scenario's seed and reports what each sent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ncs import scenario
from ncs.numeric.ticks import in_ticks
from ncs.plants.model import design_for
from ncs.runtime.local import simulate
from ncs.scenario import Scenario
from ncs.scheme import design as design_mod
from ncs.scheme import periodic


@dataclass(frozen=True)
class PeriodicChoice:
    period_ticks: int
    bits: int
    rate: float  # R/T, bit/s
    error_bound: float


def lowest_rate(A: float, M: float, gamma: float, dt: float, shortest: int, longest: int,
                 error_limit: float) -> PeriodicChoice | None:
    """The periodic design (T from `shortest` to `longest` ticks, fewest bits R) of lowest rate R/T
    whose error bound stays within `error_limit`; None when no period qualifies."""
    best: PeriodicChoice | None = None
    for ticks in range(shortest, longest + 1):
        T = ticks * dt
        R = max(1, math.floor(A * T / math.log(2)) + 1)  # the fewest bits with e^{AT} < 2^R
        while R <= 30:
            bound = periodic.error_bound(A, M, gamma, periodic.stationary_range(A, M, T, R))
            if bound <= error_limit:
                break
            R += 1
        if R > 30:
            continue
        choice = PeriodicChoice(ticks, R, R / T, bound)
        if best is None or choice.rate < best.rate:
            best = choice
    return best


def compare(sc: Scenario, longest_period: float = 2.0) -> dict[str, Any]:
    design = design_for(sc)
    cm = design_mod.single_event_mode(design, "the baseline comparison")
    event = simulate(design)
    shortest = sc.shortest_period_ticks
    longest = max(shortest, in_ticks(longest_period, sc.dt))
    equal = lowest_rate(cm.A, cm.M, cm.gamma, sc.dt, shortest, longest, event.summary.modes[0].z_bound)
    bounded = lowest_rate(cm.A, cm.M, cm.gamma, sc.dt, shortest, longest, math.inf)
    rows = [{"design": "event-triggered (the paper)", "R_s": event.summary.R_s,
             "max_abs_z": event.summary.modes[0].max_abs_z, "z_bound": event.summary.modes[0].z_bound,
             "ok": event.summary.ok}]
    for label, choice in (("periodic, same |z| guarantee", equal),
                          ("periodic, lowest rate with finite ranges (e^(AT) < 2^R)", bounded)):
        if choice is None:
            rows.append({"design": label, "R_s": None, "note": f"no period up to {longest_period:g} s qualifies"})
            continue
        periodic_sc = scenario.with_scheme(sc, f"{sc.name} (periodic baseline)", kind="periodic",
                                           period=choice.period_ticks * sc.dt, bits=choice.bits)
        run = simulate(design_mod.build(periodic_sc, (design.A, design.B)))
        m = run.summary.modes[0]
        rows.append({"design": label, "period": choice.period_ticks * sc.dt, "bits": choice.bits,
                     "rate": choice.rate, "R_s": run.summary.R_s, "max_abs_z": m.max_abs_z,
                     "z_bound": m.z_bound, "overflows": m.overflows, "ok": run.summary.ok})
    return {"scenario": sc.name, "gamma": sc.channel.gamma, "disturbance": sc.plant.disturbance.kind,
            "duration": sc.duration, "data_rate": cm.A / math.log(2), "shortest_period": shortest * sc.dt,
            "rows": rows}


def _honest(row: dict[str, Any], event: dict[str, Any]) -> str:
    """A periodic design whose error is finite only in name (far above the event-triggered bound) is said to be so."""
    ratio = row["max_abs_z"] / event["z_bound"] if event["z_bound"] > 0 else math.inf
    if ratio < 100:
        return ""
    return (f"\n  {'':<32} finite, not bounded in any useful sense: max |z| is {ratio:.2g} times the event-triggered "
            "bound (the ranges stay finite, the state is not held near 0)")


def format_comparison(c: dict[str, Any]) -> str:
    lines = [f"{c['scenario']}: gamma {c['gamma']:g} s, disturbance {c['disturbance']}, {c['duration']:g} s; "
             f"data-rate A/ln2 {c['data_rate']:.4g} bit/s; periods searched from (D + 1) dt = "
             f"{c['shortest_period']:g} s"]
    for r in c["rows"]:
        if r["R_s"] is None:
            lines.append(f"  {r['design']:<32} {r['note']}")
            continue
        setting = f" ({r['bits']} bits every {r['period']:g} s)" if "period" in r else ""
        lines.append(f"  {r['design']:<32} R_s {r['R_s']:8.4g} bit/s{setting}; max |z| {r['max_abs_z']:.4g} "
                     f"<= {r['z_bound']:.4g}{'' if r['ok'] else '  [guarantees violated]'}{_honest(r, c['rows'][0])}")
    return "\n".join(lines)
