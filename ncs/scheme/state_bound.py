"""How large the plant's state can grow under a design: past this bound a run has diverged.

The plant role computes x_{k+1} = Ad x_k + Bd u_k + Wd w_k with u_k = -K x^_k held over the tick
(ncs/roles/plant.py), and x^ = x - e, e being the estimation error. So, exactly for the held u
and w,

    x_{k+1} = Phi x_k + Bd K e_k + Wd w_k,    Phi = Ad - Bd K,

the discrete form of Proposition practicalstb (A - BK Hurwitz makes the loop ISpS in e and w),
and with G = sup_k ||Phi^k|| and S = sum_k ||Phi^k|| over the run's ticks

    |x_k| <= G |x_0| + S (||Bd K|| E(t_k) + ||Wd|| M)

where E(t) bounds |e| up to t: e = sum_i v_i z_i over the modes (P's columns v_i), each channel
mode's |z| <= its error bound (Lemma lem:uperboundz, or the baseline quantizer's), each mode
estimated open loop |z_i(t)| <= |z_i(0)| + M_i / |Re lambda_i| if stable, |z_i(0)| + M_i t if
marginal (its error integrates the disturbance: the pendulum's cart drifts). Norms are infinity
norms (one bound for every state), computed with float +, x and max in a fixed order, so the
bound has the same bits on every machine.

A run is held to this bound itself, with each channel mode's |z| bound taken as the largest |z| it
can reach short of its point of no return (ncs.scheme.no_return), where it has one, and as its
guarantee's bound (Lemma lem:uperboundz, the baseline's quantizer) where it has none: a state
beyond it, or non-finite, has run away (a mode past its point of no return has diverged before
that). `plant.state_bound` replaces the design's bound by the user's own, for a plant whose model
says little about how far it goes (an FMU far from its operating point)."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

from ncs.numeric import exact
from ncs.scheme.design import Design, channel_kinds, disturbance_bound, disturbance_row
from ncs.scheme.modes import Mode

MAX_DOUBLINGS = 64  # Phi^(N 2^j): 2^64 ticks is longer than any run
DIRECT_WORK = 500_000  # multiply-adds spent on the first powers of Phi one by one: a fraction of a second

Matrix = Sequence[Sequence[float]]


@dataclass(frozen=True)
class StateBound:
    """|x_j(t_k)| <= base + slope t_k for every state j: the bound a run's state is held to."""

    base: float
    slope: float  # per second: the drift of marginal modes estimated open loop
    declared: bool  # the scenario's plant.state_bound, not the design's

    def at(self, t: float) -> float:
        return self.base + self.slope * t

    def describe(self) -> str:
        if self.declared:
            return f"|x| <= {self.base:.6g} (plant.state_bound)"
        drift = f" + {self.slope:.6g} t" if self.slope else ""
        return f"|x| <= {self.base:.6g}{drift} (the design's bound)"


def implied(design: Design, z_bounds: Sequence[float]) -> StateBound:
    """The bound a run of `design` is held to; `z_bounds` bound the channel modes' |z|."""
    declared = design.scenario.plant.state_bound
    if declared is not None:
        return StateBound(declared, 0.0, True)
    G, S = _power_bounds(_closed_loop(design), design.scenario.ticks)
    e0, e1 = _error_bound(design, z_bounds)
    m = design.model
    BdK = _matmul(m.Bd, design.K)
    x0 = max(map(abs, design.scenario.plant.x0))
    # w acts through Wd on the state, or through Bd with u (plant.fmu.w = "input")
    w = _norm(m.Bd if design.scenario.plant.w_through_u else m.Wd) * design.scenario.plant.disturbance.bound
    base = G * x0 + S * (_norm(BdK) * e0 + w)
    slope = S * _norm(BdK) * e1
    if not (math.isfinite(base) and math.isfinite(slope)):
        return StateBound(math.inf, 0.0, False)
    return StateBound(base, slope, False)


