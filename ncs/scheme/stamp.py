"""The whole-run stamp's packet ("no-timing-stamp"): the sign of z(t_s), then t_s as a time stamp on the run's clock.

Same trigger |z| = J and the same channel as the paper's scheme, but the decoder never uses the
reception time t_c to learn t_s: the packet carries what it must know about t_s in bits, a stamp
against the clock both ends share. The derivation is docs/no-timing.md; in short:

* The decoder's estimate is that of eq. ctrlapp1, zbar = sign J e^{A (t_c - q)}; the proof of
  Lemma lemmasu gives |z(t_c+)| <= rho0 J for every delay <= gamma iff |t_s - q| <= eps with
  eps = ln(1 + eta)/A (`theory.timing_tolerance`).
* Without t_c, nothing narrower than the run's horizon [0, H) is known about t_s: Lemma le:mine
  bounds the time between events from below, nothing bounds it from above. A stamp of h bits
  cuts [0, H) into 2^h equal cells and decodes the centre, so |t_s - q| <= H/2^(h+1); no code of
  h bits does better, since 2^h sets of diameter 2 eps must cover [0, H). So
  h = max{0, ceil(log2(H/(2 eps)))} and g = 1 + h (eq. nt-g of docs/no-timing.md).
* The paper's timing code needs 1 + ceil(log2(b gamma/eps)) bits for the same eps (eq.
  efkfek!!!45hgree): timing saves about log2(H/(2 b gamma)) bits per packet.
"""

from __future__ import annotations

import math

from ncs.numeric import exact
from ncs.scheme import theory

EQ_G = "nt-g"  # docs/no-timing.md's labels
EQ_RATE = "nt-rate"


def encode(z_s: float, t_s: float, g: int, horizon: float) -> str:
    """The sign bit (0 for z >= 0), then the cell of t_s among 2^(g-1) equal cells of [0, H)."""
    if g < 1:
        raise ValueError(f"a packet has at least the sign bit (g = {g})")
    bits = g - 1
    cells = 1 << bits
    cell = min(max(int(t_s / horizon * cells), 0), cells - 1)
    return ("0" if z_s >= 0 else "1") + (format(cell, f"0{bits}b") if bits else "")


def decode(packet: str, horizon: float) -> tuple[float, float]:
    """(sign of z(t_s), q(t_s)): the centre of the stamp's cell, from the bits alone."""
    sign = -1.0 if packet[0] == "1" else 1.0
    cells = 1 << (len(packet) - 1)
    cell = int(packet[1:], 2) if len(packet) > 1 else 0
    return sign, (cell + 0.5) * horizon / cells


def resolution(g: int, horizon: float) -> float:
    """|t_s - q| <= H/2^g of a g-bit packet (g - 1 stamp bits, centre decoded)."""
    return horizon / 2**g


def packet_size(A: float, J: float, M: float, rho0: float, gamma: float, horizon: float) -> theory.Bound:
    """Eq. nt-g: g = 1 + max{0, ceil(log2(H/(2 eps)))}, eps = ln(1 + eta)/A (Lemma lemmasu)."""
    eps = theory.timing_tolerance(A, J, M, rho0, gamma)
    if eps == 0:
        value = math.inf  # eta <= 0: no stamp is fine enough (J too small for rho0)
    elif math.isinf(eps) or horizon <= 2 * eps:
        value = 1.0  # the centre of the horizon is close enough: the sign bit alone
    else:
        value = 1.0 + max(0, math.ceil(exact.log2(horizon / (2 * eps))))
    return theory.Bound(
        name="no-timing packet size (sign + stamp)", equation=EQ_G, value=value, unit="bit",
        conditions=(theory.Condition("0 < rho0 < 1", 0 < rho0 < 1),
                    theory.Condition(f"J > M (e^(A gamma) - 1)/(A rho0) = {theory.j_lower_bound(A, M, rho0, gamma):.6g}",
                                     J > theory.j_lower_bound(A, M, rho0, gamma))),
        note=f"stamp on the run's clock over H = {horizon:g} s")


def sufficient_rate(A: float, J: float, M: float, rho0: float, g: int) -> theory.Bound:
    """Eq. nt-rate: R_s <= g / tau, the triggering-rate bound (uppertrig1234) times eq. nt-g."""
    rate = theory.trigger_rate_upper(A, J, M, rho0).value
    return theory.Bound(name="no-timing sufficient R_s", equation=EQ_RATE, value=rate * g, unit="bit/s",
                        conditions=(theory.Condition("0 < rho0 < 1", 0 < rho0 < 1),))
