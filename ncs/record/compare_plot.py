"""The figure of `ncs compare`: measured R_s of each scheme against the swept key, each with its own
rate bound, and the data-rate theorem's line; drawn from plain numbers (ncs.studies.compare
gives them), saved as figures_plot.save does (PNG, PDF, and a CSV of the numbers drawn).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ncs.record.figures_plot import legend_outside, panels_side_by_side, save


@dataclass(frozen=True, kw_only=True)
class SchemeCurve:
    """One scheme's runs: R_s mean and min-max over seeds at each x, and its own rate bound there."""

    scheme: str
    x: list[float]
    mean: list[float]  # nan where the scheme has no design or no run
    low: list[float]
    high: list[float]
    bound: list[float]
    seeds: int
    labels: list[str] | None = None  # per x: what the numbers hold under (a stamp's H, a period's floor), "" for none


def _named(c: SchemeCurve) -> str:
    """The scheme with its labels: one when they agree, the first ... the last when they move with x."""
    shown = list(dict.fromkeys(label for label in c.labels or () if label))
    return c.scheme if not shown else f"{c.scheme} ({' ... '.join(shown[::max(len(shown) - 1, 1)])})"


@dataclass(frozen=True, kw_only=True)
class Panel:
    """One disturbance's curves: its name ("scenario", "worst"), the conditions it stands for, and
    the data-rate line (x, A/ln 2)."""

    name: str
    conditions: str
    curves: Sequence[SchemeCurve]
    data_rate: tuple[list[float], list[float]]


def compare_figure(title: str, x_label: str, panels: Sequence[Panel], stem: Path, formats: Sequence[str]) -> list[Path]:
    """`draw_compare_figure`, written as `formats` ask (figures_plot.save)."""
    fig, rows = draw_compare_figure(title, x_label, panels)
    return save(fig, stem, formats, rows)


def draw_compare_figure(title: str, x_label: str, panels: Sequence[Panel]) -> tuple[Any, list[tuple[str, float, float, str]]]:
    """A panel per disturbance, side by side on one rate scale: R_s of every scheme (markers, band:
    min-max over seeds) and its bound (dashed, same colour), with A/ln 2 (black), on a log scale:
    the schemes' rates differ by factors. `title`, `x_label`: the figure's; `panels`: one per
    disturbance. Returns the Figure and the numbers drawn (the CSV's rows: curve, x, y, note), whose
    curves name their disturbance, their note the conditions."""
    fig, axes = panels_side_by_side(len(panels), 4.8)
    rows: list[tuple[str, float, float, str]] = []
    for ax, panel in zip(axes, panels):
        for i, c in enumerate(panel.curves):
            color = f"C{i}"
            spread = f", min-max over {c.seeds} seeds" if c.seeds > 1 else ""
            if c.seeds > 1:
                ax.fill_between(c.x, c.low, c.high, color=color, alpha=0.2)
            ax.plot(c.x, c.mean, "o-", color=color, ms=4, lw=1.3, label=f"{_named(c)}: measured R_s{spread}")
            ax.plot(c.x, c.bound, "--", color=color, lw=1.0, label=f"{c.scheme}: its rate bound over the run")
            # the note: the panel's conditions, then what this point's numbers hold under (its label)
            notes = [f"{panel.conditions}; {label}" if label else panel.conditions for label in c.labels or [""] * len(c.x)]
            for part, ys in (("R_s mean", c.mean), ("R_s min", c.low), ("R_s max", c.high), ("bound", c.bound)):
                rows += [(f"{c.scheme} {part} [{panel.name}]", x, y, note if math.isfinite(y) else "no design or no run")
                         for x, y, note in zip(c.x, ys, notes)]
        ax.plot(*panel.data_rate, "-.", color="k", lw=1.2, label="data-rate theorem A/ln 2")
        rows += [(f"data-rate theorem A/ln 2 [{panel.name}]", x, y, "") for x, y in zip(*panel.data_rate)]
        ax.set_yscale("log")
        ax.set_xlabel(x_label)
        ax.grid(True, which="both", alpha=0.3)
        ax.set_title(f"disturbance: {panel.name}\n{panel.conditions}", fontsize=8)
    axes[0].set_ylabel("rate (bit/s), log scale")
    fig.suptitle(title, fontsize=9)
    legend_outside(axes[-1])
    fig.tight_layout()
    return fig, rows
