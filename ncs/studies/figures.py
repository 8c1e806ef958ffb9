"""`ncs figures`: every figure of the paper a run can reproduce, from the shipped scenarios.

Fig. 3 (scalar plant: the bounds against gamma, with measured R_s), Fig. 6 (a)-(c) (one
pendulum run at the paper's M = 0.05, g = 4 bits, gamma = 0.1 s, T = 5 s) and (d) (R_s against
gamma at M = 0.2, g by eq. (22)), Fig. 4 (a complex mode's z around one event, and its phase
sectors) and Fig. 5 (eq. (42) against gamma); the paper's numbers come from ncs.paper.
Each is written as PNG, PDF and a CSV of the numbers drawn, and index.md shows each beside
what the paper states about it, whether the figure's own numbers show that (ncs.studies.claims)
and what the runs measured.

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
from ncs.paper import cite, ref
from ncs.plants.model import design_for
from ncs.record import figures_plot as fp
from ncs.runtime.local import simulate
from ncs.scheme import coding, recovery, state_bound
from ncs.studies import claims, loss_figure, loss_moment
from ncs.studies.claims import Claim
from ncs.studies.sweep import Axis, Task, tasks_for

FORMATS = ("png", "pdf", "csv")


@dataclass(frozen=True)
class Settings:
    """How much to run: `quick` is for a check (under a minute on 2 cores), the full set for the paper."""

    points: int  # gamma values run per sweep
    seeds: int  # runs per gamma value
    duration: float  # s of each sweep run
    theory_step: float  # s between the gamma values at which the bounds are drawn
    jobs: int = 2
    quick: bool = False  # the check's set: its measured statements rest on fewer seeds and shorter runs
    # the loss figure's: values of the loss probability, runs per value and their length (survival
    # is read at the horizon and a tenth of it)
    loss_points: int = 6
    loss_seeds: int = 2
    loss_duration: float = 20.0
    # the second-moment figure's (ncs.studies.loss_moment): runs per loss law and their length
    moment_seeds: int = 1
    moment_duration: float = 200.0

    @property
    def label(self) -> str:
        return (f"{'--quick: ' if self.quick else ''}{self.points} values of gamma x {self.seeds} seed(s) x "
                f"{self.duration:g} s per sweep, bounds every {self.theory_step:g} s of gamma")


QUICK = Settings(points=6, seeds=2, duration=20.0, theory_step=0.005, quick=True)
FULL = Settings(points=20, seeds=5, duration=100.0, theory_step=0.001, loss_points=13, loss_seeds=10,
                loss_duration=1000.0, moment_seeds=5, moment_duration=1000.0)


def plain(tex: str) -> str:
    """A figure title's text form, for index.md and the terminal: mathtext's $ and backslashes dropped."""
    for tex_name, text in ((r"\rho_0", "rho0"), (r"\gamma", "gamma"), (r"\lambda", "lambda"), ("$", "")):
        tex = tex.replace(tex_name, text)
    return tex


@dataclass(kw_only=True)
class Figure:
    name: str  # the files' stem: the paper's figure number and what it shows ("fig3-scalar-rates")
    paper_figure: str  # the paper's number for it: "Fig. 3", "Fig. 6(a)"
    title: str  # mathtext allowed; plain(title) is its text form
    files: list[Path]
    paper: str  # what the paper states about it
    claims: list[Claim] = field(default_factory=list)  # each statement checked against the figure's numbers
    measured: list[str] = field(default_factory=list)  # what these runs show, with numbers
    settings: str = ""


def _figure(label: str, panel: str = "") -> tuple[str, str]:
    """The paper's number for figure `label` ("Fig. 6(a)") and the files' stem prefix ("fig6a")."""
    number = ref(label)
    return f"{number}({panel})" if panel else number, number.replace("Fig. ", "fig") + panel


# What the paper says under each figure (caption and text), quoted for index.md.
PAPER = {
    "fig:comparision1": f"Sufficient ({ref('inftranrate')}) and necessary ({ref('necessT')}) transmission rates against "
                        "the delay bound gamma; A = 5.5651, rho0 = 0.1, b = 1.0001, M = 0.4, "
                        "J = M (e^(A gamma) - 1)/(A rho0) + 0.1; the data-rate theorem needs R_c >= A/ln 2 = 8.02874. "
                        "\"For sufficiently small delay values the timing information is substantial\" (sufficient "
                        "rate below A/ln 2); \"for larger values of delay, R_s exceeds the access rate prescribed by "
                        "the data-rate theorem\".",
    "simrespand-a": "(a) the triggering threshold and the absolute value of the state estimation error of the unstable "
                    "mode, |z~4(t)| (ncs's mode 1); gamma = 0.1 s, g = 4 bits, M = 0.05, T = 5 s, dt = 0.005 s. "
                    "\"The amount this error exceeds the triggering threshold depends on the random delay upper "
                    "bounded by gamma.\"",
    "simrespand-b": "(b) the unstable state s~4 and its estimate s^4 (ncs's mode 1; same settings as (a)).",
    "simrespand-c": "(c) all the states of the linearized plant (same settings as (a)); the plant is ISpS.",
    "simrespand-d": f"(d) the information transmission rate in simulation against gamma, compared to the data-rate "
                    f"theorem, with g by {ref('efkfek!!!45hgree')} and M = 0.2; the rate starts at gamma = 2 dt = "
                    "0.01 s. \"For small gamma, the plant is ISpS with an information transmission rate smaller than "
                    "the one prescribed by the data-rate theorem.\"",
    "fig:triggering-cricle": "(a) the state estimation error before and after an event: it spirals (Im A) until it "
                             "hits the threshold J, overshoots by the delay, and jumps back inside the circle; "
                             "A = 0.3 + 2i, B = 0.2, u = -8 x^, M = 0.2, gamma = 0.05 s, rho0 = 0.9, J = 0.0173. "
                             "(b) estimation of the phase angle after an event from lambda bits: "
                             f"|omega| <= pi/2^lambda ({ref('fjenieo111')}).",
    "fig:complex-rate-figures": f"Sufficient rate {ref('inftranratecomplex')} against gamma; A = 1 + i, B = 0.5, "
                                "M = 0.1, rho0 = 0.9, b = 1.0001; data-rate 2 Re(A)/ln 2 = 2.885. \"For small values "
                                "of the delay, the sufficient information transmission rate is smaller than the rate "
                                "required by the data-rate result; as gamma increases, it increases accordingly.\"",
}


def _data(name: str, overrides: Sequence[str]) -> dict[str, Any]:
    data, _ = scenario.read_file(name)
    return scenario.apply_overrides(data, list(overrides))


def _at(data: dict[str, Any], **keys: Any) -> scenario.Scenario:
    """The scenario with dotted keys set, e.g. _at(data, **{"channel.gamma": 0.05})."""
    data = copy.deepcopy(data)
    for key, value in keys.items():
        scenario.put(data, key, value)
    return scenario.from_dict(data, f"{data.get('name')} at {keys}")


def _grid(lo: float, hi: float, n: int) -> list[float]:
    return [lo] if n == 1 else [lo + (hi - lo) * i / (n - 1) for i in range(n)]


def _stepped(lo: float, hi: float, step: float) -> list[float]:
    """lo, lo + step, ..., hi (each value computed from its index, never accumulated)."""
    return _grid(lo, hi, round((hi - lo) / step) + 1)


# --- the runs of a gamma sweep ---------------------------------------------------------------

GAMMA = "channel.gamma"


def _run_all(sweeps: Sequence[Sweep], s: Settings, progress: Callable[[int], Any]) -> dict[str, list[dict[str, Any]]]:
    """Every run of the gamma sweeps, by figure name: a row each (R_s, ok, ...) from the engine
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
                raise RunError(f"ncs figures, {sw.name}: {len(failed)} run(s) failed; the first: {failed[0]}")
            out[sw.name] = result.rows
        return out
    finally:
        engine.close()


