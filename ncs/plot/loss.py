"""The loss figure of `ncs figures`: the fraction of runs diverged by time t and R_s against the loss
probability, per plant and per policy after a give-up, with each plant's mean-square loss limit
marked. Drawn from plain numbers."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ncs.plot.figures import legend_outside, pyplot, save


@dataclass(frozen=True, kw_only=True)
class LossCurve:
    """One plant's runs under one policy against the loss probability."""

    plant: str
    policy: str  # "recovery", or "paper's packet"
    loss: list[float]
    times: list[float]  # the times t the survival is read at (s)
    diverged: list[list[float]]  # per time, per loss: the fraction of runs diverged by then
    R_s: list[float]  # mean over the seeds
    runs: int  # runs per loss
    loss_limit: float | None  # p < this keeps the loop bounded in mean square with recovery
    color: str


def loss_figure(title: str, curves: Sequence[LossCurve], notes: Sequence[str], stem: Path,
                formats: Sequence[str]) -> list[Path]:
    plt = pyplot()
    fig, (div_ax, rate_ax) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    rows: list[tuple[str, float, float, str]] = []
    marked: set[str] = set()
    for c in curves:
        marker = "o" if c.policy == "recovery" else "x"
        for t, fractions, ls in zip(c.times, c.diverged, ("--", "-")):
            label = f"{c.plant}, {c.policy}: diverged by {t:g} s"
            div_ax.plot(c.loss, fractions, marker=marker, ls=ls, color=c.color, label=label)
            rows += [(label, x, y, f"{c.runs} runs") for x, y in zip(c.loss, fractions)]
        label = f"{c.plant}, {c.policy}: R_s mean"
        rate_ax.semilogy(c.loss, c.R_s, marker=marker, ls="-", color=c.color, label=label.replace("R_s", "$R_s$"))
        rows += [(label, x, y, "") for x, y in zip(c.loss, c.R_s)]
        if c.loss_limit is not None and c.plant not in marked:
            marked.add(c.plant)
            for ax in (div_ax, rate_ax):
                ax.axvline(c.loss_limit, color=c.color, ls=":", lw=1)
            div_ax.annotate(f"{c.plant}: p e$^{{2A(D+1)dt}}$ = 1\nat {c.loss_limit:.3g}",
                            (c.loss_limit, 0.75 - 0.2 * len(marked)), textcoords="offset points", xytext=(-4, 0),
                            ha="right", color=c.color, fontsize=8)
            rows.append((f"{c.plant} mean-square loss limit with recovery", c.loss_limit, 0.0, "p e^(2A(D+1)dt) = 1"))
    div_ax.set_ylabel("fraction of runs diverged")
    div_ax.set_ylim(-0.05, 1.05)
    rate_ax.set_ylabel(r"$R_s$ (bit/s, log)")
    rate_ax.set_xlabel("packet loss probability (independent losses)")
    div_ax.set_title(title, fontsize=10)
    legend_outside(div_ax)
    legend_outside(rate_ax)
    if notes:
        fig.text(0.01, -0.02, "\n".join(notes), fontsize=7, va="top")
    return save(fig, stem, formats, rows)


@dataclass(frozen=True, kw_only=True)
class MomentCurve:
    """One loss law's running second moment (ncs.studies.loss_moment)."""

    label: str
    rate: float  # p, or the Gilbert-Elliott rho, against the limit
    limit: float  # p*: bounded in mean square iff rate < limit
    gilbert: bool
    times: list[float]  # s
    running: list[float]  # the geometric mean over the seeds of the running average of (z/J)^2 at each time
    growth: float  # that average at the horizon over at a hundredth of it, geometric mean over the seeds


def moment_figure(title: str, curves: Sequence[MomentCurve], notes: Sequence[str], stem: Path,
                  formats: Sequence[str]) -> list[Path]:
    plt = pyplot()
    fig, (run_ax, growth_ax) = plt.subplots(2, 1, figsize=(11, 8))
    rows: list[tuple[str, float, float, str]] = []
    cmap = plt.get_cmap("coolwarm")
    for c in curves:
        color = cmap(min(c.rate / (2 * c.limit), 1.0))
        label = f"{c.label} (rate {c.rate:.3g})" if c.gilbert else c.label
        run_ax.loglog(c.times, c.running, marker="s" if c.gilbert else "o", ms=3, color=color, label=label)
        rows += [(f"running E|z|^2/J^2, {label}", t, y, "") for t, y in zip(c.times, c.running)]
        growth_ax.semilogy([c.rate], [c.growth], marker="s" if c.gilbert else "o", color=color, ls="none")
        rows.append((f"growth, {label}", c.rate, c.growth, "Gilbert-Elliott" if c.gilbert else "independent"))
    if curves:
        limit = curves[0].limit
        growth_ax.axvline(limit, color="k", ls=":", lw=1)
        growth_ax.annotate(f"p* = e$^{{-2A(D+1)dt}}$ = {limit:.3g}", (limit, 1.0), textcoords="offset points",
                           xytext=(4, 8), fontsize=8)
        growth_ax.axhline(1.0, color="0.6", lw=0.8)
        rows.append(("mean-square limit p*", limit, 0.0, "p e^(2A(D+1)dt) = 1"))
    run_ax.set_xlabel("t (s, log)")
    run_ax.set_ylabel(r"$\frac{1}{t}\int_0^t |z|^2 dt\, / J^2$ (log)")
    growth_ax.set_xlabel("loss streak rate: p (independent, o) or rho(diag(1-k,1-h) P) (Gilbert-Elliott, s)")
    growth_ax.set_ylabel("growth: running average at the horizon\nover at a hundredth of it (log)")
    run_ax.set_title(title, fontsize=10)
    legend_outside(run_ax)
    if notes:
        fig.text(0.01, -0.02, "\n".join(notes), fontsize=7, va="top")
    fig.tight_layout()
    return save(fig, stem, formats, rows)
