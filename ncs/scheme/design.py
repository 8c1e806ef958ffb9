"""From a validated scenario to the numbers every role runs on: modes, J, g, the discrete model.

Which modes use the channel: the strictly unstable ones (Re lambda > 0), as in the paper, plus the
marginal ones (Re lambda = 0) when `scheme.modes = "unstable+marginal"`. The others are
estimated open loop. Each channel mode is designed as the scalar plant of Sections III-IV with
its own eigenvalue and its own disturbance bound.

The mode's disturbance is (P^-1 w)_i; with |w_j| <= M for every element j its largest modulus
is reached at a vertex of that box: M ||row_i(P^-1)||_1 for a real row. That is the bound used
by default; `scheme.disturbance_bound = "paper"` designs with M as printed, which is smaller,
and warns that the paper's guarantees then no longer hold.

A complex-conjugate pair is one complex mode (Section V): its trigger is ||z|| = J, its packet
spends lambda bits on the phase of z(t_s), and a jump zbar moves x^ by 2 Re(v zbar), v being the
eigenvector of the member with Im(lambda) > 0.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

from ncs.errors import ScenarioError
from ncs.numeric.ticks import in_ticks
from ncs.scenario import Scenario
from ncs.scheme import network, periodic, theory
from ncs.scheme.mode_kinds import ChannelMode, ComplexMode, PeriodicMode, RealMode
from ncs.scheme.modes import Discrete, ModalForm, Mode, check_closed_loop, decompose, discretize

Matrix = tuple[tuple[float, ...], ...]


@dataclass(frozen=True)
class Design:
    scenario: Scenario
    modal: ModalForm
    channel_modes: tuple[ChannelMode, ...]
    model: Discrete
    K: Matrix
    header_bits: int  # bits naming the mode, when several modes share the channel
    warnings: tuple[str, ...]
    A: Matrix  # the continuous model x' = A x + B u + w the design is made for
    B: Matrix
    delay_trace: tuple[int, ...] = ()  # channel.delay = "trace": its delays in ticks (ncs.scheme.network)

    @property
    def dt(self) -> float:
        return self.scenario.dt


def single_event_mode(d: Design, command: str) -> ChannelMode:
    """The one real, event-triggered channel mode that `command` works on."""
    modes = d.channel_modes
    if len(modes) != 1 or not isinstance(modes[0], RealMode):
        raise ScenarioError(f"plant.A: {command} takes an event-triggered plant with one real unstable mode")
    return modes[0]


def worst_vertex(row: tuple[complex, ...]) -> tuple[float, ...]:
    """The corner w of the box |w_j| <= 1 that maximizes |row . w| (sign(row) for a real row)."""
    if all(c.imag == 0 for c in row) or len(row) > 12:
        return tuple(1.0 if c.real >= 0 else -1.0 for c in row)
    corners = itertools.product((1.0, -1.0), repeat=len(row))
    return max(corners, key=lambda w: abs(sum(c * x for c, x in zip(row, w))))


def disturbance_bound(row: tuple[complex, ...], M: float) -> float:
    """The largest |(P^-1 w)_i| = |row . w| over the box |w_j| <= M."""
    return M * abs(sum(c * x for c, x in zip(row, worst_vertex(row))))


def disturbance_row(row: Sequence[complex], B: Sequence[Sequence[float]], through_u: bool) -> tuple[complex, ...]:
    """How w reaches a mode's z_i: the mode's row of P^-1 for a disturbance on the state, and
    (P^-1 B)_i when w enters with u (plant.fmu.w = "input": the state sees B w)."""
    if not through_u:
        return tuple(row)
    return tuple(sum(r * B[j][k] for j, r in enumerate(row)) for k in range(len(B[0])))


def channel_kinds(sc: Scenario) -> set[str]:
    """The kinds of mode that use the channel: the unstable ones, and the marginal ones if asked."""
    return {"unstable"} | ({"marginal"} if sc.scheme.modes == "unstable+marginal" else set())


def _timing_design(mode: Mode, sc: Scenario, M: float, J: float) -> tuple[int, int]:
    """(lambda, g) for the mode: 0 phase bits and eq. efkfek!!!45hgree for a real mode; for a
    complex one the smallest admissible lambda (or scheme.phase_bits) and the smallest whole g
    meeting eq. SufiHDpacket with zeta taken at that g."""
    s, gamma = sc.scheme, sc.channel.gamma
    A = mode.eigenvalue.real
    if mode.is_real:
        bound = theory.packet_size_integer(A, J, M, s.rho0, s.b, gamma)
        if not math.isfinite(bound.value):
            raise ScenarioError(f"scheme: no finite packet size meets eq. efkfek!!!45hgree for mode {mode.index + 1}")
        return 0, int(bound.value)
    lam = theory.smallest_phase_bits(A, J, M, s.rho0, gamma) if s.phase_bits == "auto" else int(s.phase_bits)
    if lam is None:
        raise ScenarioError(
            f"scheme.rho0 = {s.rho0:g}: no number of phase bits satisfies eq. loweboundonrho012 for mode "
            f"{mode.index + 1} (lambda = {mode.eigenvalue:.5g}, J = {J:.4g}, M = {M:.4g}); raise rho0 or J")
    bound = theory.packet_size_complex_integer(A, mode.eigenvalue.imag, J, M, s.rho0, s.b, gamma, lam)
    if not math.isfinite(bound.value):
        failing = "; ".join(c.text for c in bound.conditions if not c.holds)
        raise ScenarioError(
            f"scheme.phase_bits = {lam}: no packet size meets eq. SufiHDpacket for mode {mode.index + 1} "
            f"({failing}); raise rho0 or J, or leave phase_bits = \"auto\"")
    return lam, int(bound.value)


def _periodic_mode(slot: int, mode: Mode, sc: Scenario, M: float, M_true: float, z0: float,
                   row: tuple[complex, ...]) -> PeriodicMode:
    """The baseline's design for one mode: R bits every T, ranges from z(0) and the disturbance."""
    s = sc.scheme
    if not mode.is_real:
        raise ScenarioError(f'scheme.kind = "periodic": mode {mode.index + 1} is complex; the baseline quantizes real modes')
    A, T, R = mode.eigenvalue.real, float(s.period), int(s.bits)  # type: ignore[arg-type]
    L_star = periodic.stationary_range(A, M, T, R)
    if not math.isfinite(L_star):
        raise ScenarioError(
            f"scheme.bits = {R}: e^(A T) = {math.exp(A * T):.4g} >= 2^R for mode {mode.index + 1}; the ranges grow "
            f"without bound (the data-rate theorem needs R/T > A/ln 2 = {A / math.log(2):.4g} bit/s)")
    quantizer = periodic.Quantizer(A, M, T, R, max(L_star, abs(z0)))
    vector = tuple(c.real for c in mode.vector)
    return PeriodicMode(slot=slot, mode=mode, A=A, omega=0.0, vector=vector, row=row, M=M, M_true=M_true,
                        phase_bits=0, J=math.inf, J_floor=0.0, g=R, g_paper=R, rho0=s.rho0, b=s.b,
                        gamma=sc.channel.gamma, period=in_ticks(T, sc.dt), quantizer=quantizer)