def _by_gamma(rows: list[dict[str, Any]]) -> tuple[list[float], list[list[float]]]:
    """The values of gamma swept, and R_s of every seed at each."""
    by_gamma: dict[float, list[float]] = {}
    for r in rows:
        by_gamma.setdefault(r[GAMMA], []).append(r["R_s"])
    xs = sorted(by_gamma)
    return xs, [by_gamma[x] for x in xs]


def _measured(rows: list[dict[str, Any]], seeds: int) -> fp.Measured:
    xs, runs = _by_gamma(rows)
    return fp.Measured(xs, [statistics.fmean(r) for r in runs], [min(r) for r in runs], [max(r) for r in runs], seeds)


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

    name: str  # the figure's
    paper_label: str  # the paper's label of the figure it reproduces
    data: dict[str, Any]
    lo: float
    hi: float
    axis: str = GAMMA
    loss: bool = False  # a sweep of the loss figure: its points and seeds are Settings.loss_*

    def tasks(self, s: Settings) -> list[Task]:
        points, seeds = (s.loss_points, s.loss_seeds) if self.loss else (s.points, s.seeds)
        return tasks_for(_at(self.data), "", [Axis(self.axis, tuple(_grid(self.lo, self.hi, points)))], seeds, None)

    def theory_gammas(self, s: Settings) -> list[float]:
        return _stepped(self.lo, self.hi, s.theory_step)


