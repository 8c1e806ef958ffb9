"""The comparison figures of `ncs figures`: R_s of the timing, no-timing and periodic schemes against
gamma on the scalar plant of Fig. comparision1 and on the pendulum, each with its own rate bound
and the data-rate line (ncs.studies.compare), beside what the paper's thesis states.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ncs import scenario
from ncs.studies import compare
from ncs.studies.claims import Claim
from ncs.studies.figures import FORMATS, Figure, Settings

THESIS = ("\"In addition to the data payload, the reception time of the packets carries information\" "
          "(Section II), so the sensor can send fewer bits. No figure of the paper shows it: here the same "
          "points run through the paper's scheme, the same trigger with t_s sent as the tolerance cells since the "
          "previous packet (no-timing, docs/no-timing.md, no horizon) and periodic sampling with the same "
          "worst-case |z| bound (as ncs baseline designs it, its period at least (D + 1) dt).")
PAPER_FIGURE = "no figure: the paper's thesis"
# (figure label, shipped scenario, gamma range) of each comparison figure
CASES = (("compare-scalar", "scalar", 0.01, 0.2), ("compare-pendulum", "pendulum", 0.01, 0.2))


def _gammas(s: Settings, lo: float, hi: float) -> list[float]:
    n = max(4, s.points // 2)  # half the sweeps' points: three schemes run at each
    return [lo + (hi - lo) * i / (n - 1) for i in range(n)]


def _duration(s: Settings) -> float:
    """A quarter of the sweeps' run length: with three schemes at every point, the two figures cost
    about as much as one of the paper's sweeps."""
    return s.duration / 4


def runs_total(s: Settings) -> int:
    return sum(len(compare.SCHEMES) * len(_gammas(s, lo, hi)) * s.seeds for _, _, lo, hi in CASES)


def _claims(c: compare.Comparison, conditions: str) -> list[Claim]:
    """The thesis against these numbers, under the `conditions` they were run at (the disturbance,
    the run length): no-timing needs more than timing at every gamma, and each event-triggered
    scheme stays within its own rate bound."""
    above = [v for v in c.values if c.row("no-timing", v).R_s_mean > c.row("timing", v).R_s_mean]
    over = [f"{k} at gamma = {v:.3g} s" for k in ("timing", "no-timing") for v in c.values
            if not c.row(k, v).R_s_max <= c.row(k, v).bound]
    return [
        Claim("the decoder that reads the reception time needs fewer bits per second than the one that does not, "
              f"{conditions}",
              len(above) == len(c.values), f"R_s of no-timing above timing at {len(above)} of {len(c.values)} values "
                                           "of gamma"),
        Claim("each event-triggered scheme stays within its own rate bound (g/tau with its g)", not over,
              "above it: " + ", ".join(over) if over else "every run at or below it"),
    ]


def _conditions(data: dict[str, Any]) -> str:
    """What a claim on these runs holds under: 'under the uniform disturbance, 5 s runs'."""
    sc = scenario.from_dict(copy.deepcopy(data), "compare")
    return f"under the {sc.plant.disturbance.kind} disturbance (the scenario's), {sc.duration:g} s runs"


def _measured(c: compare.Comparison) -> list[str]:
    lines = []
    for v in c.values:
        cells = "; ".join(f"{k} {c.row(k, v).R_s_mean:.3g} (g = {c.row(k, v).bits_per_packet}, its bound "
                          f"{c.row(k, v).bound:.3g}{', ' + c.row(k, v).label if c.row(k, v).label else ''})"
                          for k in c.schemes)
        lines.append(f"gamma = {v:.3g} s, R_s in bit/s: {cells}")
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

            data = scenario.apply_overrides(scenario.read_file(name)[0], [f"duration={_duration(s)}"])
            c = compare.run(name, data, "", "channel.gamma", _gammas(s, lo, hi), compare.SCHEMES, s.seeds, engine,
                            progress=advanced)
            title = f"What timing is worth: {name}, R_s of each scheme against the delay bound"
            files = compare.figure(c, out / label, FORMATS, title)
            figures.append(Figure(name=label, paper_figure=PAPER_FIGURE, title=title, files=files, paper=THESIS,
                                  claims=_claims(c, _conditions(data)), measured=_measured(c),
                                  settings=f"{name}.toml, duration = {_duration(s):g} s, {s.seeds} seed(s) per point"))
    finally:
        engine.close()
    return figures
