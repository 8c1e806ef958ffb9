"""PNG figures of a run (the paper's Fig. simrespand (a)-(c), histograms) and of a sweep (Fig. (d)).

matplotlib is imported inside each function, with the file-only Agg backend, so that importing
ncs stays cheap and no display is needed.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ncs.record.analysis import Analysis


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    _pyplot().close(fig)
    return path


def run_figures(a: Analysis, out: str | Path) -> list[Path]:
    """Write error.png, mode.png, states.png, delays.png and packet_sizes.png into `out`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return [_error(a, out / "error.png"), _mode(a, out / "mode.png"), _states(a, out / "states.png"),
            _delays(a, out / "delays.png"), _packet_sizes(a, out / "packet_sizes.png")]


def _times(a: Analysis, n: int) -> list[float]:
    return [k * a.dt for k in range(n)]


def _title(a: Analysis) -> str:
    s = a.summary
    cut = " (file cut)" if a.recording.cut else ""
    return f"{s['scenario']}, gamma = {s['gamma']:g} s, M = {s['M']:g}, seed {s['seed']}{cut}"


def _error(a: Analysis, path: Path) -> Path:
    """(a): z of each channel mode with the threshold +-J, the Lemma's bound, sends and receptions."""
    plt = _pyplot()
    modes = a.summary["modes"]
    fig, axes = plt.subplots(len(modes) or 1, 1, figsize=(10, 3.4 * max(1, len(modes))), squeeze=False)
    for ax, m, ms in zip(axes[:, 0], modes, a.series.modes):
        t = _times(a, len(ms.z))
        ax.plot(t, ms.z, lw=0.8, color="C0", label="z(t_k) = s - s^")
        for sign in (1, -1):
            if math.isfinite(m["J"]):  # the periodic baseline has no threshold
                ax.axhline(sign * m["J"], color="C3", ls="--", lw=1, label="+-J (trigger)" if sign > 0 else None)
                ax.axhline(sign * m["rho0"] * m["J"], color="C2", ls=":", lw=1,
                           label="+-rho0 J (after a jump)" if sign > 0 else None)
            ax.axhline(sign * m["z_bound"], color="0.4", ls="-.", lw=1,
                       label="+-bound of Lemma lem:uperboundz" if sign > 0 else None)
        # a packet encodes z(t_s) = +-J: mark it there, with the sign the sensor saw
        level = [math.copysign(m["J"], ms.z[k]) if math.isfinite(m["J"]) else ms.z[k] for k, _, _ in ms.sent]
        ax.plot([t_s for _, t_s, _ in ms.sent], level, "v", color="k", ms=5, label="packet sent (t_s, +-J)")
        ax.plot([k * a.dt for k, _ in ms.received], [z for _, z in ms.received], ".", color="C1", ms=5,
                label="z(t_c+) after the jump")
        ax.set_xlabel("time t (s)")
        ax.set_ylabel(f"{'||z||' if isinstance(m['eigenvalue'], list) else 'z'} of mode {m['mode']} "
                      f"(lambda {_eigenvalue(m['eigenvalue'])})")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    axes[0, 0].set_title(f"(a) estimation error of each channel mode; {_title(a)}", fontsize=9)
    return _save(fig, path)


def _mode(a: Analysis, path: Path) -> Path:
    """(b): the unstable mode s = row(P^-1) x and the controller's estimate s^ = row(P^-1) x^."""
    plt = _pyplot()
    cms = a.design.channel_modes
    fig, axes = plt.subplots(len(cms) or 1, 1, figsize=(8, 3.2 * max(1, len(cms))), squeeze=False)
    for ax, cm in zip(axes[:, 0], cms):
        t = _times(a, len(a.series.x))
        # a complex mode is drawn by its real part
        ax.plot(t, [_dot(cm.row, x).real for x in a.series.x], lw=1.0, label="s (plant)")
        ax.plot(t, [_dot(cm.row, x).real for x in a.series.xhat], lw=1.0, ls="--", label="s^ (controller, after jumps)")
        ax.set_xlabel("time t (s)")
        ax.set_ylabel(f"{'Re ' if cm.is_complex else ''}mode {cm.mode.index + 1} coordinate "
                      f"(lambda {_eigenvalue(cm.eigenvalue)})")
        ax.legend(loc="upper right", fontsize=8)
    axes[0, 0].set_title(f"(b) unstable mode and its estimate; {_title(a)}", fontsize=9)
    return _save(fig, path)


def _dot(row: tuple[complex, ...], v: tuple[float, ...]) -> complex:
    return sum(r * x for r, x in zip(row, v))


def _eigenvalue(value: complex | float | list[float]) -> str:
    z = complex(*value) if isinstance(value, list) else complex(value)
    return f"{z.real:.4g}" if z.imag == 0 else f"{z.real:.4g}{z.imag:+.4g}i"