# the measured-rate statements are checked under the scenario's disturbance and under this one too:
# the corner of the box |w_j| <= M that pushes the channel mode hardest, all run long
WORST = "plant.disturbance.kind=worst"
WORST_LABEL = 'the worst constant w (plant.disturbance.kind = "worst")'


def _sweeps(s: Settings) -> list[Sweep]:
    """The sweeps make_all runs: Fig. 3, Fig. 6(d), Fig. 5, Fig. 6(d) under WORST, then the loss figure's."""
    duration = [f"duration={s.duration}"]
    pendulum = f"{_figure('simrespand', 'd')[1]}-pendulum-rates"
    return [
        Sweep(f"{_figure('fig:comparision1')[1]}-scalar-rates", "fig:comparision1", _data("scalar", duration), 0.01, 0.2),
        Sweep(pendulum, "simrespand-d", _data("pendulum", duration), 0.01, 0.2),
        Sweep(f"{_figure('fig:complex-rate-figures')[1]}-complex-rates", "fig:complex-rate-figures",
              _data("complex-rate", duration), 0.005, 0.2),
        Sweep(f"{pendulum}-worst", "simrespand-d", _data("pendulum", [*duration, WORST]), 0.01, 0.2),
        *(Sweep(f"loss-{label}-{policy}", "", _data(name, [f"duration={s.loss_duration}", override]),
                *loss_figure.LOSS_RANGE, axis=loss_figure.LOSS, loss=True)
          for label, name, _ in loss_figure.PLANTS for policy, override in loss_figure.POLICIES),
    ]


def _values(bounds: dict[str, list[dict[str, Any]]], label: str) -> tuple[list[float], list[bool]]:
    """The values of the bound of eq. `label` (the paper's label) at every gamma, and their validity."""
    return [b["value"] for b in bounds[cite(label)]], [b["valid"] for b in bounds[cite(label)]]


def _crossing(m: fp.Measured, line: float, label: str = "") -> str:
    """Where measured R_s lies against the data-rate line, seed by seed, in words with numbers."""
    sides = (("every seed below it", [x for x, hi in zip(m.x, m.high) if hi < line]),
             ("every seed at or above it", [x for x, lo in zip(m.x, m.low) if lo >= line]),
             ("seeds on both sides", [x for x, lo, hi in zip(m.x, m.low, m.high) if lo < line <= hi]))
    where = [f"{side} at gamma = {', '.join(f'{x:.3g}' for x in xs)} s" for side, xs in sides if xs]
    return (f"measured R_s{label} against the data-rate line {line:.4g} bit/s over {m.seeds} seed(s): "
            f"{' and '.join(where)} (mean {m.mean[0]:.3g} bit/s at {m.x[0]:.3g} s, {m.mean[-1]:.3g} bit/s at "
            f"{m.x[-1]:.3g} s)")


def _guarantees(rows: list[dict[str, Any]]) -> str:
    return f"{sum(not r['ok'] for r in rows)} of {len(rows)} runs broke a guarantee"


