"""`ncs figures`: every figure of the paper a run can reproduce, from the shipped scenarios.

Fig. comparision1 (scalar plant: the bounds against gamma, with measured R_s), Fig. simrespand
(a)-(c) (one pendulum run at the paper's M = 0.05, g = 4 bits, gamma = 0.1 s, T = 5 s) and (d)
(R_s against gamma at M = 0.2, g by eq. efkfek!!!45hgree), Fig. triggering-cricle (a complex
mode's z around one event, and its phase sectors) and Fig. complex-rate-figures (eq.
inftranratecomplex against gamma). Each is written as PNG, PDF and a CSV of the numbers drawn,
and index.md shows each beside what the paper states about it and what the runs measured.

The gamma sweeps run on the engine of `ncs sweep` (ncs.studies.engines: spawned workers, never
forked ones); the bounds are evaluated on a finer gamma grid from the design alone (no run needed).
"""

from __future__ import annotations

import copy
import math
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ncs import scenario
from ncs.errors import RunError
from ncs.numeric import exact
from ncs.plants.model import design_for
from ncs.record import figures_plot as fp
from ncs.runtime.local import simulate
from ncs.scheme import coding
from ncs.studies import loss_figure
from ncs.studies.sweep import Axis, Task, tasks_for

FORMATS = ("png", "pdf", "csv")
THEORY_POINTS = 40  # gamma values at which the bounds are drawn


@dataclass(frozen=True)
class Settings:
    """How much to run: `quick` is for a check (under a minute on 2 cores), the full set for the paper."""

    points: int  # gamma values run per sweep
    seeds: int  # runs per gamma value
    duration: float  # s of each sweep run
    jobs: int = 2

    @property
    def label(self) -> str:
        return f"{self.points} values of gamma x {self.seeds} seed(s) x {self.duration:g} s per sweep"


QUICK = Settings(points=6, seeds=2, duration=20.0)
FULL = Settings(points=20, seeds=5, duration=100.0)


def plain(tex: str) -> str:
    """A figure title's text form, for index.md and the terminal: mathtext's $ and backslashes dropped."""
    for tex_name, text in ((r"\rho_0", "rho0"), (r"\gamma", "gamma"), (r"\lambda", "lambda"), ("$", "")):
        tex = tex.replace(tex_name, text)
    return tex


@dataclass
class Figure:
    label: str  # the paper's LaTeX label
    title: str  # mathtext allowed; plain(title) is its text form
    files: list[Path]
    paper: str  # what the paper states about it
    measured: list[str] = field(default_factory=list)  # what these runs show, with numbers
    settings: str = ""


# What the paper says under each figure (caption and text), quoted for index.md.
PAPER = {
    "comparision1": "Sufficient (eq. inftranrate) and necessary (eq. necessT) transmission rates against the delay "
                    "bound gamma; A = 5.5651, rho0 = 0.1, b = 1.0001, M = 0.4, J = M (e^(A gamma) - 1)/(A rho0) + 0.1; "
                    "the data-rate theorem needs R_c >= A/ln 2 = 8.02874. \"For sufficiently small delay values the "
                    "timing information is substantial\" (sufficient rate below A/ln 2); \"for larger values of delay, "
                    "R_s exceeds the access rate prescribed by the data-rate theorem\".",
    "simrespand-a": "(a) the triggering threshold and the absolute value of the state estimation error of the unstable "
                    "mode, |z~4(t)|; gamma = 0.1 s, g = 4 bits, M = 0.05, T = 5 s, dt = 0.005 s. \"The amount this error "
                    "exceeds the triggering threshold depends on the random delay upper bounded by gamma.\"",
    "simrespand-b": "(b) the unstable state s~4 and its estimate s^4 (same settings as (a)).",
    "simrespand-c": "(c) all the states of the linearized plant (same settings as (a)).",
    "simrespand-d": "(d) the information transmission rate in simulation against gamma, compared to the data-rate "
                    "theorem, with g by eq. efkfek!!!45hgree and M = 0.2; the rate starts at gamma = 2 dt = 0.01 s. "
                    "\"For small gamma, the plant is ISpS with an information transmission rate smaller than the one "
                    "prescribed by the data-rate theorem.\"",
    "triggering-cricle": "(a) the state estimation error before and after an event: it spirals (Im A) until it hits the "
                         "threshold J, overshoots by the delay, and jumps back inside the circle; A = 0.3 + 2i, "
                         "B = 0.2, u = -8 x^, M = 0.2, gamma = 0.05 s, rho0 = 0.9, J = 0.0173. (b) estimation of the "
                         "phase angle after an event from lambda bits: |omega| <= pi/2^lambda.",
    "complex-rate-figures": "Sufficient rate eq. inftranratecomplex against gamma; A = 1 + i, B = 0.5, M = 0.1, "
                            "rho0 = 0.9, b = 1.0001; data-rate 2 Re(A)/ln 2 = 2.885. \"For small values of the delay, "
                            "the sufficient information transmission rate is smaller than the rate required by the "
                            "data-rate result; as gamma increases, it increases accordingly.\"",
}


