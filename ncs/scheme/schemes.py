"""What a scheme is, and the schemes ncs ships: `scheme.kind` picks one.

A scheme designs each channel mode (ncs.scheme.design decides which modes use the channel and
what disturbance each sees). The mode it returns, a `ChannelMode` (ncs.scheme.mode_kinds), is
everything the roles, the monitor, the recorder, the analysis, the sweeps and the figures ask of
a scheme, and none of them asks which scheme it is:

* trigger: `due(tick, z, waiting)` (and `event_triggered`: whether t_s is located inside a tick);
  `waiting` is the sensor's acknowledgement policy's (ncs.scheme.acks): a packet in flight, not
  yet acknowledged nor given up, so every scheme gets the same answer to a packet lost or late;
* encoder: `encode(z_s, t_s, tick)`, a string of '0'/'1', whose length is the packet size `g`;
* decoder: `zbar(bits, tick, dt)`, the controller's estimate of z(t_c) at the reception;
* packet-size rule: the scheme's `design`, which sets `g`;
* guarantees: `held_as` names the kind whose rows of the one guarantee table
  (ncs.verdict.guarantees) the mode is held to, `limits()` the numbers they are held against;
* theory: `bounds()`, every bound the scheme can state with its validity, and `rate_labels`,
  which of them a sweep sets beside R_s.

Built in: "timing" (the paper's: the default), "no-timing" (the paper's trigger, t_s sent in the
bits as the tolerance cells since the previous packet, ncs.scheme.cells), "no-timing-stamp" (the
same, t_s as a stamp on the run's clock [0, H), ncs.scheme.stamp) and "periodic" (the
time-triggered baseline). Any other
kind is "module:Class", a `Scheme` subclass importable from the module (on PYTHONPATH, which
every role of `ncs up` inherits), imported only when the module is an installed plug-in (entry-point
group `ncs.schemes`) or allowed (`--allow-plugin MODULE`; ncs.plugins); examples/own_scheme.py is a
worked one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, ClassVar

from ncs import plugins
from ncs.errors import ScenarioError
from ncs.numeric.ticks import in_ticks
from ncs.paper import cite
from ncs.scenario import SCHEME_KINDS, Scenario
from ncs.scheme import cells, periodic, stamp, theory
from ncs.scheme.mode_kinds import ChannelMode, ComplexMode, NoTimingMode, PeriodicMode, RealMode, StampMode
from ncs.scheme.modes import Mode
from ncs.scheme.recovery import CellRecovery, ComplexRecovery, PeriodicRecovery, Recovery


@dataclass(frozen=True, kw_only=True)
class ModeContext:
    """What a scheme designs one channel mode from."""

    slot: int  # position among the channel modes (the packet's mode id)
    mode: Mode
    scenario: Scenario
    M: float  # the disturbance bound to design with (scheme.disturbance_bound)
    M_true: float  # the largest |(P^-1 w)_i| the mode can see
    z0: complex  # z(0) = row . (x0 - x^0)
    row: tuple[complex, ...]  # row of P^-1 (floats for a real mode)
    vector: tuple[complex, ...]  # column of P (floats for a real mode)

    @property
    def A(self) -> float:
        """The paper's A: Re(lambda)."""
        return self.mode.eigenvalue.real

    def common(self) -> dict[str, Any]:
        """The fields of a `ChannelMode` every scheme fills the same way."""
        s = self.scenario.scheme
        return {"slot": self.slot, "mode": self.mode, "A": self.A, "omega": self.mode.eigenvalue.imag,
                "vector": self.vector, "row": self.row, "M": self.M, "M_true": self.M_true, "rho0": s.rho0,
                "b": s.b, "gamma": self.scenario.channel.gamma}