def _closed_loop(design: Design) -> tuple[tuple[float, ...], ...]:
    BdK = _matmul(design.model.Bd, design.K)
    return tuple(tuple(a - bk for a, bk in zip(ra, rb)) for ra, rb in zip(design.model.Ad, BdK))


@functools.lru_cache(maxsize=16)  # every monitor of a run (the run's, the recorder's) asks for the same
def _power_bounds(phi: tuple[tuple[float, ...], ...], ticks: int) -> tuple[float, float]:
    """(G, S): sup and sum of ||Phi^k|| over k < ticks. The first powers one by one (as many as
    DIRECT_WORK allows), then by squaring: with q = ||Phi^N||, S(2N) <= S(N) (1 + q) and
    G(2N) <= G(N) max(1, q); once q <= 1/2 every later power is at most q^m times one before N,
    so S <= S(N) / (1 - q) and G <= G(N) whatever the run's length."""
    n = len(phi)
    power, N, G, S = [[float(i == j) for j in range(n)] for i in range(n)], 0, 0.0, 0.0
    while N < min(ticks, max(1, DIRECT_WORK // n**3)):
        q = _norm(power)
        if N and q <= 0.5:
            return G, S / (1 - q)
        G, S = max(G, q), S + q
        power, N = _matmul(power, phi), N + 1
    for _ in range(MAX_DOUBLINGS):
        q = _norm(power)
        if not math.isfinite(q):
            return math.inf, math.inf
        if q <= 0.5:
            return G, S / (1 - q)
        if N >= ticks:
            return G, S
        S, G = S * (1 + q), G * max(1.0, q)
        power, N = _matmul(power, power), 2 * N
    return G, S


def _error_bound(design: Design, z_bounds: Sequence[float]) -> tuple[float, float]:
    """(E0, E1) with |e(t)| <= E0 + E1 t: each mode's |z| bound times ||v_i||, summed."""
    sent = channel_kinds(design.scenario)
    e0 = e1 = 0.0
    for cm, z in zip(design.channel_modes, z_bounds):
        e0 += (2 if cm.is_complex else 1) * _size(cm.mode.vector) * z  # a pair moves x by 2 Re(v z)
    for mode in design.modal.modes:
        if mode.kind in sent:
            continue  # its channel mode is counted above
        v = _size(mode.vector)
        z0, z1 = open_loop_error(design, mode)
        e0 += v * z0
        e1 += v * z1
    return e0, e1


def open_loop_error(design: Design, mode: Mode) -> tuple[float, float]:
    """(Z0, Z1) with |z_i(t)| <= Z0 + Z1 t for a mode estimated open loop (z_i' = lambda_i z_i + w_i,
    |w_i| <= M_i): |z_i(0)| + M_i/|Re lambda_i| if stable, |z_i(0)| + M_i t if marginal (its error
    integrates the disturbance: Z1 = M_i, no bound independent of t)."""
    sc = design.scenario
    error0 = [x - xh for x, xh in zip(sc.plant.x0, sc.plant.xhat_initial)]
    lam = mode.eigenvalue.real
    z0 = exact.modulus(sum(c * e for c, e in zip(mode.row, error0)))
    Mi = disturbance_bound(disturbance_row(mode.row, design.B, sc.plant.w_through_u), sc.plant.disturbance.bound)
    return z0 + (Mi / -lam if lam < 0 else 0.0), Mi if lam == 0 else 0.0


def _size(vector: Sequence[complex]) -> float:
    return max(exact.modulus(c) for c in vector)


def _norm(M: Matrix) -> float:
    """The infinity norm: the largest absolute row sum."""
    return max(sum(abs(v) for v in row) for row in M)


def _matmul(X: Matrix, Y: Matrix) -> list[list[float]]:
    columns = list(zip(*Y))
    return [[sum(a * b for a, b in zip(row, col)) for col in columns] for row in X]
