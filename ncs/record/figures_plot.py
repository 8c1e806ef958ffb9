"""The paper's rate figures (Figs. 3, 5 and 6(d)) and Fig. 4 (a complex mode's error around one
event), drawn from plain numbers; and the saving every figure of ncs shares.

A figure is written in each of `formats` ("png", "pdf", "csv"): the CSV holds the numbers drawn,
one row per point of a curve (curve, x, y, note), so a reader can check a figure without
reading the picture; a curve's CSV name is plain text, its legend label may be mathtext. Where
they cite the paper, both use its numbers (eq. (21), Lemma 2: ncs.paper), never its
LaTeX labels. matplotlib is imported lazily with the file-only Agg backend.
"""

from __future__ import annotations

import csv
import importlib
import math
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ncs.paper import ref

DPI = 150


def pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def new_figure(**kw: Any) -> Any:
    """A matplotlib Figure of its own, outside pyplot (`kw`: Figure's, e.g. figsize): the backend is
    left as the user has it, so a notebook shows the figure inline, and nothing keeps it alive
    once dropped. Saved, it renders with Agg whatever the backend."""
    from matplotlib.figure import Figure

    _inline_shown()
    return Figure(**kw)


def _inline_shown() -> None:
    """In a Jupyter kernel on the inline backend, have IPython show a bare Figure left as a cell's
    last expression: that backend registers its formatter when pyplot first loads it, and a
    notebook that never imported pyplot would otherwise show only the Figure's repr."""
    # the kernel names its backend in MPLBACKEND (ipykernel sets it, or the user did): read there,
    # since asking matplotlib would resolve and load the backend
    backend = os.environ.get("MPLBACKEND", "")
    if "ipykernel" in sys.modules and backend.startswith("module://") and "inline" in backend:
        importlib.import_module(backend.removeprefix("module://"))  # on import it registers its formatter


def panels_side_by_side(n: int, height: float) -> tuple[Any, Any]:
    """A figure of `n` panels side by side on one y scale, 5.5 in wide each and 3 in more for a
    legend outside; its row of axes."""
    fig = new_figure(figsize=(5.5 * n + 3, height))
    return fig, fig.subplots(1, n, sharey=True, squeeze=False)[0]


def save(fig: Any, stem: Path, formats: Sequence[str], rows: list[tuple[str, float, float, str]]) -> list[Path]:
    """Write `fig` as stem.png / stem.pdf and `rows` (curve, x, y, note) as stem.csv, as `formats` ask."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for fmt in formats:
        path = stem.with_suffix(f".{fmt}")
        if fmt == "csv":
            write_rows(path, ("curve", "x", "y", "note"), rows)
        else:
            fig.savefig(path, dpi=DPI, bbox_inches="tight")
        written.append(path)
    pyplot().close(fig)
    return written


def write_rows(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> Path:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)
    return path


def legend_outside(ax: Any, **kw: Any) -> None:
    """The legend right of the axes, so it never hides data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0, **kw)


@dataclass(frozen=True)
class RateCurve:
    """One bound against the swept delay bound: drawn solid where `valid`, marked where not."""

    label: str  # the legend's, mathtext: what it is, then the paper's number ("Theorem 1: ..., eq. (21)")
    name: str  # the CSV's: the same in plain text
    x: list[float]
    y: list[float]
    valid: list[bool]
    color: str
    style: str = "-"
    invalid_label: str = "hypotheses fail there: not a bound"
    near_rate: bool = False  # also drawn in the linear panel beside the measured rate


@dataclass(frozen=True)
class Measured:
    """Measured R_s at each swept value: mean and min-max over seeds."""

    x: list[float]
    mean: list[float]
    low: list[float]
    high: list[float]
    seeds: int
    label: str = r"measured $R_s$"
    name: str = "measured R_s"


@dataclass(frozen=True)
class RateFigure:
    title: str
    x_label: str
    bounds: list[RateCurve]
    baseline: RateCurve  # the data-rate theorem's line
    measured: Measured | None = None
    notes: list[str] = field(default_factory=list)


def rate_figure(f: RateFigure, stem: Path, formats: Sequence[str]) -> list[Path]:
    """`draw_rate_figure`, written as `formats` ask (`save`)."""
    fig, rows = draw_rate_figure(f)
    return save(fig, stem, formats, rows)