class Scheme(plugins.PlugIn):
    """A scheme: how each channel mode is designed, and so its trigger, coding, guarantees and theory.

    Subclass it and write `design`; `scheme.kind = "module:Class"` selects it. Its own parameters:
    a `Params` model (ncs.Params), validated from `[scheme.params]` into `self.params`."""

    name: ClassVar[str] = ""
    params: plugins.Params = plugins.Params()  # its validated [scheme.params] (none for a built-in scheme)

    def design(self, ctx: ModeContext) -> tuple[ChannelMode, list[str]]:
        """The channel mode for `ctx`, and the warnings its design gives; a ScenarioError naming the
        key when the scenario admits no design."""
        raise NotImplementedError

    def growth_window(self, sc: Scenario) -> tuple[str, float]:
        """(the key, its seconds) over which z grows unseen in the scenario `sc`: e^(A window) must
        stay a usable double."""
        return "channel.gamma", sc.channel.gamma


def threshold(ctx: ModeContext) -> tuple[float, float]:
    """(J, the paper's lower bound on J) of Theorem thm:suf-cond-ET: scheme.J, or "auto"."""
    s, gamma, A = ctx.scenario.scheme, ctx.scenario.channel.gamma, ctx.A
    floor = theory.j_lower_bound(A, ctx.M, s.rho0, gamma)
    if s.J == "auto":
        # complex modes: J = 8 M (e^(Re(A) gamma) - 1)/Re(A) + margin, the rule of Fig.
        # complex-rate-figures (chi = 1/8 of eq. GG22), leaving room in rho0 for the phase error
        return (8 * ctx.M * theory.growth(A, gamma) if not ctx.mode.is_real else floor) + s.J_margin, floor
    J = float(s.J)
    if not J > floor:
        raise ScenarioError(
            f"scheme.J = {J:g}: must exceed M (e^(A gamma) - 1)/(A rho0) = {floor:.6g} for mode "
            f"{ctx.mode.index + 1} (lambda = {A:.5g}, M = {ctx.M:.4g}, gamma = {gamma:g}); "
            f"{cite('thm:suf-cond-ET')}")
    return J, floor


def _paper_bound_warning(ctx: ModeContext) -> list[str]:
    s = ctx.scenario.scheme
    if s.disturbance_bound != "paper" or not ctx.M_true > ctx.M:
        return []
    i = ctx.mode.index + 1
    return [f"scheme.disturbance_bound = \"paper\": mode {i} is designed for M = {ctx.M:g}, but its "
            f"disturbance (P^-1 w)_{i} can reach {ctx.M_true:.4g}; the bounds of "
            f"{cite('lem:uperboundz')} and {cite('le:mine')} are no longer guaranteed"]


def recovery(ctx: ModeContext, J: float, g: int, phase_bits: int = 0) -> Recovery | None:
    """The recovery code of the mode (ncs.scheme.recovery; a complex one's sends at least its
    `phase_bits` of phase), unless scheme.recovery = false."""
    sc = ctx.scenario
    if not sc.scheme.recovery:
        return None
    args = (J, ctx.M, sc.scheme.rho0, sc.channel.gamma, sc.max_delay_ticks, sc.dt, g)
    if ctx.mode.is_real:
        return Recovery.of(ctx.A, *args)
    return ComplexRecovery.of_complex(ctx.mode.eigenvalue, *args, phase_bits)


def _packet(ctx: ModeContext, g_rule: int, least: int, rule: str) -> tuple[int, list[str]]:
    """scheme.packet = "paper" sends the scheme's rule, a number that many bits (warned when fewer);
    `least` is the fewest a packet can have: the sign bit of a real mode, the lambda phase bits of a complex one."""
    s = ctx.scenario.scheme
    g = g_rule if s.packet == "paper" else int(s.packet)
    if g < least:
        raise ScenarioError(f"scheme.packet = {g}: mode {ctx.mode.index + 1} needs at least its {least} "
                            f"{'sign bit' if ctx.mode.is_real else 'phase bits'}")
    if g < g_rule:
        return g, [f"scheme.packet = {g}: fewer bits than {rule} asks for mode {ctx.mode.index + 1} "
                   f"({g_rule}); |z(t_c+)| <= rho0 J is no longer guaranteed"]
    return g, []