def _data(name: str, overrides: Sequence[str]) -> dict[str, Any]:
    data, _ = scenario.read_file(name)
    return scenario.apply_overrides(data, list(overrides))


def _at(data: dict[str, Any], **keys: Any) -> scenario.Scenario:
    """The scenario with dotted keys set, e.g. _at(data, **{"channel.gamma": 0.05})."""
    data = copy.deepcopy(data)
    scenario.apply_overrides(data, [f"{k}={v!r}" for k, v in keys.items()])
    return scenario.from_dict(data, f"{data.get('name')} at {keys}")


def _grid(lo: float, hi: float, n: int) -> list[float]:
    return [lo] if n == 1 else [lo + (hi - lo) * i / (n - 1) for i in range(n)]


# --- the runs of a gamma sweep ---------------------------------------------------------------

GAMMA = "channel.gamma"


def _run_all(sweeps: Sequence[Sweep], s: Settings, progress: Callable[[int], Any]) -> dict[str, list[dict[str, Any]]]:
    """Every run of the gamma sweeps, by figure label: a row each (R_s, ok, ...) from the engine
    and the points of `ncs sweep` (ncs.studies.engines: this process, or s.jobs spawned ones)."""
    from ncs.studies import engines
    from ncs.studies import sweep as sw_module

    engine = engines.make("sim", s.jobs, None, lambda: False)
    try:
        out = {}
        for sw in sweeps:
            done = [0]

            def advanced(p: sw_module.Progress, done: list[int] = done) -> None:
                progress(p.done - done[0])
                done[0] = p.done

            result = sw_module.sweep(sw.tasks(s), [sw.axis], engine, advanced)
            failed = [r["error"] for r in result.rows if r["error"]]
            if failed:
                raise RunError(f"ncs figures, {sw.label}: {len(failed)} run(s) failed; the first: {failed[0]}")
            out[sw.label] = result.rows
        return out
    finally:
        engine.close()


def _measured(rows: list[dict[str, Any]], seeds: int) -> fp.Measured:
    by_gamma: dict[float, list[float]] = {}
    for r in rows:
        by_gamma.setdefault(r[GAMMA], []).append(r["R_s"])
    xs = sorted(by_gamma)
    return fp.Measured(xs, [statistics.fmean(by_gamma[x]) for x in xs], [min(by_gamma[x]) for x in xs],
                       [max(by_gamma[x]) for x in xs], seeds)


def _bounds(data: dict[str, Any], gammas: list[float]) -> dict[str, list[dict[str, Any]]]:
    """Each bound of the first channel mode at every gamma, by equation: [{"value", "valid"}, ...]."""
    out: dict[str, list[dict[str, Any]]] = {}
    for gamma in gammas:
        cm = design_for(_at(data, **{"channel.gamma": gamma})).channel_modes[0]
        for b in cm.bounds():
            out.setdefault(b.equation, []).append({"value": b.value, "valid": b.valid})
    return out


