"""Figures of a run (the paper's Fig. 6 (a)-(c), histograms) and of a sweep (Fig. 6(d)).

A channel mode has one name in every figure, legend and CSV: "mode i" as ncs numbers the modes
(the checks and the summary do too), its symbols z~_i, s~_i, s^_i; a figure of the paper adds
the paper's own number for it where that differs (the pendulum's mode 1 is the paper's s~4).
matplotlib is imported inside each function (figures_plot.pyplot), with the file-only Agg
backend, so that importing ncs stays cheap and no display is needed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ncs.paper import ref
from ncs.record.analysis import Analysis
from ncs.record.figures_plot import (
    Measured,
    RateFigure,
    draw_rate_figure,
    legend_outside,
    new_figure,
    pyplot,
    rate_figure,
    real_rate_figure,
    save,
)
from ncs.verdict.display import loops_rows
from ncs.verdict.guarantees import JUMP

if TYPE_CHECKING:
    from ncs.record.trace import Trace
    from ncs.verdict.summary import LoopsSummary, RunSummary, TheoryReport


def run_figures(a: Analysis, out: str | Path, *, signed: bool = False,
                formats: Sequence[str] = ("png",)) -> list[Path]:
    """Fig. 6 (a) error, (b) mode, (c) states, and the delay and packet-size histograms,
    into `out` in each of `formats` ("png", "pdf", "csv": the numbers drawn). (a) draws |z| as the
    paper does, or z with its sign when `signed`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return [*error_figure(a, out / "error", signed, formats), *mode_figure(a, out / "mode", formats),
            *states_figure(a, out / "states", formats), *_delays(a, out / "delays", formats),
            *_packet_sizes(a, out / "packet_sizes", formats)]


def _times(a: Analysis, n: int) -> list[float]:
    return [k * a.dt for k in range(n)]


def run_title(a: Analysis) -> str:
    """What a reader needs to know about the run under a figure: scenario, gamma, M, disturbance, seed."""
    return summary_title(a.summary, a.recording.cut)


def summary_title(s: RunSummary, cut: bool = False) -> str:
    """`run_title` of the run `s` summarizes; `cut`: its recording was cut short."""
    cut_note = " (file cut)" if cut else ""
    return (f"{s.scenario}: $\\gamma$ = {s.gamma:g} s, $M$ = {s.M:g} ({s.disturbance} disturbance), "
            f"{s.delay} delays, $T$ = {s.duration:g} s, seed {s.seed}{cut_note}")


def mode_label(mode: int, eigenvalue: complex, paper_names: Mapping[int, str] | None = None) -> str:
    """A channel mode as every figure names it: 'mode 1 ($\\lambda$ = 5.565)', and the paper's
    number for it where `paper_names` gives one that differs ('; the paper's mode 4')."""
    theirs = (paper_names or {}).get(mode)
    aside = f"; the paper's mode {theirs}" if theirs is not None and theirs != str(mode) else ""
    return f"mode {mode} ($\\lambda$ = {_eigenvalue(eigenvalue)}{aside})"


