"""A tighter inter-event bound than Lemma le:mine: the trigger cycle measured from t_s, whatever the delay.

The controller's jump zbar(t_c) = sign(z(t_s)) J e^{A (t_c - q)} (eq. ctrlapp1; e^{lambda (t_c - q)}
J e^{i phi_q} for a complex mode, eq. zbar-tc-estimate) moves with the mode's own dynamics, so
after the jump

    z(t) = e^{lambda (t - t_s)} (z(t_s) - zbar(t_s)) + int_{t_s}^{t} e^{lambda (t - tau)} w(tau) dtau,   t >= t_c,

whatever t_c was: the delay does not shorten the cycle. With |t_s - q| <= delta (eq.
Quntrulesuff1, Quntrulesuff1C) the error left at t_s is |z(t_s) - zbar(t_s)| <= eps J with

    eps = e^{A delta} - 1                                                   (real mode, g >= 2),
    eps = e^{Re(A) delta} (1 + sqrt(2 zeta) + 2 sin(pi/2^{lambda+1})) - 1    (complex mode),

the same chain of inequalities as the proofs of Lemma lemmasu and Theorem thm:suf-cond-complex
without the delay's e^{A gamma} and disturbance terms. So |z| reaches J again no sooner than

    t_s^{k+1} - t_s^k >= ln((J A + M)/(eps J A + M))/A,

Lemma le:mine's formula with eps in place of rho0. eps < rho0 for every admissible design (the
packet size makes e^{A delta} - 1 <= eta < rho0), so this bound is tighter; Lemma le:mine takes
both the worst error at a reception (which needs the longest delay) and a reception at t_s (no
delay at all).

A sign-only packet (g = 1) jumps by zbar = +-J at t_c, which does not move with the mode: there
|z(t_c+)| <= (J + M/A)(e^{A Delta} - 1) with Delta = t_c - t_s, and the cycle is at least

    f(Delta) = Delta + ln((J A + M)/((J A + M)(e^{A Delta} - 1) + M))/A,

and f'(Delta) = -J A/((J A + M)(e^{A Delta} - 1) + M) < 0 (the 1 from Delta cancels): f falls as
the delay grows, so the cycle is shortest at Delta = gamma. That is Lemma le:mine's formula with
eps = (1 + M/(A J))(e^{A gamma} - 1) (< rho0 whenever eq. efkfek!!!45hgree gives g = 1), plus gamma.

The argument needs the paper's hypotheses and one more: a linear plant (z' = lambda z + w on the
mode exactly), |(P^-1 w)_i| <= M as designed, |z(t_s)| = J at an encoded t_s the decoder gets
within delta of (the crossing located inside the tick: triggering at ticks sends |z| > J at the
tick's time), and |z(0)| < J, which every design requires. Every run where they hold is
held to it (the guarantee table's CYCLE row, `hypotheses_fail` says why a run is not).
"""

from __future__ import annotations

import math

from ncs.numeric import exact
from ncs.paper import cite
from ncs.scheme import coding, schemes, theory
from ncs.scheme.design import ChannelMode, Design


def residual(cm: ChannelMode) -> float:
    """eps: the largest |z(t_s) - zbar(t_s)|/J the decoder can leave; for a sign-only packet the
    largest |z(t_c+)|/J, reached at the longest delay."""
    if cm.is_complex:
        delta = coding.timing_error_bound(cm.g, cm.b, cm.gamma, header_bits=cm.phase_bits)
        zeta = theory.zeta_for(cm.omega, cm.b, cm.gamma, cm.g, cm.phase_bits)
        phase = 2 * exact.sin(math.pi / 2 ** (cm.phase_bits + 1))
        return exact.exp(cm.A * delta) * (1 + math.sqrt(2 * zeta) + phase) - 1
    if cm.g < 2:
        return (1 + cm.M / (cm.A * cm.J)) * exact.expm1(cm.A * cm.gamma)
    return exact.expm1(cm.A * coding.timing_error_bound(cm.g, cm.b, cm.gamma))


def inter_event_from_trigger(cm: ChannelMode) -> theory.Bound:
    """t_s^{k+1} - t_s^k >= ln((J A + M)/(eps J A + M))/A, plus gamma for a sign-only packet (see
    the module's docstring); Lemma le:mine's bound for a marginal mode (A = 0)."""
    if cm.A == 0 or not residual(cm) < cm.rho0:
        return theory.inter_event_lower(cm.A, cm.J, cm.M, cm.rho0)
    eps = residual(cm)
    after = theory.inter_event_lower(cm.A, cm.J, cm.M, eps).value
    value = after + cm.gamma if cm.g < 2 and not cm.is_complex else after
    return theory.Bound(name="shortest inter-event time, from t_s", equation="cycle from t_s", value=value, unit="s",
                        conditions=(theory.Condition(f"the decoder's residual eps = {eps:.4g} < rho0", True),))


def hypotheses_fail(design: Design, cm: ChannelMode) -> str | None:
    """Why a run's mode is not held to `inter_event_from_trigger` (None: it is): which hypothesis
    of the module's docstring it does not meet, or eps >= rho0, where the bound is Lemma le:mine's."""
    sc = design.scenario
    if sc.scheme.kind != "timing":
        return f"scheme {schemes.name_of(sc)}: the bound is the paper's decoder's (scheme timing)"
    if sc.plant.kind == "fmu":
        return "an FMU plant is not the linear model the bound rests on"
    if not sc.scheme.localize:
        return "scheme.localize = false: t_s is a tick's time, where |z| is already beyond J"
    if cm.M < cm.M_true:
        return f"the design's M = {cm.M:.4g} is below the {cm.M_true:.4g} the mode can see (scheme.disturbance_bound)"
    if inter_event_from_trigger(cm).equation != "cycle from t_s":
        return f"eps >= rho0 (or a marginal mode): the bound is {cite('le:mine')}'s, checked as such"
    return None


def held_to(design: Design, cm: ChannelMode) -> tuple[float, str]:
    """(the bound, "") where the run is held to it; (the bound, or 0 for another scheme's mode, why not) where not."""
    why = hypotheses_fail(design, cm)
    bound = inter_event_from_trigger(cm).value if design.scenario.scheme.kind == "timing" else 0.0
    return bound, why or ""
