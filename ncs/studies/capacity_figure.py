"""A figure of `ncs figures`: how many pendulums a FIFO link carries against its capacity, per
scheme, with the payload alone (overhead 0) beside 802.15.4 framing (docs/network.md, "ncs
capacity"), so a reader sees where the timing bits matter and where the packet count does.

Each point is `ncs capacity`'s count (ncs.studies.capacity.row): the most copies of the loop for
which a gamma <= channel.gamma covers the network's derived bound; one more has no design. A
count is confirmed by a run of that many loops (every guarantee held, no delay past gamma) when
the run is within a budget of loop-ticks (loops x ticks), so that --quick stays cheap; the
others are drawn open, as analytic counts.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ncs import scenario
from ncs.record import capacity_plot
from ncs.studies import capacity
from ncs.studies.claims import Claim
from ncs.studies.compare import SCHEMES
from ncs.studies.figures import FORMATS, Figure, Settings

NAME = "capacity"
SCENARIO = "pendulum"
FRAMINGS = (("none", "payload only (overhead 0)"), ("802.15.4", "802.15.4-like (PHY 6 + MAC 11 bytes: 136 bits)"))
CLOSE = 0.1  # with framing the schemes' counts are within this fraction of one another (the claim)


@dataclass(frozen=True)
class Plan:
    """The figure's grid: capacities (bit/s), the run length T, the budget of a confirmation run."""

    capacities: tuple[float, ...]
    duration: float  # s: the count is for runs of T (a no-timing packet grows with the time between events)
    budget: int  # loop-ticks (loops x ticks) of the longest confirmation run made


QUICK = Plan(capacities=(5_000.0, 50_000.0), duration=0.5, budget=20_000)
FULL = Plan(capacities=(10_000.0, 20_000.0, 50_000.0, 100_000.0, 250_000.0, 500_000.0), duration=5.0,
            budget=2_000_000)


def plan_for(s: Settings) -> Plan:
    return QUICK if s.quick else FULL


def runs_total(s: Settings) -> int:
    """The figure's steps for a progress bar: one per (framing, capacity, scheme)."""
    return len(FRAMINGS) * len(plan_for(s).capacities) * len(SCHEMES)


def _base(framing: str, C: float, T: float) -> scenario.Scenario:
    sc, _ = scenario.load(SCENARIO, ['network.kind="link"', f"network.capacity={C!r}",
                                     f'network.framing="{framing}"', f"duration={T!r}"])
    return sc


def counts(p: Plan, progress: Callable[[int], Any]) -> dict[str, list[list[capacity.CapacityRow]]]:
    """Per framing, per capacity, every scheme's row (in SCHEMES order)."""
    out: dict[str, list[list[capacity.CapacityRow]]] = {}
    for framing, _ in FRAMINGS:
        out[framing] = []
        for C in p.capacities:
            sc = _base(framing, C, p.duration)
            runs = lambda n, sc=sc: 0 < n * sc.ticks <= p.budget  # noqa: E731
            out[framing].append([_step(capacity.row(sc, kind, runs), progress) for kind in SCHEMES])
    return out


def _step(r: capacity.CapacityRow, progress: Callable[[int], Any]) -> capacity.CapacityRow:
    progress(1)
    return r


def _claims(p: Plan, rows: dict[str, list[list[capacity.CapacityRow]]]) -> list[Claim]:
    """What the figure is for, against its counts: without framing the timing scheme's bits carry more
    loops than no-timing's; with framing the packet count decides (counts within CLOSE); and every run
    made held (a count not confirmed by its run is a row not ok)."""
    by = {framing: [{r.scheme: r for r in at} for at in per] for framing, per in rows.items()}
    none, framed = by["none"], by["802.15.4"]
    more = [(C, at["timing"].max_loops, at["no-timing"].max_loops) for C, at in zip(p.capacities, none)]
    spread = [(C, min(r.max_loops for r in at.values()), max(r.max_loops for r in at.values()))
              for C, at in zip(p.capacities, framed)]
    ran = [r for per in rows.values() for at in per for r in at if r.confirmed and r.confirmed != "not run"]
    failed = [f"{r.scheme} at {r.max_loops} loops: {r.confirmed}" for r in ran if not r.ok]
    return [
        Claim("payload only: the timing scheme carries at least as many loops as no-timing at every capacity",
              all(t >= n for _, t, n in more), "; ".join(f"C = {C:g}: {t} vs {n}" for C, t, n in more)),
        Claim(f"802.15.4 framing: the schemes' counts are within {CLOSE:.0%} of one another at every capacity "
              "(the packet count decides, not its bits)",
              all(hi <= (1 + CLOSE) * lo for _, lo, hi in spread),
              "; ".join(f"C = {C:g}: {lo} to {hi}" for C, lo, hi in spread)),
        Claim("every count a run was made for held every guarantee with no delay past gamma, and one loop more "
              "had no design", not failed and bool(ran),
              f"{len(ran)} runs, " + ("all held" if not failed else "; ".join(failed))),
    ]


def _measured(p: Plan, rows: dict[str, list[list[capacity.CapacityRow]]]) -> list[str]:
    return [f"{label}, C = {C:g} bit/s: " + ", ".join(
        f"{r.scheme} {r.max_loops}" + ("" if r.gamma is None else f" (gamma* {r.gamma:g} s)")
        + (" confirmed by a run" if r.confirmed not in ("", "not run") and r.ok else "") for r in at)
        for (framing, label) in FRAMINGS for C, at in zip(p.capacities, rows[framing])]


def conditions(p: Plan) -> str:
    sc = _base("none", p.capacities[0], p.duration)
    w = sc.plant.disturbance
    return (f"{SCENARIO}.toml copies (loop i: seed {sc.seed} + i), w {w.kind} |w| <= M = {w.bound:g}, "
            f"gamma <= channel.gamma = {sc.channel.gamma:g} s, dt = {sc.dt:g} s; FIFO link, propagation 0; "
            f"horizon T = {p.duration:g} s. A point: the most loops with a design (ncs capacity), one more has none; "
            f"filled: confirmed by a run of that many loops, one seed each (every guarantee held, 0 delays past "
            f"gamma), made when loops x ticks <= {p.budget:,}; open: analytic count, no run")


def make(out: Path, s: Settings, progress: Callable[[int], Any]) -> list[Figure]:
    """The capacity figure (PNG, PDF, CSV) into `out`."""
    p = plan_for(s)
    rows = counts(p, progress)
    panels = [capacity_plot.FramingPanel(framing=label, curves=[
        capacity_plot.CountCurve(scheme=kind, capacity=list(p.capacities),
                                 loops=[at[k].max_loops for at in rows[framing]],
                                 confirmed=[at[k].ok and at[k].confirmed not in ("", "not run") for at in rows[framing]])
        for k, kind in enumerate(SCHEMES)]) for framing, label in FRAMINGS]
    title = f"Loops a shared link carries: {SCENARIO}, each scheme against the capacity, T = {p.duration:g} s"
    footer = conditions(p)
    files = capacity_plot.capacity_figure(title, footer, panels, out / NAME, FORMATS)
    return [Figure(name=NAME, paper_figure="ncs's own figure", title=title, files=files, paper=PAPER,
                   claims=_claims(p, rows), measured=_measured(p, rows),
                   settings=f"capacities {', '.join(f'{C:g}' for C in p.capacities)} bit/s; {footer}")]


PAPER = ("Not in the paper: the rate R_s matters because networks have finite capacity. With framing each packet "
         "costs its headers, so the number of packets decides how many loops fit; without, the bits do, and "
         "the timing scheme's shorter packets carry more loops.")