def error_figure(a: Analysis, stem: Path, signed: bool = False, formats: Sequence[str] = ("png",),
                 paper_names: Mapping[int, str] | None = None) -> list[Path]:
    """(a): |z| of each channel mode (||z|| of a complex one; z with its sign when `signed`) with the
    threshold J, rho0 J, Lemma 1's bound, the sends and the receptions."""
    plt = pyplot()
    modes = a.summary.modes
    fig, axes = plt.subplots(len(modes) or 1, 1, figsize=(10, 3.4 * max(1, len(modes))), squeeze=False)
    rows: list[tuple[str, float, float, str]] = []
    for ax, m, ms in zip(axes[:, 0], modes, a.series.modes):
        complex_mode = m.kind == "complex"
        show_sign = signed and not complex_mode  # ||z|| of a complex mode has no sign
        z_name = f"\\tilde z_{{{m.mode}}}"
        norm = f"\\|{z_name}\\|" if complex_mode else f"|{z_name}|"
        shown = f"${z_name}$" if show_sign else f"${norm}$"
        plain = f"{'z' if show_sign else '|z|'} mode {m.mode}"  # the CSV's name
        t = _times(a, len(ms.z))
        z = [v if show_sign else abs(v) for v in ms.z]
        ax.plot(t, z, lw=0.8, color="C0", label=f"{shown} at the ticks")
        signs = (1, -1) if show_sign else (1,)
        levels = []
        if math.isfinite(m.J):  # the periodic baseline has no threshold
            levels += [("$J$ (trigger)", "J", m.J, "C3", "--"),
                       (rf"$\rho_0 J$ (bound after a jump, {ref(JUMP.label_for(m.kind))})", "rho0 J", m.rho0 * m.J,
                        "C2", ":")]
        lemma = "" if m.kind == "periodic" else f"{ref('lem:uperboundz')}: "  # the baseline's bound is its own
        levels.append((f"{lemma}bound on ${norm}$", f"{lemma}bound on |z|", m.z_bound, "0.4", "-."))
        for label, name, level, color, ls in levels:
            for sign in signs:
                ax.axhline(sign * level, color=color, ls=ls, lw=1, label=label if sign > 0 else None)
            rows.append((f"{name} mode {m.mode}", 0.0, level, "threshold"))
        # a packet encodes z(t_s) = +-J: mark it there, with the sign the sensor saw
        sent = [(t_s, math.copysign(m.J, ms.z[k]) if math.isfinite(m.J) else ms.z[k]) for k, t_s, _ in ms.sent]
        sent = [(t_s, v if show_sign else abs(v)) for t_s, v in sent]
        post = [(k * a.dt, v if show_sign else abs(v)) for k, v in ms.received]
        ax.plot([p[0] for p in sent], [p[1] for p in sent], "v", color="k", ms=5, label=r"packet sent at $t_s$")
        ax.plot([p[0] for p in post], [p[1] for p in post], ".", color="C1", ms=5,
                label=f"${z_name}(t_c^+)$ after the jump")
        ax.set_xlabel("time $t$ (s)")
        ax.set_ylabel(shown)
        ax.set_title(f"{shown} of {mode_label(m.mode, m.eigenvalue, paper_names)}", fontsize=8.5)
        if not show_sign:
            ax.set_ylim(bottom=0)
        legend_outside(ax)
        rows += [(plain, tk, v, "") for tk, v in zip(t, z)] + [(f"sent mode {m.mode}", x, y, "t_s") for x, y in sent]
        rows += [(f"after jump mode {m.mode}", x, y, "t_c") for x, y in post]
    fig.suptitle(f"(a) estimation error of each channel mode; {run_title(a)}", fontsize=9)
    fig.tight_layout()
    return save(fig, stem, formats, rows)


def mode_figure(a: Analysis, stem: Path, formats: Sequence[str] = ("png",),
                paper_names: Mapping[int, str] | None = None) -> list[Path]:
    """(b): the unstable mode s = row(P^-1) x and the controller's estimate s^ = row(P^-1) x^."""
    plt = pyplot()
    cms = a.design.channel_modes
    fig, axes = plt.subplots(len(cms) or 1, 1, figsize=(9, 3.2 * max(1, len(cms))), squeeze=False)
    rows: list[tuple[str, float, float, str]] = []
    for ax, cm in zip(axes[:, 0], cms):
        t = _times(a, len(a.series.x))
        i = cm.mode.index + 1
        part = r"\mathrm{Re}\," if cm.is_complex else ""  # a complex mode is drawn by its real part
        s = [_dot(cm.row, x).real for x in a.series.x]
        s_hat = [_dot(cm.row, x).real for x in a.series.xhat]
        ax.plot(t, s, lw=1.0, label=f"${part}\\tilde s_{{{i}}}$ (plant)")
        ax.plot(t, s_hat, lw=1.0, ls="--", label=f"${part}\\hat s_{{{i}}}$ (controller's estimate, after jumps)")
        ax.set_xlabel("time $t$ (s)")
        ax.set_ylabel(f"${part}\\tilde s_{{{i}}}$, $\\hat s_{{{i}}}$")
        ax.set_title(f"{mode_label(i, cm.eigenvalue, paper_names)}", fontsize=8.5)
        legend_outside(ax)
        rows += [(f"s mode {i}", tk, v, "") for tk, v in zip(t, s)] + [(f"s hat mode {i}", tk, v, "") for tk, v in zip(t, s_hat)]
    fig.suptitle(f"(b) unstable mode and its estimate; {run_title(a)}", fontsize=9)
    fig.tight_layout()
    return save(fig, stem, formats, rows)