# A gamma (A T for the baseline) beyond this: e^(A gamma) > 1e86, J and the packet sizes lose
# every digit long before e^(A gamma) overflows a double near A gamma = 709
GROWTH_LIMIT = 200.0


def _check_growth(mode: Mode, A: float, key: str, seconds: float) -> None:
    """The theory's e^(A gamma) must stay a meaningful double (Theorem thm:suf-cond-ET's bound on J)."""
    if A * seconds > GROWTH_LIMIT:
        raise ScenarioError(
            f"{key} = {seconds:g}: A {key.rsplit('.', 1)[-1]} = {A * seconds:.4g} for mode {mode.index + 1} "
            f"(A = {A:.5g}) makes e^(A {key.rsplit('.', 1)[-1]}) overflow the design; it must be below "
            f"{GROWTH_LIMIT:g}/A = {GROWTH_LIMIT / A:.4g} s")


def _channel_mode(slot: int, mode: Mode, sc: Scenario, M: float, z0: complex,
                  B: Sequence[Sequence[float]]) -> tuple[ChannelMode, list[str]]:
    s = sc.scheme
    gamma = sc.channel.gamma
    warnings: list[str] = []
    A = mode.eigenvalue.real
    row = mode.row if not mode.is_real else tuple(c.real for c in mode.row)
    M_true = disturbance_bound(disturbance_row(row, B, sc.plant.w_through_u), M)
    M_design = M_true if s.disturbance_bound == "mode" else M
    _check_growth(mode, A, "scheme.period" if s.kind == "periodic" else "channel.gamma",
                  float(s.period) if s.kind == "periodic" else gamma)  # type: ignore[arg-type]
    if s.kind == "periodic":
        return _periodic_mode(slot, mode, sc, M_design, M_true, z0.real, row), warnings
    if s.disturbance_bound == "paper" and M_true > M:
        warnings.append(
            f"scheme.disturbance_bound = \"paper\": mode {mode.index + 1} is designed for M = {M:g}, but its "
            f"disturbance (P^-1 w)_{mode.index + 1} can reach {M_true:.4g}; the bounds of Lemmas "
            "lem:uperboundz and le:mine are no longer guaranteed")
    floor = theory.j_lower_bound(A, M_design, s.rho0, gamma)
    if s.J == "auto":
        # complex modes: J = 8 M (e^(Re(A) gamma) - 1)/Re(A) + margin, the rule of Fig.
        # complex-rate-figures (chi = 1/8 of eq. GG22), leaving room in rho0 for the phase error
        J = (8 * M_design * theory.growth(A, gamma) if not mode.is_real else floor) + s.J_margin
    else:
        J = float(s.J)
        if not J > floor:
            raise ScenarioError(
                f"scheme.J = {J:g}: must exceed M (e^(A gamma) - 1)/(A rho0) = {floor:.6g} for mode "
                f"{mode.index + 1} (lambda = {A:.5g}, M = {M_design:.4g}, gamma = {gamma:g}); "
                "Theorem thm:suf-cond-ET")
    lam, g_paper = _timing_design(mode, sc, M_design, J)
    g = g_paper if s.packet == "paper" else int(s.packet)
    if g <= lam:
        raise ScenarioError(f"scheme.packet = {g}: mode {mode.index + 1} needs more than its {lam} phase bits")
    if g < g_paper:
        warnings.append(
            f"scheme.packet = {g}: fewer bits than the paper's packet size asks for mode {mode.index + 1} "
            f"({g_paper}); |z(t_c+)| <= rho0 J is no longer guaranteed")
    vector = mode.vector if not mode.is_real else tuple(c.real for c in mode.vector)
    kind = RealMode if mode.is_real else ComplexMode
    return kind(slot=slot, mode=mode, A=A, omega=mode.eigenvalue.imag, vector=vector, row=row, M=M_design,
                M_true=M_true, phase_bits=lam, J=J, J_floor=floor, g=g, g_paper=g_paper, rho0=s.rho0, b=s.b,
                gamma=gamma), warnings


