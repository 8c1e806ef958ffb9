"""Encoder and decoder of the paper (Algorithms 1 and 2, as meant), pure and bit-exact.

A packet is a string of '0'/'1' characters; its length is g. For a real mode:

* bit 1 is the sign of z(t_s) (0 for z >= 0);
* bit 2 is the parity of i = floor(t_s/(b gamma)), the interval [i b gamma, (i+1) b gamma) holding t_s;
* bits 3..g bisect that interval (2^(g-2) equal cells, most significant bit first).

The decoder knows t_s is in [t_c - gamma, t_c]; since b > 1 that window meets at most two
intervals, of different parity, and bit 2 picks one. It returns q = the centre of the cell, so
|t_s - q| <= b gamma / 2^(g-1) (eq. Quntrulesuff1). With g = 1 only the sign is sent.

One integer interval index drives both the parity bit and the bisection: the cell is computed
as an integer from the same quotient t_s/(b gamma) whose floor gave i, so the two can never
disagree at an interval boundary (as they do when each is recomputed in floating point). The
decoder chooses the interval of the right parity nearest to the window's centre, which needs
no floor of t_c - gamma and is unambiguous by a margin of (b - 1) gamma.

A complex mode spends its first `phase_bits` bits on the phase of z(t_s) (2^lambda equal sectors,
sector centres decoded) and the rest on the timing exactly as above (Section V); with no bit
left (g = lambda) the decoder takes q = t_c, |t_s - q| <= gamma.
"""

from __future__ import annotations

import math

from ncs.numeric import exact


def encode_timing(t_s: float, bits: int, b: float, gamma: float) -> str:
    """The timing part of a packet: parity of the interval index, then `bits - 1` bisection bits."""
    if bits <= 0:
        return ""
    width = b * gamma
    quotient = t_s / width
    i = math.floor(quotient)
    cells = 1 << (bits - 1)
    cell = min(int((quotient - i) * cells), cells - 1)
    return str(i & 1) + (format(cell, f"0{bits - 1}b") if bits > 1 else "")


def decode_timing(code: str, t_c: float, b: float, gamma: float) -> float:
    """q(t_s) from the timing bits and the reception time alone (Algorithm 2, as meant)."""
    width = b * gamma
    parity = int(code[0])
    # the interval of this parity whose centre is nearest the window centre t_c - gamma/2
    centre_index = (t_c - gamma / 2) / width - 0.5
    i = parity + 2 * round((centre_index - parity) / 2)
    cells = 1 << (len(code) - 1)
    cell = int(code[1:], 2) if len(code) > 1 else 0
    return (i + (cell + 0.5) / cells) * width


def encode_real(z_s: float, t_s: float, g: int, b: float, gamma: float) -> str:
    """Algorithm 1: the g-bit packet for a real mode that triggered with z(t_s) at time t_s."""
    if g < 1:
        raise ValueError(f"a packet has at least the sign bit (g = {g})")
    return ("0" if z_s >= 0 else "1") + encode_timing(t_s, g - 1, b, gamma)


def decode_real(packet: str, t_c: float, b: float, gamma: float) -> tuple[float, float | None]:
    """Algorithm 2: (sign of z(t_s), q(t_s)); q is None for a sign-only packet (g = 1)."""
    sign = -1.0 if packet[0] == "1" else 1.0
    if len(packet) == 1:
        return sign, None
    return sign, decode_timing(packet[1:], t_c, b, gamma)


def timing_error_bound(g: int, b: float, gamma: float, header_bits: int = 1) -> float:
    """|t_s - q| <= b gamma / 2^(g - header_bits) (eqs. Quntrulesuff1, Quntrulesuff1C)."""
    return b * gamma / 2 ** (g - header_bits)


def encode_phase(phase: float, phase_bits: int) -> str:
    """The sector of the phase (radians) among 2^lambda equal sectors, sector 0 starting at 0."""
    sectors = 1 << phase_bits
    turn = (phase / (2 * math.pi)) % 1.0
    sector = min(int(turn * sectors), sectors - 1)
    return format(sector, f"0{phase_bits}b")


def decode_phase(code: str) -> float:
    """The centre of the sector, so the phase error is at most pi/2^lambda."""
    sectors = 1 << len(code)
    return 2 * math.pi * (int(code, 2) + 0.5) / sectors


def encode_complex(z_s: complex, t_s: float, g: int, phase_bits: int, b: float, gamma: float) -> str:
    """Section V: lambda phase bits, then g - lambda timing bits (none when g = lambda)."""
    if g < phase_bits:
        raise ValueError(f"a complex packet needs g >= lambda (g = {g}, lambda = {phase_bits})")
    phase = exact.atan2(z_s.imag, z_s.real)
    return encode_phase(phase, phase_bits) + encode_timing(t_s, g - phase_bits, b, gamma)


def decode_complex(packet: str, phase_bits: int, t_c: float, b: float, gamma: float) -> tuple[float, float]:
    """(decoded phase, q(t_s)) of a complex packet; q = t_c for a phase-only packet (g = lambda),
    where |t_s - q| = t_c - t_s <= gamma < b gamma = b gamma/2^(g - lambda): eq. Quntrulesuff1C at
    g = lambda, so the proof of Theorem thm:suf-cond-complex holds as for g > lambda (the complex
    analogue of the real sign-only packet, Remark ramrk3445)."""
    timing = packet[phase_bits:]
    return decode_phase(packet[:phase_bits]), decode_timing(timing, t_c, b, gamma) if timing else t_c


def elias_gamma(n: int) -> str:
    """Elias' gamma code of a whole number n >= 1: floor(log2 n) zeros, then n in binary
    (2 floor(log2 n) + 1 bits). Prefix-free: a reader knows where the code word ends."""
    if n < 1:
        raise ValueError(f"Elias' gamma code is for whole numbers n >= 1 (n = {n})")
    binary = format(n, "b")
    return "0" * (len(binary) - 1) + binary


def read_elias_gamma(code: str) -> tuple[int, str]:
    """(n, the bits after its code word) from a string that starts with an Elias gamma code word."""
    zeros = len(code) - len(code.lstrip("0"))
    if len(code) < 2 * zeros + 1:
        raise ValueError(f"{code!r} does not start with a whole Elias gamma code word")
    return int(code[zeros:2 * zeros + 1], 2), code[2 * zeros + 1:]



def exp_golomb(n: int, k: int) -> str:
    """The Exp-Golomb code of order k of a whole number n >= 0: Elias' gamma code of
    floor(n/2^k) + 1, then the k low bits of n (2 floor(log2(floor(n/2^k) + 1)) + 1 + k bits).
    Prefix-free, as gamma is."""
    if n < 0:
        raise ValueError(f"the Exp-Golomb code is for whole numbers n >= 0 (n = {n})")
    return elias_gamma((n >> k) + 1) + (format(n & ((1 << k) - 1), f"0{k}b") if k else "")


def read_exp_golomb(code: str, k: int) -> tuple[int, str]:
    """(n, the bits after its code word) from a string that starts with an order-k Exp-Golomb code word."""
    high, rest = read_elias_gamma(code)
    if len(rest) < k:
        raise ValueError(f"{code!r} does not start with a whole Exp-Golomb code word of order {k}")
    return ((high - 1) << k) | (int(rest[:k], 2) if k else 0), rest[k:]