@dataclass(frozen=True)
class Sweep:
    """A sweep of one scenario along `axis` (gamma, unless said): which runs, and over which range."""

    label: str
    data: dict[str, Any]
    lo: float
    hi: float
    axis: str = GAMMA

    def tasks(self, s: Settings) -> list[Task]:
        return tasks_for(self.data, "", [Axis(self.axis, tuple(_grid(self.lo, self.hi, s.points)))], s.seeds, None)


def _sweeps(s: Settings) -> list[Sweep]:
    duration = [f"duration={s.duration}"]
    return [
        Sweep("comparision1", _data("scalar", duration), 0.01, 0.2),
        Sweep("simrespand-d", _data("pendulum", duration), 0.01, 0.2),
        Sweep("complex-rate-figures", _data("complex-rate", duration), 0.005, 0.2),
        *(Sweep(label, _data(name, duration), *loss_figure.LOSS_RANGE, axis=loss_figure.LOSS)
          for label, name, _ in loss_figure.PLANTS),
    ]


def _values(bounds: dict[str, list[dict[str, Any]]], eq: str) -> tuple[list[float], list[bool]]:
    return [b["value"] for b in bounds[eq]], [b["valid"] for b in bounds[eq]]


def _crossing(m: fp.Measured, line: float) -> str:
    """Where measured R_s passes the data-rate line, in words with numbers."""
    below = [x for x, y in zip(m.x, m.mean) if y < line]
    above = [x for x, y in zip(m.x, m.mean) if y >= line]
    return (f"measured R_s (mean) is below the data-rate line {line:.4g} bit/s at gamma = "
            f"{', '.join(f'{x:.3g}' for x in below) or 'none'} s and at or above it at gamma = "
            f"{', '.join(f'{x:.3g}' for x in above) or 'none'} s "
            f"({m.mean[0]:.3g} bit/s at {m.x[0]:.3g} s, {m.mean[-1]:.3g} bit/s at {m.x[-1]:.3g} s)")


def _real_rate(sw: Sweep, rows: list[dict[str, Any]], s: Settings, out: Path, title: str) -> Figure:
    gammas = _grid(sw.lo, sw.hi, THEORY_POINTS)
    b = _bounds(sw.data, gammas)
    m = _measured(rows, s.seeds)
    real_g, real_g_valid = _values(b, "inftranrate")
    necessary, necessary_valid = _values(b, "necessT")
    data_rate = b["A/ln2"][0]["value"]
    sc = _at(sw.data)
    notes = [f"{s.seeds} seed(s) x {s.duration:g} s per gamma; M = {sc.plant.disturbance.bound:g} "
             f"({sc.plant.disturbance.kind}), rho0 = {sc.scheme.rho0:g}, b = {sc.scheme.b:g}, dt = {sc.dt:g} s, "
             f"J by the paper's rule + {sc.scheme.J_margin:g}."]
    figure = fp.real_rate_figure(
        title, r"delay bound $\gamma$ (s)", gammas, bound_run=_values(b, "uppertrig1234 x g")[0], real_g=real_g,
        real_g_valid=real_g_valid, necessary=necessary, necessary_valid=necessary_valid,
        data_rate=[data_rate] * len(gammas), measured=m, notes=notes)
    files = fp.rate_figure(figure, out / sw.label, FORMATS)
    zero = [g for g, v in zip(gammas, real_g) if v == 0]
    valid_nec = [g for g, v in zip(gammas, necessary_valid) if v]
    below = [g for g, v in zip(gammas, real_g) if v < data_rate]
    return Figure(sw.label, title, files, PAPER[sw.label], [
        _crossing(m, data_rate),
        f"eq. inftranrate (real g) lies below A/ln 2 for gamma up to {max(below, default=math.nan):.3g} s"
        + (f"; its g of eq. Sufi!!221 clamps at 0 for gamma <= {max(zero):.3g} s (timing alone suffices there)"
           if zero else ""),
        f"eq. necessT's hypotheses (M <= AJ, beta <= gamma) hold only for gamma >= {min(valid_nec):.3g} s"
        if valid_nec else "eq. necessT's hypotheses fail over the whole range",
        f"{sum(not r['ok'] for r in rows)} of {len(rows)} runs broke a guarantee",
    ], s.label)