def build(sc: Scenario, model: tuple[Sequence[Sequence[float]], Sequence[Sequence[float]]] | None = None) -> Design:
    """All design numbers for a scenario; raises ScenarioError naming the key that makes it invalid.

    `model` is the plant's (A, B), by default the scenario's own; an FMU plant given without them
    gets them from its FMU (ncs.plants.model.design_for) or from the recording it ran in."""
    A, B = model if model is not None else (sc.plant.A, sc.plant.B)
    K = sc.controller.K
    if A is None or B is None:
        raise ScenarioError("plant.A: this FMU plant gives no A and B; they are linearized from the FMU when "
                            "the run's design is built (ncs.plants.model.design_for)")
    check_closed_loop(A, B, K)
    modal = decompose(A)
    wanted = channel_kinds(sc)
    M = sc.plant.disturbance.bound
    error0 = [x - xh for x, xh in zip(sc.plant.x0, sc.plant.xhat_initial)]
    channel_modes: list[ChannelMode] = []
    warnings: list[str] = []
    for mode in modal.modes:
        if mode.kind in wanted and mode.eigenvalue.imag >= 0:  # a conjugate pair is one complex mode
            z0 = complex(sum(c * e for c, e in zip(mode.row, error0)))
            cm, w = _channel_mode(len(channel_modes), mode, sc, M, z0, B)
            if not abs(z0) < cm.J:
                raise ScenarioError(
                    f"plant.xhat0: the initial estimation error of mode {cm.mode.index + 1} is |z(0)| = "
                    f"{abs(z0):.4g}, which must be below J = {cm.J:.4g} (Lemma lem:uperboundz assumes |z(0)| < J)")
            channel_modes.append(cm)
            warnings += w
    if not channel_modes:
        warnings.append("no mode uses the channel (no mode is unstable): nothing will be sent")
    header = math.ceil(math.log2(len(channel_modes))) if len(channel_modes) > 1 else 0
    return Design(sc, modal, tuple(channel_modes), discretize(A, B, sc.dt), _frozen(K), header, tuple(warnings),
                  _frozen(A), _frozen(B), network.trace_ticks(sc))


def _frozen(M: Sequence[Sequence[float]]) -> Matrix:
    return tuple(tuple(float(v) for v in row) for row in M)