class TimingScheme(Scheme):
    """The paper's scheme (Sections III-V): the packet's timing code and t_c together tell t_s."""

    name = "timing"

    def design(self, ctx: ModeContext) -> tuple[ChannelMode, list[str]]:
        J, floor = threshold(ctx)
        lam, g_paper = _timing_design(ctx, J)
        g, warned = _packet(ctx, g_paper, max(lam, 1), "the paper's packet size")
        kind = RealMode if ctx.mode.is_real else ComplexMode
        return (kind(**ctx.common(), phase_bits=lam, J=J, J_floor=floor, g=g, g_paper=g_paper, recovery=recovery(ctx, J, g, lam)),
                _paper_bound_warning(ctx) + warned)


def _timing_design(ctx: ModeContext, J: float) -> tuple[int, int]:
    """(lambda, g) for the mode: 0 phase bits and eq. efkfek!!!45hgree for a real mode; for a
    complex one the smallest admissible lambda (or scheme.phase_bits) and the smallest whole g
    meeting eq. SufiHDpacket with zeta taken at that g."""
    s, gamma, mode, M, A = ctx.scenario.scheme, ctx.scenario.channel.gamma, ctx.mode, ctx.M, ctx.A
    if mode.is_real:
        bound = theory.packet_size_integer(A, J, M, s.rho0, s.b, gamma)
        if not math.isfinite(bound.value):
            raise ScenarioError(f"scheme: no finite packet size meets {cite('efkfek!!!45hgree')} for mode {mode.index + 1}")
        return 0, int(bound.value)
    lam = theory.smallest_phase_bits(A, J, M, s.rho0, gamma) if s.phase_bits == "auto" else int(s.phase_bits)
    if lam is None:
        raise ScenarioError(
            f"scheme.rho0 = {s.rho0:g}: no number of phase bits satisfies {cite('loweboundonrho012')} for mode "
            f"{mode.index + 1} (lambda = {mode.eigenvalue:.5g}, J = {J:.4g}, M = {M:.4g}); raise rho0 or J")
    bound = theory.packet_size_complex_integer(A, mode.eigenvalue.imag, J, M, s.rho0, s.b, gamma, lam)
    if not math.isfinite(bound.value):
        failing = "; ".join(c.text for c in bound.conditions if not c.holds)
        raise ScenarioError(
            f"scheme.phase_bits = {lam}: no packet size meets {cite('SufiHDpacket')} for mode {mode.index + 1} "
            f"({failing}); raise rho0 or J, or leave phase_bits = \"auto\"")
    return lam, int(bound.value)


def _real_only(ctx: ModeContext, kind: str, doc: str) -> None:
    if not ctx.mode.is_real:
        raise ScenarioError(f'scheme.kind = "{kind}": mode {ctx.mode.index + 1} is complex; the scheme '
                            f"is derived for real modes ({doc})")


class NoTimingScheme(Scheme):
    """The paper's trigger and channel, the decoder blind to t_c and to any horizon: each packet
    counts the tolerance cells since the previous one (ncs.scheme.cells, docs/no-timing.md)."""

    name = "no-timing"

    def design(self, ctx: ModeContext) -> tuple[ChannelMode, list[str]]:
        _real_only(ctx, self.name, "docs/no-timing.md")
        J, floor = threshold(ctx)
        grid = cells.cells_for(ctx.A, J, ctx.M, ctx.scenario.scheme.rho0, ctx.scenario.channel.gamma)
        if grid is None:
            raise ScenarioError(f"scheme: no tolerance cell meets eq. nt-tol for mode {ctx.mode.index + 1}")
        if ctx.scenario.scheme.packet != "paper":
            raise ScenarioError('scheme.packet: the no-timing scheme\'s packets have no one size; leave it "paper"')
        rec = recovery(ctx, J, grid.shortest())
        if rec is not None:  # its flag in the code: the escape, then 1 (ncs.scheme.recovery.CellRecovery)
            rec = CellRecovery.of_cells(rec, "" if math.isinf(grid.width) else grid.escape + "1")
            grid = replace(grid, behind="0")
        return (NoTimingMode(**ctx.common(), phase_bits=0, J=J, J_floor=floor, g=grid.shortest(),
                             g_paper=grid.shortest(), grid=grid, recovery=rec), _paper_bound_warning(ctx))