def _complex_rate(sw: Sweep, rows: list[dict[str, Any]], s: Settings, out: Path) -> Figure:
    gammas = _grid(sw.lo, sw.hi, THEORY_POINTS)
    b = _bounds(sw.data, gammas)
    m = _measured(rows, s.seeds)
    rate, _ = _values(b, "inftranratecomplex")
    rate_valid = [bool(v) for v in _values(b, "SufiHDpacket")[1][1::2]]  # the integer g's validity
    data_rate = b["2ReA/ln2"][0]["value"]
    sc = _at(sw.data)
    everywhere = [True] * len(gammas)
    figure = fp.RateFigure(
        f"Fig. complex-rate-figures: complex mode $A$ = 1 + i, $M$ = {sc.plant.disturbance.bound:g} "
        f"({sc.plant.disturbance.kind}), $\\rho_0$ = {sc.scheme.rho0:g}, $b$ = {sc.scheme.b:g}", r"delay bound $\gamma$ (s)", [
            fp.RateCurve(r"bound the run obeys: Lemma 2's rate $\times$ integer $g$", gammas,
                         _values(b, "uppertrig1234 x g")[0], everywhere, "C3"),
            fp.RateCurve(r"Theorem 4: sufficient $R_s$, inftranratecomplex", gammas, rate, rate_valid, "C1", "--",
                         "no admissible packet size there"),
        ], fp.RateCurve(r"data-rate theorem $2\,\mathrm{Re}(A)/\ln 2$ (Theorem 3)", gammas, [data_rate] * len(gammas),
                        everywhere, "k", "-."), m,
        [f"{s.seeds} seed(s) x {s.duration:g} s per gamma; lambda phase bits: the smallest eq. loweboundonrho012 "
         f"admits; J by the caption's rule. The bounds jump where lambda or the integer g (at which zeta is "
         f"taken) changes with gamma."])
    files = fp.rate_figure(figure, out / sw.label, FORMATS)
    below = [g for g, v in zip(gammas, rate) if v < data_rate]
    return Figure(sw.label, figure.title, files, PAPER[sw.label], [
        f"eq. inftranratecomplex is below 2 Re(A)/ln 2 = {data_rate:.4g} bit/s at "
        f"{len(below)} of {len(gammas)} values of gamma drawn; it is {rate[0]:.3g} bit/s at {gammas[0]:.3g} s and "
        f"{rate[-1]:.3g} bit/s at {gammas[-1]:.3g} s, and not monotone: it jumps where lambda or g changes",
        _crossing(m, data_rate),
        f"{sum(not r['ok'] for r in rows)} of {len(rows)} runs broke a guarantee",
    ], s.label)


# --- single recorded runs: Fig. simrespand (a)-(c) and triggering-cricle ----------------------

SIMRESPAND_ABC = ("plant.disturbance.bound=0.05", "scheme.packet=4", "channel.gamma=0.1", "duration=5.0")
# The paper lists the pendulum's eigenvalues as 0, -5.6041, -0.1428, 5.5651 and calls the unstable
# mode s~4; ncs sorts modes by decreasing real part, so that mode is its mode 1.
PENDULUM_MODE_NAMES = {1: "4"}


def _recorded(name: str, overrides: Sequence[str], path: Path) -> Any:
    """Run a shipped scenario with `overrides`, record it to `path`, and read it back for plotting."""
    from ncs.record.analysis import analyze
    from ncs.record.mcap import Recorder

    sc, text = scenario.load(name, list(overrides))
    design = design_for(sc)
    path.parent.mkdir(parents=True, exist_ok=True)
    with Recorder(path, design, text) as rec:
        simulate(design, [rec.observe], rec.violation)
    return analyze(path)