def _real_rate(sw: Sweep, rows: list[dict[str, Any]], s: Settings, out: Path, title: str,
               worst: list[dict[str, Any]] | None = None) -> Figure:
    """Fig. 3 or Fig. 6(d); `worst`: the same sweep's rows under WORST, for Fig. 6(d)'s measured statement."""
    gammas = sw.theory_gammas(s)
    b = _bounds(sw.data, gammas)
    m = _measured(rows, s.seeds)
    real_g, real_g_valid = _values(b, "inftranrate")
    necessary, necessary_valid = _values(b, "necessT")
    packet = _values(b, "Sufi!!221")[0]
    data_rate = b["A/ln2"][0]["value"]
    sc = _at(sw.data)
    notes = [f"{s.seeds} seed(s) x {s.duration:g} s per gamma; M = {sc.plant.disturbance.bound:g} "
             f"({sc.plant.disturbance.kind}), rho0 = {sc.scheme.rho0:g}, b = {sc.scheme.b:g}, dt = {sc.dt:g} s, "
             f"J by the paper's rule + {sc.scheme.J_margin:g}."]
    figure = fp.real_rate_figure(
        title, r"delay bound $\gamma$ (s)", gammas, bound_run=_values(b, "uppertrig1234 x g")[0], real_g=real_g,
        real_g_valid=real_g_valid, necessary=necessary, necessary_valid=necessary_valid,
        data_rate=[data_rate] * len(gammas), measured=m, notes=notes)
    files = fp.rate_figure(figure, out / sw.name, FORMATS)
    zero = [g for g, v in zip(gammas, packet) if v == 0]
    valid_nec = [g for g, v in zip(gammas, necessary_valid) if v]
    sufficient = f"the sufficient rate {ref('inftranrate')}"
    also: list[str] = []
    if sw.paper_label == "simrespand-d":  # the paper states it of the measured rate: under each disturbance
        runs = {f"uniform w (the scenario's, M = {sc.plant.disturbance.bound:g})": rows, WORST_LABEL: worst or []}
        stated = [claims.every_seed_below_at_small_gamma(f"under {label}, the measured information transmission rate",
                                                         *_by_gamma(r), data_rate) for label, r in runs.items()]
        stated.append(Claim("the plant is ISpS at every gamma", None, "the sweep's runs keep no per-mode error "
                            "series to judge it by; Fig. 6(c) judges it per mode on the same plant"))
        also = [f"under {WORST_LABEL}: {_crossing(_measured(worst or [], s.seeds), data_rate)}; "
                f"{_guarantees(worst or [])}"]
    else:
        stated = [claims.below_at_small_gamma(sufficient, gammas, real_g, data_rate, [v == 0 for v in packet]),
                  claims.above_at_large_gamma(sufficient, gammas, real_g, data_rate),
                  claims.below_where_valid(f"the necessary rate {ref('necessT')}", sufficient, gammas, necessary,
                                           necessary_valid, real_g)]
    return Figure(name=sw.name, paper_figure=_paper_figure(sw.paper_label), title=title, files=files,
                  paper=PAPER[sw.paper_label], claims=stated, measured=[
        _crossing(m, data_rate),
        f"{ref('inftranrate')} (real g) lies below A/ln 2 for gamma up to "
        f"{max([g for g, v in zip(gammas, real_g) if v < data_rate], default=math.nan):.3g} s"
        + (f"; its g of {ref('Sufi!!221')} clamps at 0 for gamma <= {max(zero):.3g} s (timing alone suffices there)"
           if zero else ""),
        f"{ref('necessT')}'s hypotheses (M <= AJ, beta <= gamma) hold only for gamma >= {min(valid_nec):.3g} s"
        if valid_nec else f"{ref('necessT')}'s hypotheses fail over the whole range",
        _guarantees(rows), *also,
    ], settings=s.label)


def _paper_figure(key: str) -> str:
    """'Fig. 3' for a figure's label, 'Fig. 6(d)' for a panel of Fig. 6 ('simrespand-d')."""
    label, _, panel = key.partition("-") if key.startswith("simrespand") else (key, "", "")
    return _figure(label, panel)[0]


# Fig. 5's caption gives lambda = log(pi/(2 arcsin(7/8) e^(Re(A) gamma))): below one bit at every gamma
# and falling with it, so no packet size, and eq. loweboundonrho012 (2 sin(pi/2^(lambda+1)) e^(Re(A) gamma)
# <= rho0) fails for it at rho0 = 0.9; ncs takes the smallest integer lambda that equation admits,
# which sets eq. inftranratecomplex and where it jumps
CAPTION_LAMBDA = (f"the caption's lambda = log(pi/(2 arcsin(7/8) e^(Re(A) gamma))), below one bit at every gamma "
                  f"(0.56 at gamma = 0 in log base 2) and falling with it, which {ref('loweboundonrho012')} "
                  f"does not admit at rho0 = 0.9; ncs takes the smallest integer lambda it admits")