def _dot(row: tuple[complex, ...], v: tuple[float, ...]) -> complex:
    return sum(r * x for r, x in zip(row, v))


def _eigenvalue(z: complex) -> str:
    return f"{z.real:.4g}" if z.imag == 0 else f"{z.real:.4g}{z.imag:+.4g}i"


_GREEK = {"phi": r"\varphi", "theta": r"\theta", "omega": r"\omega", "psi": r"\psi", "alpha": r"\alpha"}


def state_label(name: str, unit: str | None) -> str:
    """A state's name typeset ("phidot" -> $\\dot\\varphi$, "x1" -> $x_1$) with its unit in brackets."""
    base, dot = (name[:-3], True) if name.endswith("dot") and len(name) > 3 else (name, False)
    stem = base.rstrip("0123456789")
    index = base[len(stem):]
    symbol = _GREEK.get(stem, stem if len(stem) == 1 else f"\\mathrm{{{stem}}}")
    if dot:
        symbol = f"\\dot{{{symbol}}}"
    text = f"${symbol}_{{{index}}}$" if index else f"${symbol}$"
    return f"{text} [{unit}]" if unit else text


def states_figure(a: Analysis, stem: Path, formats: Sequence[str] = ("png",)) -> list[Path]:
    """(c): every plant state, named and with its unit (plant.state_names, plant.state_units)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 3.6))
    t = _times(a, len(a.series.x))
    plant = a.design.scenario.plant
    units: list[str | None] = [*plant.state_units] if plant.state_units else [None] * plant.n
    rows: list[tuple[str, float, float, str]] = []
    for j, (name, unit) in enumerate(zip(plant.names, units)):
        values = [x[j] for x in a.series.x]
        ax.plot(t, values, lw=1.0, label=state_label(name, unit))
        rows += [(name, tk, v, unit or "") for tk, v in zip(t, values)]
    ax.set_xlabel("time $t$ (s)")
    ax.set_ylabel("plant state $x_j$ (units in the legend)")
    return _finish(fig, ax, f"(c) all states; {run_title(a)}", stem, formats, rows)


def _finish(fig: Any, ax: Any, title: str, stem: Path, formats: Sequence[str],
            rows: list[tuple[str, float, float, str]]) -> list[Path]:
    """A one-axes figure of a run: its title, the legend beside the data, written as `formats` ask."""
    ax.set_title(title, fontsize=9)
    legend_outside(ax)
    fig.tight_layout()
    return save(fig, stem, formats, rows)


def _integer_counts(ax: Any) -> None:
    from matplotlib.ticker import MaxNLocator

    ax.yaxis.set_major_locator(MaxNLocator(integer=True))


def _delays(a: Analysis, stem: Path, formats: Sequence[str]) -> list[Path]:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    rows: list[tuple[str, float, float, str]] = []
    for cm, ms in zip(a.design.channel_modes, a.series.modes):
        counts, edges, _ = ax.hist(ms.delays, bins=20, range=(0.0, cm.gamma), alpha=0.7,
                                   label=f"mode {cm.mode.index + 1}")
        rows += [(f"mode {cm.mode.index + 1}", float(e), float(c), "bin start") for e, c in zip(edges, counts)]
    ax.axvline(a.summary.gamma, color="C3", ls="--", label=r"$\gamma$ (delay bound)")
    ax.set_xlabel(r"$t_c - t_s$ (s), with $t_s$ as encoded")
    ax.set_ylabel("packets")
    _integer_counts(ax)
    return _finish(fig, ax, f"delays; {run_title(a)}", stem, formats, rows)


def _packet_sizes(a: Analysis, stem: Path, formats: Sequence[str]) -> list[Path]:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    n = max(1, len(a.series.modes))
    width = 0.8 / n
    sizes_seen: list[int] = []
    rows: list[tuple[str, float, float, str]] = []
    for i, (m, ms) in enumerate(zip(a.summary.modes, a.series.modes)):
        sizes: dict[int, int] = {}
        for _, _, g in ms.sent:
            sizes[g] = sizes.get(g, 0) + 1
        sizes_seen += [*sizes, m.g]
        ax.bar([g + (i - (n - 1) / 2) * width for g in sizes], list(sizes.values()), width=width,
               color=f"C{i}", label=f"mode {m.mode}: packets sent")
        ax.axvline(m.g, color="k", ls="--", label=f"mode {m.mode}: design $g${_g_rule(m.kind)}")
        rows += [(f"mode {m.mode}", float(g), float(c), "bits: packets") for g, c in sorted(sizes.items())]
    ax.set_xlim(min(sizes_seen, default=1) - 1.5, max(sizes_seen, default=1) + 1.5)
    ax.xaxis.get_major_locator().set_params(integer=True)
    _integer_counts(ax)
    ax.set_xlabel("packet size $g$ (bits)")
    ax.set_ylabel("packets")
    return _finish(fig, ax, f"packet sizes; {run_title(a)}", stem, formats, rows)


def _g_rule(kind: str) -> str:
    """Where the paper gives a mode's packet size: eq. (22) for a real mode, eq. (40) for a complex one."""
    return {"real": f" ({ref('efkfek!!!45hgree')})", "complex": f" ({ref('SufiHDpacket')})"}.get(kind, "")


