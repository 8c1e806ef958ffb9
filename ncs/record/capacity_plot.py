"""The capacity figure of `ncs figures`: loops a link carries against its capacity, one curve per
scheme, a panel per framing; drawn from plain numbers (ncs.studies.capacity_figure gives them),
saved as figures_plot.save does (PNG, PDF, and a CSV of the numbers drawn).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ncs.record.figures_plot import legend_outside, new_figure, panels_side_by_side, save


@dataclass(frozen=True, kw_only=True)
class CountCurve:
    """One scheme's count at each capacity, and which counts a run confirmed."""

    scheme: str
    capacity: list[float]  # bit/s
    loops: list[int]  # the most loops with a design (0: not one)
    confirmed: list[bool]  # a run of that many loops held every guarantee with no delay past gamma


@dataclass(frozen=True, kw_only=True)
class FramingPanel:
    framing: str  # what each packet carries besides its payload, for the panel's title
    curves: Sequence[CountCurve]


def capacity_figure(title: str, footer: str, panels: Sequence[FramingPanel], stem: Path,
                    formats: Sequence[str]) -> list[Path]:
    """`draw_capacity_figure`, written as `formats` ask (figures_plot.save)."""
    fig, rows = draw_capacity_figure(title, footer, panels)
    return save(fig, stem, formats, rows)


def draw_capacity_figure(title: str, footer: str,
                         panels: Sequence[FramingPanel]) -> tuple[Any, list[tuple[str, float, float, str]]]:
    """A panel per framing, side by side on one loops scale: each scheme's count against the
    capacity (log-log: both span decades), a filled marker where a run confirmed it, an open one
    where none ran. `footer`: the conditions. Returns the Figure and the numbers drawn (curve,
    capacity, loops, note)."""
    fig, axes = panels_side_by_side(len(panels), 5.0)
    rows: list[tuple[str, float, float, str]] = []
    for ax, panel in zip(axes, panels):
        for i, c in enumerate(panel.curves):
            color = f"C{i}"
            ax.plot(c.capacity, c.loops, "-", color=color, lw=1.3, label=f"{c.scheme}: most loops with a design")
            ran = [(x, y) for x, y, ok in zip(c.capacity, c.loops, c.confirmed) if ok]
            if ran:
                ax.plot(*zip(*ran), "o", color=color, ms=6, label=f"{c.scheme}: confirmed by a run")
            ax.plot(c.capacity, c.loops, "o", color=color, ms=6, mfc="none")
            rows += [(f"{c.scheme} [{panel.framing}]", x, y, "confirmed by a run" if ok else "analytic count, no run")
                     for x, y, ok in zip(c.capacity, c.loops, c.confirmed)]
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("link capacity C (bit/s), log scale")
        ax.grid(True, which="both", alpha=0.3)
        ax.set_title(f"framing: {panel.framing}", fontsize=8)
    axes[0].set_ylabel("loops carried (count), log scale")
    fig.suptitle(title, fontsize=9)
    fig.text(0.01, 0.01, footer, fontsize=7, ha="left", va="bottom", wrap=True)
    legend_outside(axes[-1])
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return fig, rows


def report_figure(report: Any) -> Any:
    """`ncs.capacity`'s result (a CapacityReport): the most loops each scheme carries, a bar each,
    its gamma* and whether a run confirmed it written on the bar; the network and T in the title."""
    fig = new_figure(figsize=(6, 3.6))
    ax = fig.subplots()
    rows = report.rows
    ax.bar([r.scheme for r in rows], [r.max_loops for r in rows], color=[f"C{i}" for i in range(len(rows))])
    for i, r in enumerate(rows):
        note = ("no loop" if r.gamma is None else f"gamma* {r.gamma:.3g} s") + ("" if r.ok else ", NOT confirmed")
        ax.annotate(note, (i, r.max_loops), ha="center", va="bottom", fontsize=8)
    ax.set_ylabel("loops carried (count)")
    ax.set_xlabel("scheme (scheme.kind)")
    ax.set_title(f"{report.scenario}: loops on {report.network}; runs of T = {report.duration:g} s", fontsize=8)
    fig.tight_layout()
    return fig