def draw_rate_figure(f: RateFigure) -> tuple[Any, list[tuple[str, float, float, str]]]:
    """`f` drawn; returns the Figure and the numbers drawn (curve, x, y, note). Top: every bound on
    a log scale, each solid only where it is defined, valid and > 0, the points where it is not
    marked (hollow: hypotheses fail; at the bottom edge: clamped at 0). Bottom, on a linear scale:
    measured R_s against the data-rate line and the valid bounds near it."""
    panels = 2 if f.measured is not None else 1
    fig = new_figure(figsize=(12.5, 3.6 * panels + 0.4))
    axes = fig.subplots(panels, 1, sharex=True, squeeze=False)
    top = axes[0, 0]
    rows: list[tuple[str, float, float, str]] = []
    for c in [*f.bounds, f.baseline]:
        rows += _draw_curve(top, c)
    if f.measured is not None:
        rows += _draw_measured(top, f.measured)
    top.set_yscale("log")
    top.set_ylabel(r"rate (bit/s), log scale")
    top.grid(True, which="both", alpha=0.3)
    legend_outside(top)
    top.set_title(f.title, fontsize=9)
    if f.measured is not None:
        bottom = axes[1, 0]
        _draw_measured(bottom, f.measured)
        near = [c for c in f.bounds if c.near_rate]
        for c in [*near, f.baseline]:
            _draw_curve(bottom, c, mark_invalid=False)
        top_value = max([*f.measured.high, *f.baseline.y])
        bottom.set_ylim(0, 1.35 * top_value)
        bottom.set_ylabel(r"rate (bit/s), linear")
        bottom.grid(True, alpha=0.3)
        legend_outside(bottom)
        bottom.set_title("the same, near the data-rate line: measured $R_s$ against it", fontsize=9)
    axes[-1, 0].set_xlabel(f.x_label)
    for i, note in enumerate(f.notes):
        fig.text(0.01, -0.02 - 0.035 * i, note, fontsize=7.5, ha="left", va="top")
    fig.tight_layout()
    return fig, rows


def _draw_curve(ax: Any, c: RateCurve, mark_invalid: bool = True) -> list[tuple[str, float, float, str]]:
    good = [(x, y) for x, y, v in zip(c.x, c.y, c.valid) if v and y > 0 and math.isfinite(y)]
    bad = [(x, y) for x, y, v in zip(c.x, c.y, c.valid) if not v and y > 0 and math.isfinite(y)]
    zero = [x for x, y, v in zip(c.x, c.y, c.valid) if v and y == 0]
    if good:
        ax.plot(*zip(*_runs_only(c.x, c.y, c.valid)), c.style, color=c.color, lw=1.4, ms=3, label=c.label)
    if bad and mark_invalid:
        ax.plot(*zip(*bad), "o", mfc="none", color=c.color, ms=3.5, alpha=0.6,
                label=f"{_short(c.label)}: {c.invalid_label}")
    if zero and mark_invalid:
        ax.plot(zero, [0.0] * len(zero), "v", color=c.color, ms=5, clip_on=False,
                transform=ax.get_xaxis_transform(),
                label=f"{_short(c.label)} = 0 (packet size clamped at 0)")
    return [(c.name, x, y, "valid" if v else "not valid") for x, y, v in zip(c.x, c.y, c.valid)]


def _runs_only(x: list[float], y: list[float], valid: list[bool]) -> list[tuple[float, float]]:
    """The points to join: NaN where the curve is not drawn, so matplotlib breaks the line there."""
    return [(a, b if v and b > 0 and math.isfinite(b) else math.nan) for a, b, v in zip(x, y, valid)]


def _short(label: str) -> str:
    return label.split(",")[0]


def _draw_measured(ax: Any, m: Measured) -> list[tuple[str, float, float, str]]:
    if m.seeds > 1:
        ax.fill_between(m.x, m.low, m.high, color="C0", alpha=0.25, label=f"{m.label}, min-max over {m.seeds} seeds")
    ax.plot(m.x, m.mean, "o-", color="C0", ms=4, lw=1.2,
            label=f"{m.label}, mean over {m.seeds} seeds" if m.seeds > 1 else f"{m.label}, one seed")
    return [(f"{m.name} {part}", x, y, f"{m.seeds} seeds")
            for part, ys in (("mean", m.mean), ("min", m.low), ("max", m.high)) for x, y in zip(m.x, ys)]


@dataclass(frozen=True)
class PhasePlane:
    """Fig. 4: z(t) of a complex mode in the plane around one event, and the phase code."""

    title: str
    t: list[float]
    z: list[complex]  # z(t_k) in the window
    event_index: int  # index in `t` of the first tick after the jump at the reception t_c
    J: float
    rho0: float
    phase_bits: int
    z_s: complex  # z(t_s) of the event, as the sensor located it
    decoded_phase: float  # centre of its phase sector


