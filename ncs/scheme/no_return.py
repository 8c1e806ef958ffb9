"""The point of no return of a channel mode whose jumps have a bounded magnitude (docs/channel.md,
"When a run has diverged").

A reception moves z by the controller's zbar, and for the paper's packets |zbar| is bounded: a
real mode's zbar = +-J e^{A (t_c - q)} with |t_s - q| <= b gamma / 2^(g-1) (eq. Quntrulesuff1), or
+-J for a sign-only packet (q = t_c); a complex mode's likewise with Re(A) and g - lambda timing
bits. So with t_c - t_s <= delta, |zbar| <= J_max(delta) (`ChannelMode.largest_jump`).

Between receptions z' = A z + w_i with |w_i| <= M_i (M_true: what the mode can see), so
y = |z| - M_i/A obeys y(t + s) >= e^{A s} y(t) (exact for the held w of a tick, too). A packet sent
at tick k with a delay of d ticks is received at k + d, acknowledged at k + d + 1, and the next one
leaves then at the earliest (ncs.scheme.acks): while every delay is within gamma a mode has at
most one packet in flight, so two receptions are at least d + 1 >= 2 ticks apart, and its
t_c - t_s <= (d + l) dt, l = 1 with scheme.localize (t_s is located up to a tick before it leaves),
else 0. Right after receptions n and n + 1, with d the delay of packet n + 1,

    y_{n+1} >= e^{A (d+1) dt} y_n - J_max((d + l) dt),

whose fixed point Y(d) = J_max((d + l) dt) / (e^{A (d+1) dt} - 1) falls as d grows (the numerator
grows as e^{A d dt} at most, the denominator faster), so Y(1) is the largest:

    Z* = J_max((1 + l) dt) / (e^{2 A dt} - 1) + M_i / A.

If |z(t_c+)| > Z* after a reception, y_{n+1} - Y(1) >= e^{2 A dt} (y_n - Y(1)) at every later one
whatever the channel delivers, loses or delays (within gamma) and whatever w does: |z| grows
without bound. If |z(t_c+)| < Z*, a channel that delivers every packet in one tick, jumps of
J_max and w = -M_i sign(z) bring it back below J: Z* is exact. Between receptions, |z(t_k)| > Z* +
J_max(gamma) at a tick is past it for certain: the next reception leaves |z(t_c+)| > Z*.

A marginal mode (A = 0) has none (any |z| is caught up at last), nor has a kind whose jumps are not
bounded this way (the periodic baseline's, a user's): `point_of_no_return` is None for them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ncs.numeric import exact
from ncs.scenario import GilbertLoss, PluginLaw
from ncs.scheme import recovery, theory
from ncs.scheme.mode_kinds import ChannelMode


@dataclass(frozen=True)
class NoReturn:
    """Where a channel mode is past coming back: `post` (Z*) for |z(t_c+)| at a reception, exact;
    `tick` (Z* + J_max(gamma)) for |z(t_k)| at any tick, certain."""

    post: float
    tick: float


def point_of_no_return(cm: ChannelMode, dt: float, localize: bool) -> NoReturn | None:
    """Z* of the module docstring for `cm` on ticks of `dt` s; None where the mode has no such point."""
    A = cm.A
    jump = cm.largest_jump((2 if localize else 1) * dt)
    widest = cm.largest_jump(cm.gamma)
    if not A > 0 or jump is None or widest is None:
        return None
    post = jump / exact.expm1(2 * A * dt) + cm.M_true / A
    if not math.isfinite(post + widest):
        return None
    return NoReturn(post, post + widest)


def loss_bounds(cm: ChannelMode, dt: float, localize: bool, D: int, loss: float | GilbertLoss | PluginLaw = 0.0,
                modes: int = 1) -> list[theory.Bound]:
    """What `ncs theory` states about loss for the mode: its point of no return without recovery, and
    with it the mean-square condition on independent loss, under a Gilbert-Elliott `loss` (the
    scenario's channel.loss; `modes` channel modes step its chain) its streak rate against that
    condition, and the size of a recovery packet after one loss (ncs.scheme.recovery)."""
    out = []
    period = cm.sample_period()
    found = point_of_no_return(cm, dt, localize)
    if found is not None:
        out.append(theory.Bound(name="point of no return, |z(t_c+)|",
                                equation="no-return Z*", value=found.post, unit="",
                                conditions=(theory.Condition("scheme.recovery = false (a recovery comes back from past it)",
                                                             cm.recovery is None),)))
    if cm.A > 0 and (cm.recovery is not None or found is not None):
        on = theory.Condition("scheme.recovery = true (without it no loss p > 0 is bounded)", cm.recovery is not None)
        # a streak steps once per give-up period, (D + 1) dt, or once per sample of a periodic mode
        limit = recovery.loss_limit(cm.A, D, dt) if period is None else exact.exp(-2 * cm.A * period)
        out.append(theory.Bound(name="i.i.d. loss p, upper (mean square)",
                                equation="recovery p*", value=limit, unit="", conditions=(on,)))
        if isinstance(loss, GilbertLoss):
            out.append(_gilbert_bound(loss, limit, on, modes))
    if cm.recovery is not None and period is None:
        # |z| after one lost packet: e^{A T} J + M (e^{A T} - 1)/A over T = (D + 1) dt (J + M T on a marginal mode)
        period = (D + 1) * dt
        one_loss = exact.exp(cm.A * period) * cm.J + cm.M * theory.growth(cm.A, period)
        out.append(theory.Bound(name="recovery packet after one loss", equation="recovery g1",
                                value=cm.recovery.size(one_loss), unit="bit"))
    return out


def _gilbert_bound(loss: GilbertLoss, limit: float, on: theory.Condition, modes: int) -> theory.Bound:
    """The Gilbert-Elliott chain's streak rate rho(diag(1 - k, 1 - h) P), to hold below p*."""
    rate = recovery.gilbert_rate(loss)
    side = "below p*: bounded in mean square" if rate < limit else "not below p*: not bounded in mean square"
    return theory.Bound(name="Gilbert-Elliott rho(diag(1-k,1-h) P)", equation="recovery rho_GE", value=rate, unit="",
                        conditions=(on, theory.Condition("one channel mode (only its packets step the chain)",
                                                         modes == 1)),
                        note=f"{side} ({rate:.6g} against {limit:.6g}); mean loss rate {loss.rate:.6g}")
