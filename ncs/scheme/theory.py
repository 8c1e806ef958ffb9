"""The paper's bounds, each a function that names its equation and reports its conditions.

Symbols as in the paper: A (the mode's eigenvalue, Re A for a complex mode), M (the mode's
disturbance bound), J (triggering threshold), rho0, b, gamma (delay bound). Every function
returns a `Bound`: the value together with the hypotheses under which the paper states it, so
no caller can print a number without its validity.

A marginal mode (A = 0) is allowed: every formula is written in a form whose limit as A -> 0 is
finite and computed stably (expm1, log1p), e.g. the inter-event bound tends to J(1 - rho0)/M.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ncs.numeric import exact
from ncs.paper import cite

LN2 = exact.LN2


@dataclass(frozen=True)
class Condition:
    """A hypothesis of a bound: what it says (`text`, in the paper's symbols) and whether it `holds`."""

    text: str
    holds: bool


@dataclass(frozen=True, kw_only=True)
class Bound:
    """One bound of the paper (or of a scheme's own theory): its `name` for a person, its `equation`
    as the compiled paper numbers it ('eq. (21)', 'Lemma 2'; given as the paper's LaTeX label, it is
    numbered here, by ncs.paper.cite, so no label reaches a reader), its `value` in `unit`
    ("bit/s", "s", "bits", "" for a bound on z), the `conditions` it holds under, and a `note` for a
    value a formula clamps. A scheme's ChannelMode.bounds returns a list of them."""

    name: str
    equation: str  # 'eq. (21)' (given as a label, numbered in __post_init__), or a name of ncs's own
    value: float
    unit: str
    conditions: tuple[Condition, ...] = field(default=())
    note: str = ""  # why the value is what it is when a formula clamps it, for a person

    def __post_init__(self) -> None:
        object.__setattr__(self, "equation", cite(self.equation))

    @property
    def valid(self) -> bool:
        """Every condition holds: the value bounds what it says (else it bounds nothing)."""
        return all(c.holds for c in self.conditions)

    def to_dict(self) -> dict[str, object]:
        """As JSON holds it: a non-finite value as its name ("inf"), `valid` beside the conditions."""
        return {
            "name": self.name,
            "equation": self.equation,
            "value": self.value if math.isfinite(self.value) else str(self.value),
            "unit": self.unit,
            "valid": self.valid,
            "conditions": [{"text": c.text, "holds": c.holds} for c in self.conditions],
            **({"note": self.note} if self.note else {}),
        }


def _expm1_over(x: float) -> float:
    """(e^x - 1)/x, equal to 1 at x = 0."""
    return 1.0 if x == 0 else exact.expm1(x) / x


def _log1p_over(x: float) -> float:
    """ln(1 + x)/x, equal to 1 at x = 0."""
    return 1.0 if x == 0 else exact.log1p(x) / x


def growth(A: float, gamma: float) -> float:
    """(e^{A gamma} - 1)/A: how far a unit disturbance moves z of a mode of eigenvalue `A` in
    `gamma` s (gamma when A = 0)."""
    return gamma * _expm1_over(A * gamma)


def _design_conditions(J: float, M: float, A: float, rho0: float, b: float, gamma: float) -> tuple[Condition, ...]:
    return (
        Condition("0 < rho0 < 1", 0 < rho0 < 1),
        Condition("b > 1", b > 1),
        Condition(f"J > M (e^(A gamma) - 1)/(A rho0) = {j_lower_bound(A, M, rho0, gamma):.6g}",
                  J > j_lower_bound(A, M, rho0, gamma)),
    )


def j_lower_bound(A: float, M: float, rho0: float, gamma: float) -> float:
    """The smallest admissible J of Theorem thm:suf-cond-ET: M (e^{A gamma} - 1)/(A rho0)."""
    return M * growth(A, gamma) / rho0


def inter_event_lower(A: float, J: float, M: float, rho0: float) -> Bound:
    """Lemma le:mine: t_s^{k+1} - t_s^k >= ln((JA + M)/(rho0 JA + M))/A, the shortest time between
    two events of a mode of eigenvalue `A` > 0 with trigger `J`, disturbance bound `M` and jump
    factor `rho0` (|z(t_c+)| <= rho0 J)."""
    denominator = rho0 * J * A + M
    if denominator == 0:  # A = 0 and M = 0: z never moves after a jump
        value = math.inf
    else:
        x = (1 - rho0) * J * A / denominator
        value = _log1p_over(x) * (1 - rho0) * J / denominator
    return Bound(name="shortest inter-event time", equation="le:mine", value=value, unit="s",
                 conditions=(Condition("0 < rho0 < 1", 0 < rho0 < 1), Condition("|z(t_c+)| <= rho0 J at every reception", True)))


def trigger_rate_upper(A: float, J: float, M: float, rho0: float) -> Bound:
    """Eq. uppertrig1234, as the proof of Lemma le:mine gives it: R_tr <= A/ln((JA + M)/(rho0 JA + M)),
    the events per second (`A`, `J`, `M`, `rho0` as in `inter_event_lower`).

    (The printed eq. has JA + MA in the numerator; the Lemma's JA + M is what the proof yields.)"""
    t = inter_event_lower(A, J, M, rho0)
    return Bound(name="triggering rate, upper", equation="uppertrig1234", value=1.0 / t.value if t.value > 0 else math.inf,
                 unit="1/s", conditions=t.conditions)


def eta(A: float, J: float, M: float, rho0: float, gamma: float) -> float:
    """eta = e^{-A gamma}(rho0 - (M/(AJ))(e^{A gamma} - 1)), proof of Lemma lemmasu."""
    return exact.exp(-A * gamma) * (rho0 - (M / J) * growth(A, gamma))


def timing_tolerance(A: float, J: float, M: float, rho0: float, gamma: float) -> float:
    """Lemma lemmasu: |t_s - q| <= ln(1 + eta)/A suffices for |z(t_c+)| <= rho0 J (inf when A = 0)."""
    e = eta(A, J, M, rho0, gamma)
    if e <= 0:
        return 0.0
    return math.inf if A == 0 else exact.log1p(e) / A


def _log2_packet_ratio(A: float, J: float, M: float, rho0: float, b: float, gamma: float) -> float:
    """log2(A b gamma / ln(1 + eta)): the timing bits beyond the sign bit."""
    tolerance = timing_tolerance(A, J, M, rho0, gamma)
    if tolerance == 0:
        return math.inf
    if math.isinf(tolerance):
        return -math.inf
    return exact.log2(b * gamma / tolerance)


def packet_size_real(A: float, J: float, M: float, rho0: float, b: float, gamma: float) -> Bound:
    """Eq. Sufi!!221: g >= max{0, 1 + log2(A b gamma / ln(1 + eta))} (real-valued)."""
    raw = 1.0 + _log2_packet_ratio(A, J, M, rho0, b, gamma)
    return Bound(name="sufficient packet size (real)", equation="Sufi!!221", value=max(0.0, raw), unit="bit",
                 conditions=_design_conditions(J, M, A, rho0, b, gamma), note=_clamped_note(raw))


def _clamped_note(raw: float) -> str:
    """Why eq. Sufi!!221's g is 0: its max{0, .} clamps a negative value, which small gamma gives."""
    if raw >= 0:
        return ""
    return (f"clamped at 0: 1 + log2(A b gamma/ln(1 + eta)) = {raw:.4g} < 0 at this small gamma, so timing alone "
            f"suffices ({cite('ramrk3445')}); a run still sends the sign bit ({cite('efkfek!!!45hgree')}: g >= 1)")


def packet_size_integer(A: float, J: float, M: float, rho0: float, b: float, gamma: float) -> Bound:
    """Eq. efkfek!!!45hgree: g = max{1, ceil(1 + log2(A b gamma / ln(1 + eta)))}, used in runs."""
    raw = 1.0 + _log2_packet_ratio(A, J, M, rho0, b, gamma)
    if raw == math.inf:
        value = math.inf  # inadmissible: no packet size suffices
    elif math.isfinite(raw):
        value = float(max(1, math.ceil(raw)))
    else:
        value = 1.0  # -inf, a marginal mode: the sign bit alone
    return Bound(name="sufficient packet size (integer)", equation="efkfek!!!45hgree", value=value, unit="bit",
                 conditions=_design_conditions(J, M, A, rho0, b, gamma))


def sufficient_rate(A: float, J: float, M: float, rho0: float, b: float, gamma: float) -> Bound:
    """Eq. inftranrate: R_s <= A/ln((JA + M)/(rho0 JA + M)) * max{0, 1 + log2(...)} (real g)."""
    rate = trigger_rate_upper(A, J, M, rho0).value
    g = packet_size_real(A, J, M, rho0, b, gamma)
    return Bound(name="sufficient R_s (real g)", equation="inftranrate", value=rate * g.value if g.value else 0.0, unit="bit/s",
                 conditions=g.conditions, note=g.note and f"0 because the real g of {cite('Sufi!!221')} is " + g.note)


def sufficient_rate_integer(A: float, J: float, M: float, rho0: float, g: int) -> Bound:
    """The bound a run obeys: the triggering-rate bound (uppertrig1234) times the integer g it sends."""
    rate = trigger_rate_upper(A, J, M, rho0).value
    return Bound(name="sufficient R_s (integer g sent)", equation="uppertrig1234 x g", value=rate * g, unit="bit/s",
                 conditions=(Condition("0 < rho0 < 1", 0 < rho0 < 1),))


def error_bound(A: float, J: float, M: float, gamma: float) -> Bound:
    """Lemma lem:uperboundz: |z(t)| <= J e^{A gamma} + (M/A)(e^{A gamma} - 1) for all t, for a mode
    of eigenvalue `A`, trigger `J` and disturbance bound `M` whose packets arrive within `gamma` s."""
    return Bound(name="estimation error |z|, upper", equation="upponz",
                 value=J * exact.exp(A * gamma) + M * growth(A, gamma), unit="",
                 conditions=(Condition(f"|z(t_c+)| <= J at every reception ({cite('eq:jump-upp')})", True),))


def _necessary_conditions(A: float, J: float, M: float) -> list[Condition]:
    return [Condition(f"M <= A J ({M:.6g} <= {A * J:.6g})", M <= A * J)]


def beta(A: float, J: float, M: float) -> float:
    """Lemma NecesaaQuanClas: beta = ln(1 + 2AJ/(AJ + M))/A (2J/M in the limit A -> 0)."""
    if A == 0:
        return 2 * J / M if M > 0 else math.inf
    return exact.log1p(2 * A * J / (A * J + M)) / A


def necessary_packet_size(A: float, J: float, M: float, gamma: float) -> Bound:
    """Eq. g'eq (Lemma thm:necc-cond-ET-g): g >= max{0, log2((M/(AJ) + 1)(e^{A gamma} - 1))}."""
    measure = (M / J + A) * growth(A, gamma)  # (M/(AJ) + 1)(e^{A gamma} - 1), stable at A -> 0
    value = max(0.0, exact.log2(measure)) if measure > 0 else 0.0
    note = "" if value > 0 else (f"clamped at 0: (M/(AJ) + 1)(e^(A gamma) - 1) = {measure:.4g} <= 1, so no payload "
                                 "bit is necessary at this gamma")
    return Bound(name="necessary packet size", equation="g'eq", value=value, unit="bit",
                 conditions=tuple(_necessary_conditions(A, J, M)), note=note)


def necessary_trigger_rate(A: float, J: float, M: float, gamma: float) -> Bound:
    """Eq. secondlowerboundontr!!122: R_tr >= A/ln((1 + 2AJ/(AJ + M)) (JA + M)/(0.5 JA + M))."""
    ratio = (1 + 2 * A * J / (A * J + M)) * (J * A + M) / (0.5 * J * A + M)
    value = A / exact.log(ratio) if ratio > 1 else 0.0
    b_ = beta(A, J, M)
    conditions = [*_necessary_conditions(A, J, M), Condition(f"beta <= gamma ({b_:.6g} <= {gamma:.6g})", b_ <= gamma)]
    return Bound(name="necessary triggering rate", equation="secondlowerboundontr!!122", value=value, unit="1/s",
                 conditions=tuple(conditions))


def necessary_rate(A: float, J: float, M: float, gamma: float) -> Bound:
    """Theorem THM:NECESAAPP, eq. necessT: R_s >= g'eq x secondlowerboundontr!!122."""
    g = necessary_packet_size(A, J, M, gamma)
    r = necessary_trigger_rate(A, J, M, gamma)
    return Bound(name="necessary R_s", equation="necessT", value=g.value * r.value, unit="bit/s", conditions=r.conditions)


def necessary_rate_any_policy(A: float, J: float, M: float, gamma: float) -> Bound:
    """Eq. necessT!!34: R_s >= A g'eq / ln(e^{A gamma}(JA + M)/M), for every quantization policy."""
    g = necessary_packet_size(A, J, M, gamma)
    value = 0.0 if M == 0 else g.value / (gamma + exact.log((J * A + M) / M) / A) if A > 0 else g.value / (gamma + J / M)
    return Bound(name="necessary R_s (any policy)", equation="necessT!!34", value=value, unit="bit/s", conditions=g.conditions)


def data_rate_real(A: float) -> Bound:
    """The data-rate theorem's baseline for a real mode of eigenvalue `A`: R_c >= A/ln 2."""
    return Bound(name="data-rate theorem", equation="A/ln2", value=A / LN2, unit="bit/s")


def data_rate_complex(re_a: float) -> Bound:
    """Theorem thm:necc-access-rate-HD: R_c >= 2 Re(A)/ln 2, for a complex mode of real part `re_a`."""
    return Bound(name="data-rate theorem (complex)", equation="2ReA/ln2", value=2 * re_a / LN2, unit="bit/s")


# --- complex modes (Section V) ---------------------------------------------------------------

def zeta_for(im_a: float, b: float, gamma: float, g: int, lam: int) -> float:
    """zeta = 1 - cos(Im(A) |t_s - q|) at the decoder's worst |t_s - q| = b gamma/2^{g - lam}
    (eq. Quntrulesuff1C), capped where the cosine stops decreasing."""
    angle = min(abs(im_a) * b * gamma / 2 ** (g - lam), math.pi)
    return 1.0 - exact.cos(angle)


def complex_rho0_floor(re_a: float, J: float, M: float, gamma: float, lam: int, zeta: float) -> float:
    """Eq. loweboundonrho012: the smallest rho0 the complex design admits."""
    return (M / J) * growth(re_a, gamma) + exact.exp(re_a * gamma) * (
        2 * exact.sin(math.pi / 2 ** (lam + 1)) + math.sqrt(2 * zeta))


def smallest_phase_bits(re_a: float, J: float, M: float, rho0: float, gamma: float, most: int = 30) -> int | None:
    """The smallest integer lambda for which eq. loweboundonrho012 can hold (zeta -> 0)."""
    for lam in range(1, most + 1):
        if rho0 > complex_rho0_floor(re_a, J, M, gamma, lam, 0.0):
            return lam
    return None


def packet_size_complex(re_a: float, J: float, M: float, rho0: float, b: float, gamma: float,
                        lam: int, zeta: float) -> Bound:
    """Eq. SufiHDpacket: g_bar = max{0, lam + log2(Re(A) b gamma / ln(num/den))}."""
    numerator = 1 + exact.exp(-re_a * gamma) * (rho0 - (M / J) * growth(re_a, gamma))
    denominator = 2 * exact.sin(math.pi / 2 ** (lam + 1)) + 1 + math.sqrt(2 * zeta)
    floor = complex_rho0_floor(re_a, J, M, gamma, lam, zeta)
    chi = (M / J) * growth(re_a, gamma)  # the smallest chi eq. GG22 admits
    chi_p = math.sqrt(2 * zeta) * exact.exp(re_a * gamma)  # the smallest chi'
    arg = (1 - chi - chi_p) / (2 * exact.exp(re_a * gamma))
    gg33 = 0 < chi + chi_p < 1 and 0 < arg <= 1 and lam > exact.log2(math.pi / exact.asin(arg)) - 1
    conditions = (
        Condition(f"rho0 >= {floor:.6g} ({cite('loweboundonrho012')})", rho0 >= floor),
        Condition(f"0 < chi + chi' < 1 and lambda above {cite('GG33')}", gg33),
        Condition("b > 1", b > 1),
    )
    if numerator <= denominator:
        value = math.inf
    else:
        tolerance = exact.log(numerator / denominator)
        value = lam if re_a == 0 else max(0.0, lam + exact.log2(re_a * b * gamma / tolerance))
    return Bound(name="sufficient packet size (complex)", equation="SufiHDpacket", value=value, unit="bit", conditions=conditions)


def packet_size_complex_integer(re_a: float, im_a: float, J: float, M: float, rho0: float, b: float,
                                gamma: float, lam: int, most: int = 62) -> Bound:
    """The smallest whole g >= lam meeting eq. SufiHDpacket with zeta taken at that g.

    g = lam is a phase-only packet, decoded with q = t_c (ncs.scheme.coding.decode_complex): then
    |t_s - q| = t_c - t_s <= gamma <= b gamma/2^(g - lam), the bound eq. Quntrulesuff1C gives and
    zeta_for takes at g = lam, so the proof of Theorem thm:suf-cond-complex goes through as for
    g > lam; eq. SufiHDpacket's g_bar may well be below lam (the paper's encoder sends lam bits)."""
    last = packet_size_complex(re_a, J, M, rho0, b, gamma, lam, zeta_for(im_a, b, gamma, most, lam))
    for g in range(lam, most + 1):
        bound = packet_size_complex(re_a, J, M, rho0, b, gamma, lam, zeta_for(im_a, b, gamma, g, lam))
        if bound.valid and g >= bound.value:
            return Bound(name="sufficient packet size (complex, integer)", equation="SufiHDpacket", value=float(g), unit="bit",
                         conditions=bound.conditions)
    return Bound(name="sufficient packet size (complex, integer)", equation="SufiHDpacket", value=math.inf, unit="bit",
                 conditions=(*last.conditions, Condition(f"some g <= {most} meets the bound", False)))


def sufficient_rate_complex(re_a: float, J: float, M: float, rho0: float, g: float) -> Bound:
    """Eq. inftranratecomplex: R_s <= Re(A) g_bar / ln((J Re A + M)/(rho0 J Re A + M))."""
    rate = trigger_rate_upper(re_a, J, M, rho0).value
    return Bound(name="sufficient R_s (complex)", equation="inftranratecomplex", value=rate * g, unit="bit/s",
                 conditions=(Condition("0 < rho0 < 1", 0 < rho0 < 1),))
