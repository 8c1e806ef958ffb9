"""The recovery packet: after a give-up, a packet that tells the controller how far z has gone
(docs/channel.md, "Recovery").

A packet lost leaves z growing while the sensor waits D + 1 ticks for its acknowledgement
(ncs.scheme.acks). The paper's packet then cannot bring it back: its jump has the fixed magnitude
J e^{A (t_c - q)}, which past the point of no return (ncs.scheme.no_return) removes less than z
grows. The first packet a real mode sends after a give-up is therefore a recovery packet:

* t_s is the tick it leaves at, s (not a located crossing), and z_s = z(s dt), |z_s| >= J;
* bit 1 is the sign of z_s (0 for z_s >= 0), as in the paper's packet;
* the next w = ceil(log2 D) bits are s mod D: the controller receives it at tick c with
  1 <= c - s <= D while delays hold, D consecutive ticks, so it finds s, and Delta = t_c - t_s =
  (c - s) dt, exactly;
* then the Elias gamma code (prefix-free) of k + 1, k = floor((|z_s|/J - 1) / (2 eta)):
  2 floor(log2(k + 1)) + 1 bits, with eta = (rho0 - (M/(J A)) (e^{A gamma} - 1)) / e^{A gamma}, the
  margin of eq. efkfek!!!45hgree (eta > 0 is the design's condition on J);
* zeros after the code up to g + 1 bits when it is shorter: the channel delivers packets whole, so the
  controller sees a packet's length, and one longer than g is a recovery packet. That is the flag:
  a packet of the paper's g bits is read as before, so a run without give-ups sends and decodes
  exactly what it did without recovery.

The controller jumps by zbar = sign J (1 + (2k + 1) eta) e^{A Delta}. Proof that |z(t_c+)| <= rho0 J:
|z_s|/J lies in [1 + 2k eta, 1 + 2(k+1) eta), so | |z_s| - J (1 + (2k+1) eta) | <= eta J; with
z(t_c) = e^{A Delta} z_s + int_0^Delta e^{A (Delta - r)} w dr, |w| <= M and Delta <= gamma,
|z(t_c+)| = |z(t_c) - zbar| <= e^{A Delta} eta J + (M/A)(e^{A Delta} - 1)
<= e^{A gamma} eta J + (M/A)(e^{A gamma} - 1) = rho0 J.

A complex mode (Section V; `ComplexRecovery`) has no sign: its z_s = r e^{i phi} needs the phase
and the magnitude. Its recovery packet is s mod D (w bits, as above), the Elias gamma code of k + 1
for the magnitude cell r/J in [1 + 2k eta, 1 + 2(k+1) eta), then lambda'(k) bits of the phase (the
sector of phi among 2^lambda' equal ones, decoded at its centre phi^, as the paper's packet does),
with eta = eps/2 half of the real mode's margin eps = (rho0 - (M/(J Re A))(e^{Re A gamma} - 1)) /
e^{Re A gamma}, and lambda'(k) the smallest whole number >= lambda with

    pi 2^{-lambda'} (1 + 2(k+1) eta) <= eta.

The controller reads k first (the code is prefix-free), so it knows lambda'(k) before the phase
bits, and jumps by zbar = J (1 + (2k+1) eta) e^{i phi^} e^{lambda Delta} (lambda = Re A + i omega,
the mode's eigenvalue). Proof that |z(t_c+)| <= rho0 J: with r^ = J (1 + (2k+1) eta) and the phase
error w = phi - phi^, |w| <= pi/2^lambda',

    |z_s - r^ e^{i phi^}| <= |r e^{i phi} - r e^{i phi^}| + |r - r^| = r |1 - e^{i w}| + |r - r^|
                          <= r |w| + eta J < J (1 + 2(k+1) eta) pi 2^{-lambda'} + eta J <= 2 eta J = eps J,

using |1 - e^{i w}| = 2 sin(|w|/2) <= |w|; and z(t_c) = e^{lambda Delta} z_s + int_0^Delta
e^{lambda (Delta - u)} w(u) du with |e^{lambda Delta}| = e^{Re A Delta} and |w(u)| <= M, so

    |z(t_c+)| <= e^{Re A gamma} eps J + (M/Re A)(e^{Re A gamma} - 1) = rho0 J.

The phase's bits grow with the magnitude: a phase error w displaces r e^{i phi} by r |w|, so the
sector must shrink as r grows, lambda' ~ log2(2 pi r/(eps J)), as many bits again as the magnitude
cell's. The size is ceil(log2 D) + 2 floor(log2(k + 1)) + 1 + lambda'(k) (at least g + 1), ~ 3 log2 r/J.

The periodic baseline (ncs.scheme.periodic; `PeriodicRecovery`) tracks the ranges L_j of a fixed
recursion, L_{j+1} = e^{A T} L_j / 2^R + M (e^{A T} - 1)/A, which assumes every sample delivered:
its ranges do not widen after a loss, so z leaves them and every later sample overflows (measured
in docs/channel.md). Its recovery packet, sent at the sample j after a give-up, is the sign of z_j,
then the Elias gamma code of k + 1, k = floor(|z_j| / (2 delta)), delta = L_j / 2^R the quantizer's
half cell, zeros up to R + 1 bits. The controller knows j = floor(c / P) (a delivery within gamma
comes before the next sample) and so L_j, and jumps by zbar = sign (2k + 1) delta e^{A (t_c - jT)}.
|z_j - sign (2k + 1) delta| <= delta = L_j / 2^R, the error an ordinary sample in range leaves, so
after it |z_{j+1}| <= e^{A T} L_j / 2^R + M (e^{A T} - 1)/A = L_{j+1}: the fixed ranges hold again
from the next sample on, and no end needs to know more than the packet's length (the flag) to
follow them. Its size is 1 + 2 floor(log2(k + 1)) + 1 bits, k ~ |z_j| / (2 delta). A streak steps
the chain once per period, so the mean-square condition is p e^{2 A T} < 1 (as above, a = e^{A T}).

Its size: 1 + ceil(log2 D) + 2 floor(log2(k + 1)) + 1 bits (at least g + 1), k ~ (|z_s|/J - 1)/(2 eta):
it grows as 2 log2 of how far z went, never with the run's length.

The no-timing scheme (ncs.scheme.cells; `CellRecovery`, docs/no-timing.md section 8) has no one
packet size, so no length can flag a recovery packet. Its flag is in the code: after the sign bit,
the Exp-Golomb code of 0 (an escape: a cell at or after the memory `next` is sent as a count >= 1),
then a 1 for a recovery packet and a 0 for a cell before `next`. Then the real code's s mod D and
Elias gamma code of k + 1, nothing after (1 + |escape| + 1 + ceil(log2 D) + 2 floor(log2(k + 1)) + 1
bits). The code is prefix-free, so the decoder tells the three kinds of packet apart from the bits
alone; its jump is the real code's, and so is the proof above. After it both ends remember
cell(s dt) + skip, from the same bits and reception tick: |z(t_c+)| <= rho0 J, so Lemma le:mine puts
the next t_s at least tau after t_c > s dt, at least skip = floor(tau/w) cells past s dt's.

Mean square under independent loss p. A mode sends at |z| = J; each loss costs the D + 1 ticks to
its give-up, T = (D + 1) dt, at whose end the recovery packet leaves (|z| >= J then, past a short
streak), and the first delivered packet brings |z| to rho0 J or below. After n losses in a row
(probability (1 - p) p^n) |z_s| <= (J + M/A) e^{A T n}, and for a zero-mean disturbance independent
of the past E z_s^2 >= J^2 e^{2 A T n}. So E|z|^2 over a streak, sum_n (1 - p) p^n e^{2 A T n} times
constants, is finite iff

    p e^{2 A (D + 1) dt} < 1    (per unstable mode; Re A for a complex one),

the erasure-channel condition p a^2 < 1 (Sinopoli et al. 2004, Schenato et al. 2007) with a =
e^{A T} the growth over ncs's give-up period. Without recovery no p > 0 is enough: a streak long
enough to pass the point of no return has a probability above zero at every trigger.

Mean square under Gilbert-Elliott loss (ncs.network.loss.GilbertElliott: per packet, lost with
probability l_G = 1 - k in the good state, l_B = 1 - h in the bad one, then the state moves by
P = [[1 - p, p], [r, 1 - r]]). The chain steps once per packet, and with one channel mode only
that mode's packets step it, so a streak is a run of lost packets of the chain. Let u_n(s) be the
probability that the n packets after a delivery are all lost and the chain is in s at packet n + 1:
u_{n+1}(s') = sum_s u_n(s) l_s P(s, s'), the row vector u_{n+1} = u_n L P with L = diag(l_G, l_B),
and P(n losses in a row) = u_0 (L P)^n 1. The jump-linear second-moment recursion is then the
i.i.d. one with p^n replaced by u_0 (L P)^n 1: E|z|^2 over a streak is sum_n a^{2n} u_0 (L P)^n 1
times constants (a = e^{A T}, the same bounds on z_s), finite iff

    rho(L P) e^{2 A (D + 1) dt} < 1,    i.e.  rho(L P) < p*,

rho the spectral radius (exact when both states are visited, 0 < p, r; with p = 0 or r = 0 only the
states the chain reaches count, and the condition is sufficient). L P is 2 x 2 and nonnegative:
rho = (t + sqrt(t^2 - 4 d)) / 2, t = l_G (1 - p) + l_B (1 - r), d = l_G l_B (1 - p - r). Limits:
rows of P alike (p + r = 1: the state is drawn afresh per packet, P = 1 pi^T) make L P = l pi^T of
rank one, rho = pi^T l = the mean loss rate, and l_G = l_B = q gives rho = q rho(P) = q: both the
i.i.d. condition p e^{2 A (D + 1) dt} < 1. With k = 1 (no loss in G) rho = (1 - h)(1 - r): a streak
is a stay in B with every packet lost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ncs.numeric import exact
from ncs.scenario import GilbertLoss
from ncs.scheme import periodic, theory
from ncs.scheme.coding import decode_phase, elias_gamma, encode_phase, read_elias_gamma

LARGEST = 2.0**960  # the largest |z_s|/J a recovery packet tells: its jump stays a finite double


def loss_limit(A: float, D: int, dt: float) -> float:
    """p* = e^{-2 A (D + 1) dt}: the loop with recovery is bounded in mean square under independent
    loss p iff p < p* (module docstring)."""
    return exact.exp(-2 * A * (D + 1) * dt)


def gilbert_rate(loss: GilbertLoss) -> float:
    """rho(diag(1 - k, 1 - h) P): the Gilbert-Elliott chain's per-packet rate of loss streaks; the loop with
    recovery is bounded in mean square iff it is below `loss_limit` (module docstring)."""
    lost_g, lost_b = 1 - loss.k, 1 - loss.h
    trace = lost_g * (1 - loss.p) + lost_b * (1 - loss.r)
    det = lost_g * lost_b * (1 - loss.p - loss.r)
    return (trace + math.sqrt(max(trace * trace - 4 * det, 0.0))) / 2  # the discriminant is >= 0; max() for roundoff


@dataclass(frozen=True)
class Recovery:
    """A real mode's recovery code: the numbers both ends derive from the design."""

    A: float
    J: float
    eta: float  # the magnitude cell's half width over J
    D: int  # the channel's longest draw within gamma (ticks)
    dt: float
    g: int  # the paper's packet size: a recovery packet is longer

    @classmethod
    def of(cls, A: float, J: float, M: float, rho0: float, gamma: float, D: int, dt: float, g: int) -> Recovery:
        growth = exact.exp(A * gamma)
        eta = (rho0 - M / J * theory.growth(A, gamma)) / growth  # its finite limit on a marginal mode (A = 0)
        if not eta > 0:
            raise ValueError(f"no recovery code: rho0 - (M/(J A))(e^(A gamma) - 1) = {eta * growth:g} must be > 0")
        return cls(A, J, eta, D, dt, g)

    @property
    def tick_bits(self) -> int:
        return math.ceil(math.log2(self.D)) if self.D > 1 else 0

    def cell(self, z_s: complex | float) -> int:
        """k: |z_s|/J in [1 + 2k eta, 1 + 2(k+1) eta); a |z_s| past LARGEST J, or not finite (a run far
        gone), is sent as LARGEST J."""
        ratio = (abs(z_s) if isinstance(z_s, float) else exact.modulus(z_s)) / self.J
        return max(0, math.floor(((ratio if ratio < LARGEST else LARGEST) - 1) / (2 * self.eta)))

    def size(self, z_s: complex | float) -> int:
        """The recovery packet's bits for z_s (module docstring)."""
        return max(self.g + 1, self._told_size(z_s))

    def _told_size(self, z_s: complex | float) -> int:
        """The bits of `_told`: sign, s mod D and the magnitude cell's code, before any padding."""
        return 1 + self.tick_bits + 2 * int(math.log2(self.cell(z_s) + 1)) + 1

    def _ticks(self, tick: int) -> str:
        """s mod D in tick_bits bits."""
        return format(tick % self.D, f"0{self.tick_bits}b") if self.tick_bits else ""

    def _told(self, z_s: complex | float, tick: int) -> str:
        """What the packet tells: the sign of z_s, s mod D, then the Elias gamma code of its magnitude cell + 1."""
        return ("1" if z_s.real < 0 else "0") + self._ticks(tick) + elias_gamma(self.cell(z_s) + 1)

    def encode(self, z_s: complex | float, tick: int) -> str:
        """The recovery packet for z_s = z(tick dt) (module docstring): sign, s mod D, the magnitude cell,
        zeros up to g + 1 bits (its length is the flag)."""
        return self._told(z_s, tick).ljust(self.g + 1, "0")

    def is_recovery(self, bits: str) -> bool:
        """A packet longer than the paper's g bits is a recovery packet (the flag is its length)."""
        return len(bits) > self.g

    def sent_tick(self, bits: str, tick: int) -> int:
        """s: the tick in [tick - D, tick - 1] with s mod D as the packet says."""
        return self._sent(bits, tick)

    def _sent(self, bits: str, tick: int) -> int:
        """`sent_tick` of the real code's layout (sign, s mod D), which a subclass's layout reads through."""
        residue = int(bits[1:1 + self.tick_bits], 2) if self.tick_bits else 0
        first = tick - self.D
        return first + (residue - first) % self.D

    def zbar(self, bits: str, tick: int) -> complex | float:
        """sign J (1 + (2k + 1) eta) e^{A (t_c - t_s)}, t_c = tick dt, t_s = s dt."""
        k = read_elias_gamma(bits[1 + self.tick_bits:])[0] - 1
        sign = -1.0 if bits[0] == "1" else 1.0
        return sign * self.J * (1 + (2 * k + 1) * self.eta) * exact.exp(self.A * (tick - self._sent(bits, tick)) * self.dt)