class StampScheme(Scheme):
    """The paper's trigger and channel, the decoder blind to t_c: t_s goes as a stamp on the run's
    clock [0, H) (eq. nt-g), so its packet grows with the run's length H."""

    name = "no-timing-stamp"

    def design(self, ctx: ModeContext) -> tuple[ChannelMode, list[str]]:
        _real_only(ctx, self.name, "docs/no-timing.md, section 6")
        J, floor = threshold(ctx)
        sc = ctx.scenario
        horizon = sc.ticks * sc.dt
        bound = stamp.packet_size(ctx.A, J, ctx.M, sc.scheme.rho0, sc.channel.gamma, horizon)
        if not math.isfinite(bound.value):
            raise ScenarioError(f"scheme: no finite packet size meets eq. nt-g for mode {ctx.mode.index + 1}")
        g, warned = _packet(ctx, int(bound.value), 1, "eq. nt-g")
        return (StampMode(**ctx.common(), phase_bits=0, J=J, J_floor=floor, g=g, g_paper=int(bound.value),
                          horizon=horizon, recovery=recovery(ctx, J, g)), _paper_bound_warning(ctx) + warned)


class PeriodicScheme(Scheme):
    """The time-triggered baseline: R bits every T, ranges from z(0) and the disturbance."""

    name = "periodic"

    def growth_window(self, sc: Scenario) -> tuple[str, float]:
        return "scheme.period", float(sc.scheme.period)  # type: ignore[arg-type]

    def design(self, ctx: ModeContext) -> tuple[ChannelMode, list[str]]:
        sc, mode = ctx.scenario, ctx.mode
        s = sc.scheme
        if not mode.is_real:
            raise ScenarioError(f'scheme.kind = "periodic": mode {mode.index + 1} is complex; the baseline quantizes real modes')
        A, T, R, M = ctx.A, float(s.period), int(s.bits), ctx.M  # type: ignore[arg-type]
        L_star = periodic.stationary_range(A, M, T, R)
        if not math.isfinite(L_star):
            raise ScenarioError(
                f"scheme.bits = {R}: e^(A T) = {math.exp(A * T):.4g} >= 2^R for mode {mode.index + 1}; the ranges grow "
                f"without bound (the data-rate theorem needs R/T > A/ln 2 = {A / math.log(2):.4g} bit/s)")
        quantizer = periodic.Quantizer(A, M, T, R, max(L_star, abs(ctx.z0.real)))
        period = in_ticks(T, sc.dt)
        rec = PeriodicRecovery(quantizer, period, sc.dt, R) if s.recovery else None
        return PeriodicMode(**ctx.common(), phase_bits=0, J=math.inf, J_floor=0.0, g=R, g_paper=R,
                            period=period, shortest_period=sc.shortest_period_ticks * sc.dt,
                            quantizer=quantizer, recovery=rec), []


SCHEMES = plugins.Registry("scheme.kind", Scheme, plugins.SCHEMES, SCHEME_KINDS,
                           {k.name: k for k in (TimingScheme, NoTimingScheme, StampScheme, PeriodicScheme)})
BUILT_IN = SCHEMES.built_in


def load(sc: Scenario) -> Scheme:
    """The scheme `scheme.kind` names: a built-in one, or a user's "module:Class", imported only when
    installed as a plug-in or allowed (ncs.plugins), its [scheme.params] validated by its Params."""
    cls, params = SCHEMES.resolve(sc.scheme.kind, sc.scheme.params)
    scheme = cls()
    scheme.params = params
    return scheme


def name_of(sc: Scenario) -> str:
    """The name results give the scheme of `sc`: its `Scheme.name`, or its class's name for a user's
    scheme that gives none (never the "module:Class" that selected it)."""
    scheme = load(sc)
    return scheme.name or type(scheme).__name__


def load_elsewhere(sc: Scenario, command: str) -> Scheme:
    """The scheme as `load` gives it, for `command`, whose processes import it by its "module:Class"
    themselves (the roles of `ncs up`, a sweep's workers): one defined in `__main__`, in this key or
    any other, is refused, with what to do, before any of them starts (ncs.plugins.refuse_main)."""
    plugins.refuse_main_in(sc.model_dump(), command)
    return load(sc)