def _states(a: Analysis, path: Path) -> Path:
    """(c): every plant state."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.6))
    t = _times(a, len(a.series.x))
    for j, name in enumerate(a.design.scenario.plant.names):
        ax.plot(t, [x[j] for x in a.series.x], lw=1.0, label=name)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("plant state x_j")
    ax.set_title(f"(c) all states; {_title(a)}", fontsize=9)
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, path)


def _delays(a: Analysis, path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for cm, ms in zip(a.design.channel_modes, a.series.modes):
        ax.hist(ms.delays, bins=20, range=(0.0, cm.gamma), alpha=0.7, label=f"mode {cm.mode.index + 1}")
    ax.axvline(a.summary["gamma"], color="C3", ls="--", label="gamma (delay bound)")
    ax.set_xlabel("t_c - t_s (s), with t_s as encoded")
    ax.set_ylabel("packets")
    ax.set_title(f"delays; {_title(a)}", fontsize=9)
    ax.legend(fontsize=8)
    return _save(fig, path)


def _packet_sizes(a: Analysis, path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.6))
    n = max(1, len(a.series.modes))
    width = 0.8 / n
    sizes_seen: list[int] = []
    for i, (m, ms) in enumerate(zip(a.summary["modes"], a.series.modes)):
        sizes: dict[int, int] = {}
        for _, _, g in ms.sent:
            sizes[g] = sizes.get(g, 0) + 1
        sizes_seen += [*sizes, m["g"]]
        ax.bar([g + (i - (n - 1) / 2) * width for g in sizes], list(sizes.values()), width=width,
               color=f"C{i}", label=f"mode {m['mode']}: packets sent")
        ax.axvline(m["g"], color="k", ls="--", label=f"mode {m['mode']}: design g (eq. efkfek)")
    ax.set_xlim(min(sizes_seen, default=1) - 1.5, max(sizes_seen, default=1) + 1.5)
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.set_xlabel("packet size g (bits)")
    ax.set_ylabel("packets")
    ax.set_title(f"packet sizes; {_title(a)}", fontsize=9)
    ax.legend(fontsize=8)
    return _save(fig, path)


def rate_vs_key(points: list[dict[str, Any]], key: str, path: str | Path, title: str) -> Path:
    """Fig. simrespand(d) / comparision1: measured R_s (mean, min-max over seeds) against a swept key,
    with the sufficient bound the runs obey, eq. inftranrate, the necessary bound (solid where its
    hypotheses hold, hollow where they fail) and the data-rate line A/ln 2.

    `points` are the sweep's aggregated rows (one per grid point, sorted by `key`)."""
    plt = _pyplot()
    xs = [p[key] for p in points]
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    mean = [p["R_s_mean"] for p in points]
    ax.fill_between(xs, [p["R_s_min"] for p in points], [p["R_s_max"] for p in points], color="C0", alpha=0.25,
                    label="measured R_s, min-max over seeds")
    ax.plot(xs, mean, "o-", color="C0", ms=4, label="measured R_s, mean over seeds")
    ax.plot(xs, [p["R_s_bound_run"] for p in points], "-", color="C3",
            label="sufficient bound the run obeys (uppertrig1234 x integer g)")
    ax.plot(xs, [p["inftranrate"] for p in points], "--", color="C1", label="sufficient, eq. inftranrate (real g)")
    valid = [(x, p["necessT"]) for x, p in zip(xs, points) if p["necessT_valid"]]
    invalid = [(x, p["necessT"]) for x, p in zip(xs, points) if not p["necessT_valid"]]
    if valid:
        ax.plot(*zip(*valid), "s-", color="C2", ms=4, label="necessary, eq. necessT (hypotheses hold)")
    if invalid:
        ax.plot(*zip(*invalid), "s", mfc="none", color="C2", ms=4, alpha=0.6,
                label="eq. necessT where M <= AJ or beta <= gamma fails (not a bound)")
    ax.plot(xs, [p["data_rate"] for p in points], ":", color="k", label="data-rate theorem A/ln 2")
    positive = [v for p in points for v in (p["R_s_min"], p["R_s_bound_run"], p["data_rate"]) if v > 0]
    if positive and max(positive) / min(positive) > 30:
        ax.set_yscale("log")
    ax.set_xlabel("delay bound gamma (s)" if key == "channel.gamma" else key)
    ax.set_ylabel("information transmission rate R_s (bit/s)")
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    if not all(math.isfinite(v) for v in mean):
        ax.text(0.02, 0.02, "some runs gave no rate", transform=ax.transAxes, fontsize=7)
    return _save(fig, Path(path))