def _complex_rate(sw: Sweep, rows: list[dict[str, Any]], s: Settings, out: Path) -> Figure:
    gammas = sw.theory_gammas(s)
    b = _bounds(sw.data, gammas)
    m = _measured(rows, s.seeds)
    rate, _ = _values(b, "inftranratecomplex")
    packet, packet_valid = _values(b, "SufiHDpacket")
    rate_valid = [bool(v) for v in packet_valid[1::2]]  # the integer g's validity
    data_rate = b["2ReA/ln2"][0]["value"]
    sc = _at(sw.data)
    everywhere = [True] * len(gammas)
    sufficient = f"the sufficient rate {ref('inftranratecomplex')}"
    figure = fp.RateFigure(
        f"{_paper_figure(sw.paper_label)}: complex mode $A$ = 1 + i, $M$ = {sc.plant.disturbance.bound:g} "
        f"({sc.plant.disturbance.kind}), $\\rho_0$ = {sc.scheme.rho0:g}, $b$ = {sc.scheme.b:g}", r"delay bound $\gamma$ (s)", [
            fp.bound_run_curve(gammas, _values(b, "uppertrig1234 x g")[0], ref("SufiHDpacket")),
            fp.RateCurve(rf"{ref('thm:suf-cond-complex')}: sufficient $R_s$, {ref('inftranratecomplex')}",
                         f"sufficient R_s ({ref('inftranratecomplex')})", gammas, rate, rate_valid, "C1", "--",
                         "no admissible packet size there"),
        ], fp.RateCurve(rf"data-rate theorem $2\,\mathrm{{Re}}(A)/\ln 2$ ({ref('thm:necc-access-rate-HD')})",
                        "data-rate theorem 2 Re(A)/ln 2", gammas, [data_rate] * len(gammas), everywhere, "k", "-."), m,
        [f"{s.seeds} seed(s) x {s.duration:g} s per gamma; lambda phase bits: the smallest {ref('loweboundonrho012')} "
         f"admits; J by the caption's rule. The bounds jump where lambda or the integer g (at which zeta is "
         f"taken) changes with gamma."])
    files = fp.rate_figure(figure, out / sw.name, FORMATS)
    # the paper says nothing of Fig. 5's measured rate: it is among what the runs measured, not a claim
    return Figure(name=sw.name, paper_figure=_paper_figure(sw.paper_label), title=figure.title, files=files,
                  paper=PAPER[sw.paper_label], claims=[
        claims.on_garbled_caption(claim, CAPTION_LAMBDA) for claim in (
            claims.below_at_small_gamma(sufficient, gammas, rate, data_rate, [v == 0 for v in packet[0::2]]),
            claims.increases_with_gamma(sufficient, gammas, rate))
    ], measured=[
        f"{ref('inftranratecomplex')} is {rate[0]:.3g} bit/s at {gammas[0]:.3g} s and {rate[-1]:.3g} bit/s at "
        f"{gammas[-1]:.3g} s; it jumps where lambda or g changes",
        _crossing(m, data_rate),
        _guarantees(rows),
    ], settings=s.label)


# --- single recorded runs: Fig. 6 (a)-(c) and Fig. 4 ------------------------------------------

SIMRESPAND_ABC = ("plant.disturbance.bound=0.05", "scheme.packet=4", "channel.gamma=0.1", "duration=5.0")
# The paper lists the pendulum's eigenvalues as 0, -5.6041, -0.1428, 5.5651 and calls the unstable
# mode s~4; ncs sorts modes by decreasing real part, so that mode is its mode 1.
PENDULUM_MODE_NAMES = {1: "4"}


def _recorded(name: str, overrides: Sequence[str], path: Path) -> Any:
    """Run a shipped scenario with `overrides`, record it to `path`, and read it back for plotting."""
    from ncs.record.analysis import analyze

    sc, text = scenario.load(name, list(overrides))
    simulate(design_for(sc), record=path, text=text)
    return analyze(path)


def _overshoots(a: Any, slot: int) -> tuple[list[float], list[float]]:
    """Per delivered packet of a mode: its delay t_c - t_s, and how far |z| went beyond J from the
    send tick up to the jump (one packet in flight at a time: the k-th reception is the k-th send's)."""
    ms, J = a.series.modes[slot], a.summary.modes[slot].J
    events = list(zip(ms.sent, ms.received, ms.delays))
    return ([delay for _, _, delay in events],
            [max(abs(ms.z[k]) for k in range(sent[0], received[0])) - J for sent, received, _ in events])


def mode_errors(a: Any) -> list[claims.ModeError]:
    """Every mode's estimation error z_i = (P^-1 (x - x^))_i over a recorded run, with the bound it
    has whatever the run's length: Lemma 1's for a channel mode, ncs.scheme.state_bound's for one
    estimated open loop (none for a marginal one)."""
    design = a.design
    on_channel = {cm.mode.index: m for cm, m in zip(design.channel_modes, a.summary.modes)}
    out = []
    for mode in design.modal.modes:
        z = [sum(r * (x - xh) for r, x, xh in zip(mode.row, xs, xhs)) for xs, xhs in zip(a.series.x, a.series.xhat)]
        name = f"mode {mode.index + 1} (eigenvalue {_eig(mode.eigenvalue)}"
        if mode.index in on_channel:
            m = on_channel[mode.index]
            bound, name, largest = m.z_bound, f"{name}, on the channel)", m.max_abs_z
        else:
            z0, z1 = state_bound.open_loop_error(design, mode)
            bound, name, largest = z0 if z1 == 0 else math.inf, f"{name}, estimated open loop)", max(map(abs, z))
        out.append(claims.ModeError(name, bound, largest, claims.drift_exponent(z)))
    return out