@dataclass(frozen=True)
class CellRecovery(Recovery):
    """The no-timing scheme's recovery code (ncs.scheme.cells, docs/no-timing.md section 8): the real
    code's sign, s mod D and magnitude cell, with a flag in the code after the sign bit in place of a
    length (a no-timing packet has no one size). `flag` is the cells' escape (the Exp-Golomb code of
    0, which no packet of a cell at or after the memory starts with) then a 1, where a cell before the
    memory has a 0; "" when one cell holds every t_s (a 1-bit packet), where any longer packet recovers."""

    flag: str = ""

    @classmethod
    def of_cells(cls, real: Recovery, flag: str) -> CellRecovery:
        """The real code `real` of the mode (`Recovery.of`), flagged by `flag` after the sign bit."""
        return cls(real.A, real.J, real.eta, real.D, real.dt, real.g, flag=flag)

    def size(self, z_s: complex | float) -> int:
        return len(self.flag) + self._told_size(z_s)

    def encode(self, z_s: complex | float, tick: int) -> str:
        """The sign, the flag, s mod D, the magnitude cell's code: no padding, no bit after it."""
        told = self._told(z_s, tick)
        return told[0] + self.flag + told[1:]

    def is_recovery(self, bits: str) -> bool:
        """The flag follows the sign bit (read from the bits alone: the code is prefix-free)."""
        return len(bits) > 1 and bits.startswith(self.flag, 1)

    def _unflagged(self, bits: str) -> str:
        """The real code's packet: the bits without the flag."""
        return bits[0] + bits[1 + len(self.flag):]

    def sent_tick(self, bits: str, tick: int) -> int:
        return self._sent(self._unflagged(bits), tick)

    def zbar(self, bits: str, tick: int) -> complex | float:
        return super().zbar(self._unflagged(bits), tick)