def _sweep_rates(points: list[dict[str, Any]], key: str, title: str) -> RateFigure:
    """Fig. 6(d) / Fig. 3 of a sweep: measured R_s (mean, min-max over seeds) against a swept key
    with the bounds of a real mode (figures_plot.real_rate_figure)."""
    xs = [p[key] for p in points]
    measured = Measured(xs, [p["R_s_mean"] for p in points], [p["R_s_min"] for p in points],
                        [p["R_s_max"] for p in points], max(p["seeds"] for p in points))
    return real_rate_figure(
        title, r"delay bound $\gamma$ (s)" if key == "channel.gamma" else key, xs,
        bound_run=[p["R_s_bound_run"] for p in points], real_g=[p["R_s_sufficient"] for p in points],
        real_g_valid=[True] * len(points), necessary=[p["R_s_necessary"] for p in points],
        necessary_valid=[p["R_s_necessary_valid"] for p in points], data_rate=[p["data_rate"] for p in points],
        measured=measured)


def rate_vs_key(points: list[dict[str, Any]], key: str, path: str | Path, title: str) -> Path:
    """`sweep_figure` written to `path` (PNG)."""
    path = Path(path)
    rate_figure(_sweep_rates(points, key, title), path.with_suffix(""), ("png",))
    return path


def sweep_figure(points: list[dict[str, Any]], key: str, title: str) -> Any:
    """Measured R_s of a sweep against `key` with the bounds of a real mode, as a Figure.

    `points` are the sweep's aggregated rows (one per grid point, sorted by `key`); `title` the figure's."""
    return draw_rate_figure(_sweep_rates(points, key, title))[0]


