"""The no-timing scheme's packet: the sign of z(t_s), then how many tolerance cells t_s lies past
the first cell it can lie in, in an Exp-Golomb code. Its size depends on the time since the
previous packet, never on the run's length (docs/no-timing.md, sections 3-5).

* The decoder's estimate is that of eq. ctrlapp1, zbar = sign J e^{A (t_c - q)}; the proof of
  Lemma lemmasu gives |z(t_c+)| <= rho0 J for every delay <= gamma and every |w| <= M iff
  ln(1 - eta)/A <= t_s - q <= ln(1 + eta)/A (eq. nt-tol): q may be early by ln(1 + eta)/A and
  late by -ln(1 - eta)/A, a window of width w = ln((1 + eta)/(1 - eta))/A (eq. nt-w).
* The time axis is cut into cells [m w, (m + 1) w); a t_s in cell m is decoded
  q = m w - ln(1 - eta)/A, inside the window for every t_s of the cell, and no set of times one
  q serves is longer than w.
* Both ends remember `next`, the first cell the next t_s can lie in (0 before the first
  packet; after a packet in cell m, m + floor(tau/w), since the next event is at least tau of
  Lemma le:mine later). The packet carries m - next + 1 >= 1 in the Exp-Golomb code of order
  k = floor(log2(tau/w)) (the cells in tau, Lemma le:mine's own scale of the time between events),
  and the decoder finds m from the bits and its memory alone: it never looks at a reception time.
  A t_s before `next` (Lemma le:mine's hypothesis broken: a packet lost, |z(t_c+)| above rho0 J)
  is sent exactly all the same, as the code of 0 and then that of next - m - 1, so that nothing
  the channel did makes the two ends disagree about the cells.
* With the recovery packet (the default; ncs.scheme.recovery.CellRecovery, docs/no-timing.md
  section 8) the code of 0 is an escape: a 1 after it flags a recovery packet (s mod D and the
  magnitude cell of |z_s|/J, as a real mode's), a 0 a cell before `next`. After a recovery packet
  sent at tick s both ends remember cell(s dt) + skip.

The cells are a hair narrower than w (MARGIN on each side) so that a t_s on a cell's edge stays
inside the window after roundoff.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ncs.numeric import exact
from ncs.scheme import coding, theory

EQ_TOL = "nt-tol"  # docs/no-timing.md's labels
EQ_RATE = "nt-rate"
MARGIN = 1e-9  # the fraction of each side of the window the cells leave unused, against roundoff
MOST_STEPS = 64  # the packet sizes' steps the rate bound looks at (2^64 cells: longer than any run)


@dataclass(frozen=True)
class Cells:
    """The cells of one mode: their width, where in a cell q lies, and how many a packet skips."""

    width: float  # s: early + late, math.inf when every t_s is close enough (A = 0)
    early: float  # s: how much earlier than t_s q may be, ln(1 + eta)/A less the margin
    late: float  # s: how much later than t_s q may be, -ln(1 - eta)/A less the margin
    skip: int  # cells a packet's successor lies past its own at least: floor(tau/width)
    order: int  # k of the Exp-Golomb code: floor(log2(tau/width)), 0 when tau < 2 width
    # the bit between the escape and the count of a cell before the memory: "0" beside the recovery
    # packet, whose flag is the escape then "1" (ncs.scheme.recovery.CellRecovery); "" without it
    behind: str = ""

    @property
    def escape(self) -> str:
        """The Exp-Golomb code of 0, which no cell at or after the memory is sent as."""
        return coding.exp_golomb(0, self.order)

    def cell(self, t_s: float) -> int:
        """The m with m w <= t_s < (m + 1) w, as the products in floating point say it."""
        m = math.floor(t_s / self.width)
        if t_s < m * self.width:
            m -= 1
        elif t_s >= (m + 1) * self.width:
            m += 1
        return m

    def encode(self, z_s: float, t_s: float, memory: int) -> str:
        """The sign bit (0 for z >= 0), then m - memory + 1, Exp-Golomb coded; a cell before `memory`
        (Lemma le:mine's hypothesis broken) as 0, `behind`, then memory - m - 1."""
        sign = "0" if z_s >= 0 else "1"
        if math.isinf(self.width):
            return sign
        ahead = self.cell(t_s) - memory
        if ahead >= 0:
            return sign + coding.exp_golomb(ahead + 1, self.order)
        return sign + self.escape + self.behind + coding.exp_golomb(-ahead - 1, self.order)

    def decode(self, packet: str, memory: int) -> tuple[float, float, int]:
        """(sign of z(t_s), q(t_s), the cell m) from the bits and the memory alone."""
        sign = -1.0 if packet[0] == "1" else 1.0
        if math.isinf(self.width):
            return sign, 0.0, 0
        n, rest = coding.read_exp_golomb(packet[1:], self.order)
        if n == 0:
            if not rest.startswith(self.behind):
                raise ValueError(f"packet {packet!r}: a recovery packet's flag, not a cell's count")
            back, rest = coding.read_exp_golomb(rest[len(self.behind):], self.order)
        if rest:
            raise ValueError(f"packet {packet!r}: {len(rest)} bits after its cell count")
        m = memory + n - 1 if n else memory - back - 1
        return sign, m * self.width + self.late, m

    def remember(self, packet: str, memory: int) -> int:
        """The memory after a packet: the first cell its successor can lie in."""
        return memory if math.isinf(self.width) else self.decode(packet, memory)[2] + self.skip

    def shortest(self) -> int:
        """The shortest packet: the sign, and the code of 1 (k + 1 bits) unless one cell holds every t_s."""
        return 1 if math.isinf(self.width) else 2 + self.order

    def longest(self, horizon: float) -> int:
        """The longest packet of a run of `horizon` s while Lemma le:mine holds: its cell count
        N = m - next + 1 is at most floor(T/w) + 2 - skip for T the time since the packet before
        (eq. nt-rate's count; the first packet's, from next = 0, is at most floor(t_s/w) + 1), and
        T <= horizon; the sign and the code of that N (Exp-Golomb lengths grow with N)."""
        if math.isinf(self.width):
            return 1
        return 1 + len(coding.exp_golomb(max(1, math.floor(horizon / self.width) + 2), self.order))


def cells_for(A: float, J: float, M: float, rho0: float, gamma: float) -> Cells | None:
    """Eqs. nt-tol and nt-w for the mode; None when eta <= 0 (J too small for rho0: no cell will do)."""
    e = theory.eta(A, J, M, rho0, gamma)
    if not e > 0:
        return None
    tau = theory.inter_event_lower(A, J, M, rho0).value
    if A == 0:
        return Cells(math.inf, math.inf, math.inf, 0, 0)
    early = exact.log1p(e) / A * (1 - MARGIN)
    late = -exact.log1p(-e) / A * (1 - MARGIN)
    width = early + late
    skip = math.floor(tau * (1 - MARGIN) / width) if math.isfinite(tau) else 0
    return Cells(width, early, late, skip, skip.bit_length() - 1 if skip > 1 else 0)


def rate_bound(cells: Cells, tau: float) -> float:
    """Eq. nt-rate: sup over inter-event times T >= tau of the largest packet sent T after its
    predecessor, over T. It codes N = m - next + 1 <= floor(T/w) + 2 - skip, in 2j + 1 + k bits for
    (2^j - 1) 2^k <= N < (2^(j+1) - 1) 2^k, so the sup is taken at the left end of a step:
    max over j of (2 + k + 2j)/max(tau, ((2^j - 1) 2^k - 2 + skip) w)."""
    if math.isinf(cells.width):
        return 1 / tau
    k = cells.order
    return max((2 + k + 2 * j) / max(tau, (((2**j - 1) << k) - 2 + cells.skip) * cells.width)
               for j in range(MOST_STEPS))


def bounds(A: float, J: float, M: float, rho0: float, gamma: float) -> list[theory.Bound]:
    """The cell width (nt-w) and the rate bound (nt-rate), with their conditions."""
    cells = cells_for(A, J, M, rho0, gamma)
    tau = theory.inter_event_lower(A, J, M, rho0).value
    conditions = (theory.Condition("0 < rho0 < 1", 0 < rho0 < 1),
                  theory.Condition(f"J > M (e^(A gamma) - 1)/(A rho0) = {theory.j_lower_bound(A, M, rho0, gamma):.6g}",
                                   cells is not None))
    width = math.inf if cells is None else cells.width
    rate = math.inf if cells is None else rate_bound(cells, tau)
    return [theory.Bound(name="no-timing cell width", equation="nt-w", value=width, unit="s", conditions=conditions,
                         note=f"no horizon: a packet counts cells since the previous one (Exp-Golomb, order {cells.order})"
                         if cells is not None else ""),
            theory.Bound(name="no-timing sufficient R_s", equation=EQ_RATE, value=rate, unit="bit/s",
                         conditions=conditions)]