def phase_figure(p: PhasePlane, stem: Path, formats: Sequence[str]) -> list[Path]:
    plt = pyplot()
    import numpy as np

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10.5, 4.6))
    circle = np.linspace(0.0, 2 * math.pi, 400)
    for a, radius, label, ls in ((ax, p.J, "$J$ (trigger)", "--"), (ax, p.rho0 * p.J, r"$\rho_0 J$", ":"),
                                 (bx, p.J, "$J$", "--")):
        a.plot(radius * np.cos(circle), radius * np.sin(circle), ls, color="C3" if radius == p.J else "C2",
               lw=1, label=label)
    k = p.event_index
    before, after = p.z[:k], p.z[k:]
    ax.plot([z.real for z in before], [z.imag for z in before], color="C0", lw=1.2, label="$z(t)$ before the event")
    ax.plot([z.real for z in after], [z.imag for z in after], color="C1", lw=1.2,
            label=r"$z(t)$ after the jump at $t_c$")
    ax.annotate("", xy=(after[0].real, after[0].imag), xytext=(before[-1].real, before[-1].imag),
                arrowprops={"arrowstyle": "->", "color": "0.4", "ls": "--"})
    ax.plot([p.z_s.real], [p.z_s.imag], "v", color="k", ms=6, label=r"$z(t_s)$: $\|z\| = J$, packet sent")
    ax.plot([before[-1].real], [before[-1].imag], "s", color="C3", ms=5, mfc="none",
            label=r"$z(t_c^-)$, just before the jump")
    ax.plot([after[0].real], [after[0].imag], "o", color="C1", ms=5, label=r"$z(t_c^+)$ after the jump (arrow)")
    ax.set_title("(a) state estimation error around one event", fontsize=9)
    # (b): 2^lambda sectors of the phase, z(t_s) and the centre of its sector
    sectors = 2 ** p.phase_bits
    for i in range(sectors):
        edge = 2 * math.pi * i / sectors
        bx.plot([0, p.J * math.cos(edge)], [0, p.J * math.sin(edge)], color="0.7", lw=0.7)
    bx.plot([0, p.z_s.real], [0, p.z_s.imag], color="k", lw=1.2, label=r"$z(t_s)$")
    bx.plot([0, p.J * math.cos(p.decoded_phase)], [0, p.J * math.sin(p.decoded_phase)], color="C1", lw=1.2,
            ls="--", label=r"$q(z(t_s))$: centre of its sector")
    bx.set_title(rf"(b) phase of $z(t_s)$ in $2^\lambda = {sectors}$ sectors ($\lambda = {p.phase_bits}$ bits), "
                 rf"$|\omega| \leq \pi/2^\lambda$", fontsize=9)
    for a in (ax, bx):
        a.set_aspect("equal")
        a.set_xlabel(r"$\mathrm{Re}\, z$")
        a.set_ylabel(r"$\mathrm{Im}\, z$")
        a.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=7.5, ncol=2)
    bx.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=7.5)
    fig.suptitle(p.title, fontsize=9)
    fig.tight_layout()
    rows = [("Re z", t, z.real, "") for t, z in zip(p.t, p.z)] + [("Im z", t, z.imag, "") for t, z in zip(p.t, p.z)]
    rows += [("J", 0.0, p.J, ""), ("rho0 J", 0.0, p.rho0 * p.J, ""), ("phase of z(t_s)", 0.0, _phase(p.z_s), ""),
             ("decoded phase", 0.0, p.decoded_phase, f"{sectors} sectors")]
    return save(fig, stem, formats, rows)


def _phase(z: complex) -> float:
    return math.atan2(z.imag, z.real)  # a plot label only: never feeds a run


def real_rate_figure(title: str, x_label: str, x: list[float], *, bound_run: list[float], real_g: list[float],
                     real_g_valid: list[bool], necessary: list[float], necessary_valid: list[bool],
                     data_rate: list[float], measured: Measured | None, notes: list[str] | None = None) -> RateFigure:
    """The bounds of a real mode against the delay bound (Figs. 3 and 6(d))."""
    everywhere = [True] * len(x)
    return RateFigure(title, x_label, [
        bound_run_curve(x, bound_run, ref("efkfek!!!45hgree")),
        RateCurve(rf"{ref('thm:suf-cond-ET')}: sufficient $R_s$ with real $g$, {ref('inftranrate')}",
                  f"sufficient R_s with real g ({ref('inftranrate')})", x, real_g, real_g_valid, "C1", "--"),
        RateCurve(rf"{ref('THM:NECESAAPP')}: necessary $R_s$, {ref('necessT')}", f"necessary R_s ({ref('necessT')})",
                  x, necessary, necessary_valid, "C2", "s:",
                  r"$M \leq AJ$ or $\beta \leq \gamma$ fails there: not a bound", near_rate=True),
    ], RateCurve(r"data-rate theorem $A/\ln 2$", "data-rate theorem A/ln 2", x, data_rate, everywhere, "k", "-."),
        measured, notes or [])


def bound_run_curve(x: list[float], y: list[float], g_rule: str) -> RateCurve:
    """The rate bound a run is held to: Lemma 2's triggering rate (eq. (16)) times the integer g it sends."""
    return RateCurve(rf"bound the run obeys: {ref('le:mine')}'s rate {ref('uppertrig1234')} $\times$ integer $g$ "
                     rf"({g_rule})", f"bound the run obeys ({ref('uppertrig1234')} x integer g of {g_rule})",
                     x, y, [True] * len(x), "C3")