def trace_figure(s: RunSummary, trace: Trace) -> Any:
    """A run from its ticks, as a Figure (`Run.plot`): each channel mode's |z| against the trigger
    J and rho0 J, the bound after a jump (the packets sent marked), then every plant state.
    `s`: the run's summary (each mode's J and rho0); `trace`: its ticks (ncs.record.trace)."""
    a = trace.arrays()
    t = a["t"]
    fig = new_figure(figsize=(10, 2.8 * (len(s.modes) + 1)))
    axes = fig.subplots(len(s.modes) + 1, 1, sharex=True, squeeze=False)[:, 0]
    for ax, m, z, bits in zip(axes, s.modes, abs(a["z"]).T, a["bits"].T):
        ax.plot(t, z, lw=0.8, color="C0", label="$|z|$ at the ticks")
        if math.isfinite(m.J):  # the periodic baseline has no threshold
            ax.axhline(m.J, color="C3", ls="--", lw=1, label="$J$ (trigger)")
            ax.axhline(m.rho0 * m.J, color="C2", ls=":", lw=1, label=rf"$\rho_0 J$ ({ref(JUMP.label_for(m.kind))})")
        ax.plot(t[bits > 0], z[bits > 0], "v", color="k", ms=4, label="packet sent")
        ax.set_ylabel(f"$|\\tilde z_{{{m.mode}}}|$")
        ax.set_ylim(bottom=0)
        ax.set_title(mode_label(m.mode, m.eigenvalue), fontsize=8.5)
        legend_outside(ax)
    states = axes[-1]
    for j, name in enumerate(trace.states):
        states.plot(t, a["x"][:, j], lw=1.0, label=state_label(name, None))
    states.set_ylabel("plant state $x_j$")
    states.set_xlabel("time $t$ (s)")
    legend_outside(states)
    fig.suptitle(summary_title(s), fontsize=9)
    fig.tight_layout()
    return fig


def theory_figure(t: TheoryReport) -> Any:
    """Every rate bound of `t` (what `ncs theory` prints), in bit/s on a log scale, a bar each, by
    channel mode; hatched where its hypotheses fail (then it bounds nothing)."""
    bars = [(f"mode {m.mode}: {b.name} ({b.equation})", b.value, b.valid)
            for m in t.modes for b in m.bounds if b.unit == "bit/s" and math.isfinite(b.value) and b.value > 0]
    fig = new_figure(figsize=(9, 0.45 * len(bars) + 1.6))
    ax = fig.subplots()
    for i, (_, value, valid) in enumerate(bars):
        ax.barh(i, value, color="C0" if valid else "none", edgecolor="C0", hatch="" if valid else "//")
    ax.set_yticks(range(len(bars)), [label for label, _, _ in bars], fontsize=8)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel("rate (bit/s), log scale; hatched: hypotheses fail, not a bound")
    ax.set_title(f"{t.scenario}: the paper's rate bounds", fontsize=9)
    fig.tight_layout()
    return fig


def loops_figure(s: LoopsSummary) -> Any:
    """A run of many loops: per loop, its longest delay against the bound the network held it to
    and its gamma (left), and its R_s (right)."""
    rows = loops_rows(s)
    loops = [r["loop"] for r in rows]
    fig = new_figure(figsize=(10, 3.8))
    left, right = fig.subplots(1, 2)
    left.bar(loops, [r["delay_max"] or 0.0 for r in rows], color="C0", label="longest delay")
    if s.network is not None:
        left.plot(loops, [r["delay_bound"] for r in rows], "_", color="C3", ms=18, mew=2, label="derived bound")
    left.plot(loops, [r["gamma"] for r in rows], "_", color="k", ms=18, mew=1, label="gamma")
    left.set_xlabel("loop (index)")
    left.set_ylabel("delay (s)")
    left.set_title("each loop's longest delay", fontsize=9)
    left.legend(fontsize=8)
    right.bar(loops, [r["R_s"] for r in rows], color="C2")
    right.set_xlabel("loop (index)")
    right.set_ylabel("R_s (bit/s)")
    right.set_title("each loop's information transmission rate", fontsize=9)
    where = "each on its own channel" if s.network is None else \
        f"{s.network.kind}, {s.network.capacity:g} bit/s, {s.network.delays_past_gamma} delays past gamma"
    fig.suptitle(f"{s.scenario}: {len(rows)} loops, {where}", fontsize=10)
    fig.tight_layout()
    return fig
