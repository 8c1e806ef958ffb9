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
from ncs.paper import cite
from ncs.scenario import Scenario
from ncs.scheme import schemes, trace
from ncs.scheme.mode_kinds import ChannelMode, RealMode, check_kind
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
    delay_trace: tuple[int, ...] = ()  # channel.delay = "trace": its delays in ticks (ncs.scheme.trace)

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


def _channel_mode(slot: int, mode: Mode, sc: Scenario, scheme: schemes.Scheme, M: float, z0: complex,
                  B: Sequence[Sequence[float]]) -> tuple[ChannelMode, list[str]]:
    """The scheme's design of one mode, from what every scheme designs with (schemes.ModeContext)."""
    A = mode.eigenvalue.real
    row = mode.row if not mode.is_real else tuple(c.real for c in mode.row)
    M_true = disturbance_bound(disturbance_row(row, B, sc.plant.w_through_u), M)
    key, seconds = scheme.growth_window(sc)
    _check_growth(mode, A, key, seconds)
    vector = mode.vector if not mode.is_real else tuple(c.real for c in mode.vector)
    ctx = schemes.ModeContext(slot=slot, mode=mode, scenario=sc, M=M_true if sc.scheme.disturbance_bound == "mode" else M,
                              M_true=M_true, z0=z0, row=row, vector=vector)
    if type(scheme) in schemes.BUILT_IN.values():
        return scheme.design(ctx)
    return _user_design(scheme, ctx)


def _user_design(scheme: schemes.Scheme, ctx: schemes.ModeContext) -> tuple[ChannelMode, list[str]]:
    """A user's scheme's design of one mode, held to the rule of `Scheme.design`: (a ChannelMode, a
    list of warnings), or a ScenarioError naming the key; anything else is named in one line."""
    where = f'scheme.kind = "{ctx.scenario.scheme.kind}": its design of mode {ctx.mode.index + 1}'
    rule = "a Scheme's design returns (a ChannelMode, a list of warnings) or raises ncs.ScenarioError naming the key"
    try:
        out = scheme.design(ctx)
    except ScenarioError:
        raise
    except Exception as exc:  # noqa: BLE001 - a user's code: what it raised, in one line
        raise ScenarioError(f"{where} raised {type(exc).__name__}: {exc}; {rule}") from None
    if not (isinstance(out, tuple) and len(out) == 2 and isinstance(out[0], ChannelMode) and isinstance(out[1], list)):
        raise ScenarioError(f"{where} returned {type(out).__name__}; {rule}")
    try:
        check_kind(type(out[0]))  # again: held_as or rate_labels may have been changed since the class was made
    except ScenarioError as exc:
        raise ScenarioError(f'scheme.kind = "{ctx.scenario.scheme.kind}": {exc}') from None
    return out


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
    channel_modes, warnings = _design_modes(sc, modal, B)
    if not channel_modes:
        warnings.append("no mode uses the channel (no mode is unstable): nothing will be sent")
    header = math.ceil(math.log2(len(channel_modes))) if len(channel_modes) > 1 else 0
    return Design(sc, modal, tuple(channel_modes), discretize(A, B, sc.dt), _frozen(K), header, tuple(warnings),
                  _frozen(A), _frozen(B), trace.trace_ticks(sc, len(channel_modes)))


def _design_modes(sc: Scenario, modal: ModalForm, B: Sequence[Sequence[float]]) -> tuple[list[ChannelMode], list[str]]:
    """The scheme's design of every mode that uses the channel, and the warnings it gives."""
    scheme = schemes.load(sc)
    wanted = channel_kinds(sc)
    M = sc.plant.disturbance.bound
    error0 = [x - xh for x, xh in zip(sc.plant.x0, sc.plant.xhat_initial)]
    channel_modes: list[ChannelMode] = []
    warnings: list[str] = []
    for mode in modal.modes:
        if mode.kind in wanted and mode.eigenvalue.imag >= 0:  # a conjugate pair is one complex mode
            z0 = complex(sum(c * e for c, e in zip(mode.row, error0)))
            cm, w = _channel_mode(len(channel_modes), mode, sc, scheme, M, z0, B)
            if not abs(z0) < cm.J:
                raise ScenarioError(
                    f"plant.xhat0: the initial estimation error of mode {cm.mode.index + 1} is |z(0)| = "
                    f"{abs(z0):.4g}, which must be below J = {cm.J:.4g} ({cite('lem:uperboundz')} assumes |z(0)| < J)")
            channel_modes.append(cm)
            warnings += w
    return channel_modes, warnings


def redesigned(d: Design, sc: Scenario) -> tuple[ChannelMode, ...]:
    """The channel modes of `d`'s plant designed for `sc` (the same plant, other channel or
    scheme keys: a gamma tried by ncs.network.fixed_point), without decomposing it again."""
    return tuple(_design_modes(sc, d.modal, d.B)[0])


def _frozen(M: Sequence[Sequence[float]]) -> Matrix:
    return tuple(tuple(float(v) for v in row) for row in M)