def _simrespand_abc(out: Path, signed: bool) -> list[Figure]:
    from ncs.record import plots

    a = _recorded("pendulum", SIMRESPAND_ABC, out / "runs" / "simrespand-abc.mcap")
    m = a.summary.modes[0]
    settings = "pendulum.toml with " + ", ".join(SIMRESPAND_ABC)
    over = sum(abs(z) > m.J for z in a.series.modes[0].z)
    common = [f"{m.packets} packets of {m.g} bits in {a.summary.duration:g} s, R_s {m.R_s:.4g} bit/s; "
              f"J = {m.J:.4g}, seed {a.summary.seed}"]
    return [
        Figure("simrespand-a", "Fig. simrespand(a): |z~4| and the threshold J",
               plots.error_figure(a, out / "simrespand-a", signed, FORMATS, PENDULUM_MODE_NAMES), PAPER["simrespand-a"], [
                   *common, f"max |z~4| {m.max_abs_z:.4g} against Lemma 1's bound {m.z_bound:.4g}; |z~4| above J "
                   f"at {over} ticks (the overshoot the delay allows); largest |z(t_c+)|/(rho0 J) "
                   f"{m.max_post_ratio:.3g}"], settings),
        Figure("simrespand-b", "Fig. simrespand(b): the unstable mode and its estimate",
               plots.mode_figure(a, out / "simrespand-b", FORMATS, PENDULUM_MODE_NAMES), PAPER["simrespand-b"], common, settings),
        Figure("simrespand-c", "Fig. simrespand(c): all states",
               plots.states_figure(a, out / "simrespand-c", FORMATS), PAPER["simrespand-c"],
               [", ".join(f"{x.name} max |.| {x.max_abs:.3g}" for x in a.summary.states)], settings),
    ]


def _triggering_circle(out: Path) -> Figure:
    a = _recorded("complex", (), out / "runs" / "triggering-cricle.mcap")
    cm = a.design.channel_modes[0]
    ms = a.series.modes[0]
    m = a.summary.modes[0]
    z = [sum(r * (x - xh) for r, x, xh in zip(cm.row, xs, xhs)) for xs, xhs in zip(a.series.x, a.series.xhat)]
    # the window: from the run's start (or the reception before) through the first event, and as
    # long again after its reception (or up to the next packet)
    k_sent = ms.sent[0][0]
    k_c = next(k for k, _ in ms.received if k >= k_sent)
    start = max([k + 1 for k, _ in ms.received if k < k_sent], default=0)
    stop = min([k for k, _, _ in ms.sent[1:2]] + [k_c + (k_c - start), len(z)])
    window = range(start, stop)
    z_s = z[k_sent] * (cm.J / abs(z[k_sent]))  # on the circle, at the phase the sensor saw
    code = coding.encode_phase(exact.atan2(z_s.imag, z_s.real), cm.phase_bits)
    p = fp.PhasePlane(
        f"Fig. triggering-cricle: $A$ = {_eig(cm.eigenvalue)}, $M$ = {a.summary.M:g} ({a.summary.disturbance}), "
        f"$\\gamma$ = {cm.gamma:g} s, $\\rho_0$ = {cm.rho0:g}, $J$ = {cm.J:g}, $\\lambda$ = {cm.phase_bits}, "
        f"seed {a.summary.seed}",
        [k * a.dt for k in window], [z[k] for k in window], k_c - window.start, cm.J, cm.rho0, cm.phase_bits, z_s,
        coding.decode_phase(code))
    files = fp.phase_figure(p, out / "triggering-cricle", FORMATS)
    return Figure("triggering-cricle", "Fig. triggering-cricle: a complex mode's error around one event", files,
                  PAPER["triggering-cricle"], [
                      f"{m.packets} packets of {m.g} bits ({cm.phase_bits} phase bits) in "
                      f"{a.summary.duration:g} s; max ||z|| {m.max_abs_z:.4g} against Lemma 1's bound "
                      f"{m.z_bound:.4g}; largest ||z(t_c+)||/(rho0 J) {m.max_post_ratio:.3g}",
                      f"drawn: ticks {window.start} to {window.stop - 1}, the event sent at tick {k_sent}, "
                      f"received at tick {k_c}"], "complex.toml as shipped")