def _drift(a: Any) -> str:
    """How far each state went and how it grew over a run, in words."""
    return ", ".join(f"{name} max |.| {max(abs(x[j]) for x in a.series.x):.3g} (grew like t^"
                     f"{claims.drift_exponent([x[j] for x in a.series.x]):.2f})"
                     for j, name in enumerate(a.design.scenario.plant.names))


def _simrespand_abc(out: Path, signed: bool) -> list[Figure]:
    from ncs.record import plots

    a = _recorded("pendulum", SIMRESPAND_ABC, out / "runs" / "fig6-abc.mcap")
    m = a.summary.modes[0]
    settings = "pendulum.toml with " + ", ".join(SIMRESPAND_ABC)
    over = sum(abs(z) > m.J for z in a.series.modes[0].z)
    common = [f"{m.packets} packets of {m.g} bits in {a.summary.duration:g} s, R_s {m.R_s:.4g} bit/s; "
              f"J = {m.J:.4g}, seed {a.summary.seed}"]
    cm = a.design.channel_modes[0]
    gap = max(abs(sum(r * (x - xh) for r, x, xh in zip(cm.row, xs, xhs)))
              for xs, xhs in zip(a.series.x, a.series.xhat))
    delays, overshoots = _overshoots(a, 0)
    # the same run under the worst constant disturbance: ISpS is a statement about every bounded w
    worst = _recorded("pendulum", (*SIMRESPAND_ABC, WORST), out / "runs" / "fig6c-worst.mcap")
    uniform = f"uniform w (M = {a.summary.M:g}, seed {a.summary.seed})"
    stem = _figure("simrespand", "")[1]
    return [
        Figure(name=f"{stem}a-pendulum-error", paper_figure=_paper_figure("simrespand-a"),
               title=f"{_paper_figure('simrespand-a')}: |z~| of the unstable mode (mode 1) and the threshold J",
               files=plots.error_figure(a, out / f"{stem}a-pendulum-error", signed, FORMATS, PENDULUM_MODE_NAMES),
               paper=PAPER["simrespand-a"], claims=[
                   claims.grows_with_delay("the amount |z~| exceeds J", delays, overshoots),
                   claims.at_most(f"|z~| stays within {ref('lem:uperboundz')}'s bound", m.max_abs_z, m.z_bound,
                                  "max |z~|", "the bound"),
                   claims.at_most(f"|z~(t_c+)| <= rho0 J after every reception ({ref('eq:jump-upp-suffpart')})",
                                  m.max_post_ratio, 1.0, "largest |z~(t_c+)|/(rho0 J)")],
               measured=[*common, f"|z~| above J at {over} ticks (the overshoot the delay allows)"], settings=settings),
        Figure(name=f"{stem}b-pendulum-mode", paper_figure=_paper_figure("simrespand-b"),
               title=f"{_paper_figure('simrespand-b')}: the unstable mode (mode 1) and its estimate",
               files=plots.mode_figure(a, out / f"{stem}b-pendulum-mode", FORMATS, PENDULUM_MODE_NAMES),
               paper=PAPER["simrespand-b"], claims=[
                   claims.at_most(f"the estimate s^ stays within {ref('lem:uperboundz')}'s bound of s~", gap,
                                  m.z_bound, "max |s~ - s^|", "the bound")],
               measured=common, settings=settings),
        Figure(name=f"{stem}c-pendulum-states", paper_figure=_paper_figure("simrespand-c"),
               title=f"{_paper_figure('simrespand-c')}: all states",
               files=plots.states_figure(a, out / f"{stem}c-pendulum-states", FORMATS), paper=PAPER["simrespand-c"],
               claims=[claims.isps_per_mode([(uniform, mode_errors(a)), (WORST_LABEL, mode_errors(worst))])],
               measured=[f"under {uniform}: {_drift(a)}", f"under {WORST_LABEL} (not drawn): {_drift(worst)}"],
               settings=f"{settings}; and the same run under {WORST}"),
    ]