@dataclass(frozen=True)
class ComplexRecovery(Recovery):
    """A complex mode's recovery code (module docstring): s mod D, the magnitude cell, then as many
    phase bits as that magnitude needs; `eta` is half the real code's, the other half goes to the phase."""

    omega: float = 0.0  # Im(lambda): the mode's eigenvalue is A + i omega
    phase_floor: int = 1  # lambda: the paper's phase bits, the fewest a recovery packet sends

    @classmethod
    def of_complex(cls, eigenvalue: complex, J: float, M: float, rho0: float, gamma: float, D: int, dt: float,
                   g: int, phase_bits: int) -> ComplexRecovery:
        real = Recovery.of(eigenvalue.real, J, M, rho0, gamma, D, dt, g)
        return cls(real.A, J, real.eta / 2, D, dt, g, omega=eigenvalue.imag, phase_floor=phase_bits)

    def phase_bits(self, k: int) -> int:
        """lambda'(k): the fewest phase bits, at least lambda, with pi 2^-lambda' (1 + 2(k+1) eta) <= eta."""
        widest = 1 + 2 * (k + 1) * self.eta
        return max(self.phase_floor, math.ceil(math.log2(math.pi * widest / self.eta)))

    def size(self, z_s: complex | float) -> int:
        k = self.cell(z_s)
        return max(self.g + 1, self.tick_bits + 2 * int(math.log2(k + 1)) + 1 + self.phase_bits(k))

    def encode(self, z_s: complex | float, tick: int) -> str:
        z = complex(z_s)
        k = self.cell(z)
        bits = self._ticks(tick) + elias_gamma(k + 1) + encode_phase(exact.atan2(z.imag, z.real), self.phase_bits(k))
        return bits.ljust(self.g + 1, "0")

    def sent_tick(self, bits: str, tick: int) -> int:
        return super().sent_tick("0" + bits, tick)  # the real code's s follows its sign bit

    def zbar(self, bits: str, tick: int) -> complex:
        """J (1 + (2k + 1) eta) e^{i phi^} e^{lambda (t_c - t_s)}, t_c = tick dt, t_s = s dt."""
        k, rest = read_elias_gamma(bits[self.tick_bits:])
        k -= 1
        phase = decode_phase(rest[:self.phase_bits(k)])
        delta = (tick - self.sent_tick(bits, tick)) * self.dt
        return self.J * (1 + (2 * k + 1) * self.eta) * exact.cexp(1j * phase) * exact.cexp(complex(self.A, self.omega) * delta)