def _eig(z: complex) -> str:
    return f"{z.real:g} {'+' if z.imag >= 0 else '-'} {abs(z.imag):g}i"


# --- all of them ---------------------------------------------------------------------------

def make_all(out: Path, s: Settings, progress: Callable[[int], Any], signed: bool = False) -> tuple[list[Figure], float]:
    """Every figure into `out`, and index.md; returns the figures and the wall time taken."""
    start = time.perf_counter()
    sweeps = _sweeps(s)
    comparison, pendulum, complex_rate = sweeps[:3]
    rows = _run_all(sweeps, s, progress)

    def of(sw: Sweep) -> list[dict[str, Any]]:
        return rows[sw.label]

    figures = [_real_rate(comparison, of(comparison), s, out,
                          r"Fig. comparision1: scalar plant $A$ = 5.5651, $M$ = 0.4 (uniform), $\rho_0$ = 0.1, $b$ = 1.0001")]
    figures += _simrespand_abc(out, signed)
    progress(1)
    figures.append(_real_rate(pendulum, of(pendulum), s, out,
                              r"Fig. simrespand(d): pendulum, $M$ = 0.2 (uniform), $g$ by eq. efkfek!!!45hgree, $\rho_0$ = 0.9"))
    figures.append(_triggering_circle(out))
    progress(1)
    figures.append(_complex_rate(complex_rate, of(complex_rate), s, out))
    figures.append(_loss(sweeps[3:], rows, s, out))
    seconds = time.perf_counter() - start
    write_index(out, figures, s, seconds)
    return figures, seconds


def _loss(sweeps: Sequence[Sweep], rows: dict[str, list[dict[str, Any]]], s: Settings, out: Path) -> Figure:
    """The loss figure (ncs.studies.loss_figure), from the loss sweeps of the pendulum and the scalar plant."""
    title, files, measured = loss_figure.draw({sw.label: rows[sw.label] for sw in sweeps}, s.seeds, s.duration,
                                              out / "loss", FORMATS)
    return Figure("loss", title, files, loss_figure.PAPER, measured,
                  f"{s.points} values of the loss probability x {s.seeds} seed(s) x {s.duration:g} s per plant")


def runs_total(s: Settings) -> int:
    """How many runs make_all does (for a progress bar)."""
    return sum(len(sw.tasks(s)) for sw in _sweeps(s)) + 2


def _cell(text: str) -> str:
    """Text for a Markdown table cell: a bar in |z| would end the cell."""
    return text.replace("|", "\\|")


def write_index(out: Path, figures: list[Figure], s: Settings, seconds: float) -> Path:
    """index.md: each figure beside what the paper states about it and what these runs measured."""
    lines = ["# The paper's figures, reproduced by ncs", "",
             f"`ncs figures` with {s.label}; {seconds:.0f} s of wall time with {s.jobs} worker(s). "
             "Each figure is here as PNG and PDF, and its numbers as CSV (curve, x, y, note).", ""]
    for f in figures:
        png = next(p for p in f.files if p.suffix == ".png")
        lines += [f"## {plain(f.title)}", "", f"![{f.label}]({png.name})", "",
                  "| | |", "|---|---|",
                  f"| the paper (Fig. `{f.label}`) | {_cell(f.paper)} |",
                  f"| these runs | {'<br>'.join(map(_cell, f.measured))} |",
                  f"| settings | {_cell(f.settings)} |",
                  f"| files | {', '.join(p.name for p in f.files)} |", ""]
    path = out / "index.md"
    path.write_text("\n".join(lines))
    return path
