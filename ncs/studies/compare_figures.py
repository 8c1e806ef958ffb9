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
          "points run through the paper's scheme, the same trigger with t_s sent as the tolerance cells since the "
          "previous packet (no-timing, docs/no-timing.md, no horizon) and periodic sampling with the same "
          "worst-case |z| bound (as ncs baseline designs it, its period at least (D + 1) dt), under the scenario's "
          "disturbance and under the worst ncs has against each scheme.")
PAPER_FIGURE = "no figure: the paper's thesis"
UNDER = {"scenario": "the scenario's disturbance", "worst": "the worst disturbance"}  # a claim's words for each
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


def _seeds(c: compare.Comparison, kind: str, value: float, under: str) -> list[float]:
    """R_s of every seed `kind` ran at `value` under `under` (bit/s)."""
    return [r["R_s"] for r in c.runs if r[compare.DISTURBANCE] == under and r[compare.KIND] == kind
            and r[c.key] == value and not r["error"]]


def _claims(c: compare.Comparison) -> list[Claim]:
    """The thesis against these numbers, judged under each disturbance apart and over every seed:
    every seed of timing below every seed of no-timing at every gamma (a measured claim: no-timing's
    packet does not grow with the run, so nothing makes it hold by construction, and under the worst
    disturbance it can fail); and each event-triggered scheme stays within its own rate bound over the run."""
    over = [f"{k} at gamma = {v:.3g} s ({u})" for u in c.disturbances for k in ("timing", "no-timing")
            for v in c.values if not c.row(k, v, u).R_s_max <= c.row(k, v, u).bound]
    return [
        *(claims.below_for_every_seed(
            "the decoder that reads the reception time needs fewer bits per second than the one that does not, "
            f"under {UNDER[u]} ({c.row('timing', c.values[0], u).conditions}), runs of H = {c.horizon_s:g} s",
            "timing", "no-timing", c.values, [_seeds(c, "timing", v, u) for v in c.values],
            [_seeds(c, "no-timing", v, u) for v in c.values]) for u in c.disturbances),
        Claim("each event-triggered scheme stays within its own rate bound (g (1/tau + 1/H) with its g)", not over,
              "above it: " + ", ".join(over) if over else "every run at or below it"),
    ]


def _measured(c: compare.Comparison) -> list[str]:
    lines = []
    for u in c.disturbances:
        lines.append(f"disturbance {u}: {c.row(c.schemes[0], c.values[0], u).conditions}; H = {c.horizon_s:g} s")
        for v in c.values:
            cells = "; ".join(f"{k} {c.row(k, v, u).R_s_mean:.3g} (g = {c.row(k, v, u).bits_per_packet}, its bound "
                              f"{c.row(k, v, u).bound:.3g}{', ' + c.row(k, v, u).label if c.row(k, v, u).label else ''})"
                              for k in c.schemes)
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