@dataclass(frozen=True)
class PeriodicRecovery:
    """The periodic baseline's recovery code (module docstring): sign and the cell of |z_j| among
    cells of the quantizer's width at sample j, so a delivered one leaves the error an in-range sample does."""

    quantizer: periodic.Quantizer
    period: int  # ticks between samples (P)
    dt: float
    g: int  # R: a recovery packet is longer

    def _half_cell(self, j: int) -> float:
        """delta = L_j / 2^R."""
        return self.quantizer.range(j) / (1 << self.quantizer.R)

    def cell(self, z_s: complex | float, tick: int) -> int:
        """k = floor(|z_j| / (2 delta)); a |z_j| past LARGEST delta, or not finite, is sent as LARGEST delta."""
        ratio = abs(z_s.real) / (2 * self._half_cell(tick // self.period))
        return math.floor(ratio if ratio < LARGEST else LARGEST)

    def size(self, z_s: complex | float, tick: int = 0) -> int:
        """The recovery packet's bits for z_s at the sample of `tick` (module docstring)."""
        return max(self.g + 1, 1 + 2 * int(math.log2(self.cell(z_s, tick) + 1)) + 1)

    def encode(self, z_s: complex | float, tick: int) -> str:
        bits = ("1" if z_s.real < 0 else "0") + elias_gamma(self.cell(z_s, tick) + 1)
        return bits.ljust(self.g + 1, "0")

    def is_recovery(self, bits: str) -> bool:
        """A packet longer than the quantizer's R bits is a recovery packet (the flag is its length)."""
        return len(bits) > self.g

    def sent_tick(self, bits: str, tick: int) -> int:
        """jP: the last sample's tick (a delivery within gamma comes before the next sample)."""
        return tick - tick % self.period

    def zbar(self, bits: str, tick: int) -> float:
        """sign (2k + 1) delta e^{A (t_c - jT)}."""
        k = read_elias_gamma(bits[1:])[0] - 1
        sign = -1.0 if bits[0] == "1" else 1.0
        centre = (2 * k + 1) * self._half_cell(tick // self.period)
        return sign * centre * exact.exp(self.quantizer.A * (tick % self.period) * self.dt)
