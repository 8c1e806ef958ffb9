"""The loss figure of `ncs figures`: R_s and the worst |z|/J against the loss probability, per plant,
with the loss at which each plant stops being bounded marked. Drawn from plain numbers."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ncs.record.figures_plot import legend_outside, pyplot, save


@dataclass(frozen=True, kw_only=True)
class LossCurve:
    """One plant's runs against the loss probability: the mean and range over its seeds."""

    plant: str
    loss: list[float]
    R_s: list[float]  # mean over the seeds
    R_s_range: list[tuple[float, float]]
    z_over_J: list[float]  # the largest over the seeds (the worst run)
    unbounded_from: float | None  # the smallest loss from which most runs diverged; None: none did
    color: str


def loss_figure(title: str, curves: Sequence[LossCurve], notes: Sequence[str], stem: Path,
                formats: Sequence[str]) -> list[Path]:
    plt = pyplot()
    fig, (rate_ax, z_ax) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    rows: list[tuple[str, float, float, str]] = []
    for c in curves:
        low, high = zip(*c.R_s_range)
        rate_ax.fill_between(c.loss, low, high, color=c.color, alpha=0.15)
        rate_ax.plot(c.loss, c.R_s, "o-", color=c.color, label=f"{c.plant}: measured $R_s$ (mean, range over seeds)")
        z_ax.semilogy(c.loss, c.z_over_J, "s-", color=c.color, label=f"{c.plant}: worst $|z|/J$")
        rows += [(f"{c.plant} R_s mean", x, y, "") for x, y in zip(c.loss, c.R_s)]
        rows += [(f"{c.plant} worst |z|/J", x, y, "") for x, y in zip(c.loss, c.z_over_J)]
        if c.unbounded_from is not None:
            for ax in (rate_ax, z_ax):
                ax.axvline(c.unbounded_from, color=c.color, ls="--", lw=1)
            z_ax.annotate(f"{c.plant} unbounded\nfrom loss {c.unbounded_from:.3g}", (c.unbounded_from, 1.0),
                          textcoords="offset points", xytext=(4, 8), color=c.color, fontsize=8)
            rows.append((f"{c.plant} unbounded from", c.unbounded_from, 0.0, "most runs diverged from here on"))
    z_ax.axhline(1.0, color="k", lw=0.8, ls=":")
    rate_ax.set_ylabel(r"$R_s$ (bit/s)")
    z_ax.set_ylabel(r"worst $|z|/J$ (log)")
    z_ax.set_xlabel("packet loss probability (independent losses)")
    rate_ax.set_title(title, fontsize=10)
    legend_outside(rate_ax)
    legend_outside(z_ax)
    if notes:
        fig.text(0.01, -0.02, "\n".join(notes), fontsize=7, va="top")
    return save(fig, stem, formats, rows)