def _triggering_circle(out: Path) -> Figure:
    number, stem = _figure("fig:triggering-cricle")
    a = _recorded("complex", (), out / "runs" / f"{stem}-complex-error.mcap")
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
    decoded = coding.decode_phase(coding.encode_phase(exact.atan2(z_s.imag, z_s.real), cm.phase_bits))
    p = fp.PhasePlane(
        f"{number}: $A$ = {_eig(cm.eigenvalue)}, $M$ = {a.summary.M:g} ({a.summary.disturbance}), "
        f"$\\gamma$ = {cm.gamma:g} s, $\\rho_0$ = {cm.rho0:g}, $J$ = {cm.J:g}, $\\lambda$ = {cm.phase_bits}, "
        f"seed {a.summary.seed}",
        [k * a.dt for k in window], [z[k] for k in window], k_c - window.start, cm.J, cm.rho0, cm.phase_bits, z_s,
        decoded)
    files = fp.phase_figure(p, out / f"{stem}-complex-error", FORMATS)
    peak = max(abs(z[k]) for k in range(k_sent, k_c))
    omega = abs(math.remainder(math.atan2(z_s.imag, z_s.real) - decoded, 2 * math.pi))  # a label only
    return Figure(name=f"{stem}-complex-error", paper_figure=number,
                  title=f"{number}: a complex mode's error around one event", files=files,
                  paper=PAPER["fig:triggering-cricle"], claims=[
                      claims.exceeds("the error overshoots the circle J while the packet is in flight", peak, cm.J,
                                     "largest ||z|| in flight at the event drawn", "J"),
                      claims.at_most("it jumps back inside the circle: ||z(t_c+)|| <= rho0 J < J at every reception",
                                     m.max_post_ratio, 1.0, "largest ||z(t_c+)||/(rho0 J)"),
                      claims.by_construction(
                          claims.at_most("the phase error |omega| <= pi/2^lambda", omega, math.pi / 2 ** cm.phase_bits,
                                         "|omega| of the event drawn", "pi/2^lambda"),
                          "the decoder takes the centre of the 2 pi/2^lambda sector the encoder names")],
                  measured=[
                      f"{m.packets} packets of {m.g} bits ({cm.phase_bits} phase bits) in "
                      f"{a.summary.duration:g} s; max ||z|| {m.max_abs_z:.4g} against {ref('lem:uperboundz')}'s bound "
                      f"{m.z_bound:.4g}",
                      f"drawn: ticks {window.start} to {window.stop - 1}, the event sent at tick {k_sent}, "
                      f"received at tick {k_c}"], settings="complex.toml as shipped")


def _eig(z: complex) -> str:
    if z.imag == 0:
        return f"{z.real:.4g}"
    return f"{z.real:g} {'+' if z.imag >= 0 else '-'} {abs(z.imag):g}i"


# --- all of them ---------------------------------------------------------------------------

FigureDone = Callable[[Figure], Any]
FigureMaker = Callable[[Path, Settings, Callable[[int], Any]], list[Figure]]


def make_all(out: Path, s: Settings, progress: Callable[[int], Any], signed: bool = False,
             done: FigureDone = lambda f: None, extra: Sequence[FigureMaker] = ()) -> tuple[list[Figure], float]:
    """Every figure into `out` (the paper's, then those `extra` makes), and index.md; `done` hears
    each figure as it is written. Returns the figures and the wall time taken."""
    start = time.perf_counter()
    sweeps = _sweeps(s)
    comparison, pendulum, complex_rate, pendulum_worst = sweeps[:4]
    rows = _run_all(sweeps, s, progress)
    figures: list[Figure] = []

    def add(*made: Figure) -> None:
        for f in made:
            figures.append(f)
            done(f)

    add(_real_rate(comparison, rows[comparison.name], s, out,
                   rf"{_paper_figure(comparison.paper_label)}: scalar plant $A$ = 5.5651, $M$ = 0.4 (uniform), "
                   r"$\rho_0$ = 0.1, $b$ = 1.0001"))
    add(*_simrespand_abc(out, signed))
    progress(2)
    add(_real_rate(pendulum, rows[pendulum.name], s, out,
                   rf"{_paper_figure(pendulum.paper_label)}: pendulum, $M$ = 0.2 (uniform), $g$ by "
                   rf"{ref('efkfek!!!45hgree')}, $\rho_0$ = 0.9", rows[pendulum_worst.name]))
    add(_triggering_circle(out))
    progress(1)
    add(_complex_rate(complex_rate, rows[complex_rate.name], s, out))
    add(_loss(sweeps[4:], rows, s, out))
    add(_loss_moment(s, out))
    progress(len(loss_moment.LAWS) * s.moment_seeds)
    for make in extra:
        add(*make(out, s, progress))
    seconds = time.perf_counter() - start
    write_index(out, figures, s, seconds)
    return figures, seconds


