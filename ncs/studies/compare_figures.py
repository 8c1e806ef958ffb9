"""The comparison figures of `ncs figures`: R_s of the timing, no-timing and periodic schemes against
gamma on the scalar plant of Fig. comparision1 and on the pendulum, each with its own rate bound
and the data-rate line (ncs.studies.compare), beside what the paper's thesis states.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from ncs import scenario
from ncs.studies import claims, compare
from ncs.studies.claims import Claim
from ncs.studies.figures import FORMATS, Figure, Settings

THESIS = ("\"In addition to the data payload, the reception time of the packets carries information\" "
          "(Section II), so the sensor can send fewer bits. No figure of the paper shows it: here the same "
          "points run through the paper's scheme, the same trigger with t_s sent as a time stamp (no-timing, "
          "docs/no-timing.md) and periodic sampling with the same worst-case |z| bound (as ncs baseline "
          "designs it), under the scenario's disturbance and under the worst ncs has against each scheme.")
PAPER_FIGURE = "no figure: the paper's thesis"
# why no-timing's R_s is above timing's whatever the run: its stamp resolves t_s over the whole run
STAMP_SPANS_THE_RUN = ("no-timing's time stamp resolves t_s over the whole run, about log2(H/(2 b gamma)) bits "
                       "for a run of H s, more than the timing packet's g at every gamma of a run this long")
# (figure label, shipped scenario, gamma range) of each comparison figure
CASES = (("compare-scalar", "scalar", 0.01, 0.2), ("compare-pendulum", "pendulum", 0.01, 0.2))


def _gammas(s: Settings, lo: float, hi: float) -> list[float]:
    n = max(4, s.points // 2)  # half the sweeps' points: three schemes run at each
    return [lo + (hi - lo) * i / (n - 1) for i in range(n)]


def _duration(s: Settings) -> float:
    """A quarter of the sweeps' run length: with three schemes under two disturbances at every point
    (the worst one's adversary some three times as slow a tick), the two figures cost a few of the
    paper's sweeps."""
    return s.duration / 4


def runs_total(s: Settings) -> int:
    return sum(len(compare.DISTURBANCES) * len(compare.SCHEMES) * len(_gammas(s, lo, hi)) * s.seeds
               for _, _, lo, hi in CASES)


def _claims(c: compare.Comparison) -> list[Claim]:
    """The thesis against these numbers, under each disturbance: no-timing needs more than timing
    at every gamma; and each event-triggered scheme stays within its own rate bound over the run."""
    above = [(u, v) for u in c.disturbances for v in c.values
             if c.row("no-timing", v, u).R_s_mean > c.row("timing", v, u).R_s_mean]
    over = [f"{k} at gamma = {v:.3g} s ({u})" for u in c.disturbances for k in ("timing", "no-timing")
            for v in c.values if not c.row(k, v, u).R_s_max <= c.row(k, v, u).bound]
    per = "; ".join(f"{sum(a == u for a, _ in above)} of {len(c.values)} under {u}" for u in c.disturbances)
    return [
        claims.by_construction(
            Claim("the decoder that reads the reception time needs fewer bits per second than the one that does not",
                  len(above) == len(c.values) * len(c.disturbances),
                  f"R_s of no-timing above timing at {per} values of gamma (runs of H = {c.horizon_s:g} s; the stamp "
                  "grows with H)"), STAMP_SPANS_THE_RUN),
        Claim("each event-triggered scheme stays within its own rate bound (g (1/tau + 1/H) with its g)", not over,
              "above it: " + ", ".join(over) if over else "every run at or below it"),
    ]


def _measured(c: compare.Comparison) -> list[str]:
    lines = []
    for u in c.disturbances:
        lines.append(f"disturbance {u}: {c.row(c.schemes[0], c.values[0], u).conditions}; H = {c.horizon_s:g} s")
        for v in c.values:
            cells = "; ".join(f"{k} {c.row(k, v, u).R_s_mean:.3g} (g = {c.row(k, v, u).bits_per_packet}, its bound "
                              f"{c.row(k, v, u).bound:.3g})" for k in c.schemes)
            lines.append(f"{u}, gamma = {v:.3g} s, R_s in bit/s: {cells}")
        below = [f"{v:.3g}" for v in c.values
                 if c.row("periodic", v, u).R_s_mean < c.row("timing", v, u).R_s_mean]
        lines.append(f"{u}: periodic sends less than timing at gamma = {', '.join(below)} s" if below
                     else f"{u}: timing sends less than periodic at every gamma")
    runs_ok = sum(bool(r["ok"]) for r in c.runs)
    return [*lines, f"{len(c.runs) - runs_ok} of {len(c.runs)} runs broke a guarantee"]


def make(out: Path, s: Settings, progress: Callable[[int], Any]) -> list[Figure]:
    """Both comparison figures (PNG, PDF, CSV) into `out`, on the engine of `ncs sweep`."""
    from ncs.studies import engines
    from ncs.studies import sweep as sw

    figures = []
    engine = engines.make("sim", s.jobs, None, lambda: False)
    try:
        for label, name, lo, hi in CASES:
            done = [0]

            def advanced(p: sw.Progress, done: list[int] = done) -> None:
                progress(p.done - done[0])
                done[0] = p.done

            base, _ = scenario.load(name, [f"duration={_duration(s)}"])
            c = compare.run(base, "", "channel.gamma", _gammas(s, lo, hi), compare.SCHEMES, s.seeds, engine,
                            progress=advanced)
            title = f"What timing is worth: {name}, R_s of each scheme against the delay bound, {s.seeds} seed(s)"
            files = compare.figure(c, out / label, FORMATS, title)
            figures.append(Figure(name=label, paper_figure=PAPER_FIGURE, title=title, files=files, paper=THESIS,
                                  claims=_claims(c), measured=_measured(c),
                                  settings=f"{name}.toml, H = duration = {_duration(s):g} s, {s.seeds} seed(s) per "
                                           "point, each under " + " and ".join(
                                               f"{u} ({c.row('timing', c.values[0], u).conditions})"
                                               for u in c.disturbances)))
    finally:
        engine.close()
    return figures
