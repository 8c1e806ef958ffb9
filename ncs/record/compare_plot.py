"""The figure of `ncs compare`: measured R_s of each scheme against the swept key, each with its own
rate bound, and the data-rate theorem's line; drawn from plain numbers (ncs.studies.compare
gives them), saved as figures_plot.save does (PNG, PDF, and a CSV of the numbers drawn).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ncs.record.figures_plot import legend_outside, pyplot, save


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


def compare_figure(title: str, x_label: str, curves: Sequence[SchemeCurve], data_rate: tuple[list[float], list[float]],
                   stem: Path, formats: Sequence[str]) -> list[Path]:
    """R_s of every scheme (markers, band: min-max over seeds) and its bound (dashed, same colour),
    with A/ln 2 (black), on a log scale: the schemes' rates differ by factors."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(11, 4.6))
    rows: list[tuple[str, float, float, str]] = []
    for i, c in enumerate(curves):
        color = f"C{i}"
        spread = f", min-max over {c.seeds} seeds" if c.seeds > 1 else ""
        if c.seeds > 1:
            ax.fill_between(c.x, c.low, c.high, color=color, alpha=0.2)
        ax.plot(c.x, c.mean, "o-", color=color, ms=4, lw=1.3, label=f"{_named(c)}: measured R_s{spread}")
        ax.plot(c.x, c.bound, "--", color=color, lw=1.0, label=f"{c.scheme}: its rate bound")
        labels = c.labels or [""] * len(c.x)
        for part, ys in (("R_s mean", c.mean), ("R_s min", c.low), ("R_s max", c.high), ("bound", c.bound)):
            rows += [(f"{c.scheme} {part}", x, y, label if math.isfinite(y) else "no design or no run")
                     for x, y, label in zip(c.x, ys, labels)]
    ax.plot(*data_rate, "-.", color="k", lw=1.2, label="data-rate theorem A/ln 2")
    rows += [("data-rate theorem A/ln 2", x, y, "") for x, y in zip(*data_rate)]
    ax.set_yscale("log")
    ax.set_xlabel(x_label)
    ax.set_ylabel("rate (bit/s), log scale")
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title(title, fontsize=9)
    legend_outside(ax)
    fig.tight_layout()
    return save(fig, stem, formats, rows)