def _loss(sweeps: Sequence[Sweep], rows: dict[str, list[dict[str, Any]]], s: Settings, out: Path) -> Figure:
    """The loss figure (ncs.studies.loss_figure), from the loss sweeps of the pendulum and the scalar plant,
    with and without recovery."""
    keys = [(label, policy) for label, _, _ in loss_figure.PLANTS for policy, _ in loss_figure.POLICIES]
    by_curve = {key: rows[sw.name] for key, sw in zip(keys, sweeps)}
    limits = {label: _loss_limit(name) for label, name, _ in loss_figure.PLANTS}
    title, files, measured = loss_figure.draw(by_curve, limits, s.loss_duration, out / "loss", FORMATS)
    return Figure(name="loss", paper_figure="ncs's own figure", title=title, files=files, paper=loss_figure.PAPER,
                  measured=measured,
                  settings=f"{s.loss_points} values of the loss probability x {s.loss_seeds} seed(s) x "
                           f"{s.loss_duration:g} s per plant and policy")


def _loss_moment(s: Settings, out: Path) -> Figure:
    """The second-moment figure (ncs.studies.loss_moment): the running average of |z|^2 under each loss law,
    with recovery, against the mean-square condition."""
    seeds = range(1, s.moment_seeds + 1)
    moments = [loss_moment.measure(loss_moment.scenario(law, s.moment_duration), seeds) for law in loss_moment.LAWS]
    title, files, measured = loss_moment.draw(moments, out / "loss-moment", FORMATS)
    return Figure(name="loss-moment", paper_figure="ncs's own figure", title=title, files=files,
                  paper=loss_figure.PAPER, measured=measured,
                  settings=f"{len(loss_moment.LAWS)} loss laws x {s.moment_seeds} seed(s) x {s.moment_duration:g} s "
                           f"on the {loss_moment.PLANT} plant")


def _loss_limit(name: str) -> float:
    """The plant's mean-square loss limit with recovery, e^{-2 A (D + 1) dt} (ncs.scheme.recovery)."""
    sc = scenario.from_dict(_data(name, []), name)
    return recovery.loss_limit(design_for(sc).channel_modes[0].A, sc.max_delay_ticks, sc.dt)


def runs_total(s: Settings) -> int:
    """How many runs make_all does (for a progress bar)."""
    return sum(len(sw.tasks(s)) for sw in _sweeps(s)) + 3 + len(loss_moment.LAWS) * s.moment_seeds


def _cell(text: str) -> str:
    """Text for a Markdown table cell: a bar in |z| would end the cell."""
    return text.replace("|", "\\|")


def write_index(out: Path, figures: list[Figure], s: Settings, seconds: float) -> Path:
    """index.md: each figure beside what the paper states about it, whether the figure's numbers
    show each statement, and what these runs measured."""
    failing = [f"{f.paper_figure} ({c.statement})" for f in figures for c in f.claims if c.holds is False]
    lines = ["# The paper's figures, reproduced by ncs", "",
             f"`ncs figures` with {s.label}; {seconds:.0f} s of wall time with {s.jobs} worker(s). "
             "Each figure is here as PNG and PDF, and its numbers as CSV (curve, x, y, note). Each statement "
             "of the paper about a figure is checked against that figure's own numbers.", "",
             f"**Where these numbers do not show what the paper states** ({len(failing)}): " + "; ".join(failing)
             if failing else "Every statement of the paper checked here holds in these numbers.", ""]
    for f in figures:
        png = next(p for p in f.files if p.suffix == ".png")
        lines += [f"## {plain(f.title)}", "", f"![{f.paper_figure}]({png.name})", "",
                  "| | |", "|---|---|",
                  f"| the paper ({f.paper_figure}) | {_cell(f.paper)} |",
                  f"| checked against this figure's numbers | {'<br>'.join(_cell(c.line()) for c in f.claims)} |",
                  f"| these runs | {'<br>'.join(map(_cell, f.measured))} |",
                  f"| settings | {_cell(f.settings)} |",
                  f"| files | {', '.join(p.name for p in f.files)} |", ""]
    path = out / "index.md"
    path.write_text("\n".join(lines))
    return path
