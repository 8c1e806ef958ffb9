"""Encoder/decoder (Algorithms 1-2 as meant): the decoded time is within b gamma / 2^(g-1)."""

from __future__ import annotations

import math

from hypothesis import assume, example, given
from hypothesis import strategies as st

from ncs.scheme import coding

# a relative allowance for the rounding of q itself (a few ulps), never for a wrong interval
ULPS = 1e-12


def within_bound(t_s: float, t_c: float, g: int, b: float, gamma: float) -> bool:
    packet = coding.encode_real(1.0, t_s, g, b, gamma)
    assert len(packet) == g
    _, q = coding.decode_real(packet, t_c, b, gamma)
    assert q is not None
    return abs(t_s - q) <= coding.timing_error_bound(g, b, gamma) * (1 + ULPS) + ULPS * t_c


gammas = st.floats(min_value=0.005, max_value=1.0)
bs = st.sampled_from([1.0001, 1.001, 1.01, 1.5, 2.0])
gs = st.integers(min_value=2, max_value=20)


@given(t_c=st.floats(min_value=0.0, max_value=1e4), frac=st.floats(min_value=0.0, max_value=1.0),
       gamma=gammas, b=bs, g=gs)
@example(t_c=0.1, frac=1.0, gamma=0.1, b=1.0001, g=6)  # t_s = t_c - gamma = 0
def test_decoded_time_within_bound(t_c: float, frac: float, gamma: float, b: float, g: int) -> None:
    t_s = t_c - frac * gamma
    assume(t_s >= 0)
    assert within_bound(t_s, t_c, g, b, gamma)


@given(i=st.integers(min_value=0, max_value=10**6), gamma=gammas, b=bs, g=gs,
       nudge=st.sampled_from([-2, -1, 0, 1, 2]), delay=st.floats(min_value=0.0, max_value=1.0))
def test_interval_boundaries(i: int, gamma: float, b: float, g: int, nudge: int, delay: float) -> None:
    """t_s on (or a few ulps off) an interval boundary i b gamma, where float recomputation disagrees."""
    t_s = i * (b * gamma)
    for _ in range(abs(nudge)):
        t_s = math.nextafter(t_s, math.inf if nudge > 0 else -math.inf)
    assume(t_s >= 0)
    assert within_bound(t_s, t_s + delay * gamma, g, b, gamma)


@given(t_s=st.floats(min_value=0.0, max_value=1e3), z=st.floats(allow_nan=False, allow_infinity=False), g=gs)
def test_sign_round_trips(t_s: float, z: float, g: int) -> None:
    sign, _ = coding.decode_real(coding.encode_real(z, t_s, g, 1.0001, 0.1), t_s + 0.05, 1.0001, 0.1)
    assert sign == (1.0 if z >= 0 else -1.0)


def test_sign_only_packet_carries_no_time() -> None:
    assert coding.decode_real(coding.encode_real(-0.3, 1.234, 1, 1.0001, 0.1), 1.3, 1.0001, 0.1) == (-1.0, None)


@given(phase=st.floats(min_value=-10.0, max_value=10.0), bits=st.integers(min_value=1, max_value=16))
def test_phase_round_trips_within_half_sector(phase: float, bits: int) -> None:
    decoded = coding.decode_phase(coding.encode_phase(phase, bits))
    error = (phase - decoded + math.pi) % (2 * math.pi) - math.pi
    assert abs(error) <= math.pi / 2**bits * (1 + 1e-9)


@given(t_c=st.floats(min_value=0.0, max_value=1e3), frac=st.floats(min_value=0.0, max_value=1.0),
       angle=st.floats(min_value=-math.pi, max_value=math.pi), lam=st.integers(1, 6), extra=st.integers(1, 12))
def test_complex_packet_round_trips(t_c: float, frac: float, angle: float, lam: int, extra: int) -> None:
    gamma, b = 0.05, 1.0001
    t_s = t_c - frac * gamma
    assume(t_s >= 0)
    g = lam + extra
    packet = coding.encode_complex(complex(math.cos(angle), math.sin(angle)), t_s, g, lam, b, gamma)
    phase, q = coding.decode_complex(packet, lam, t_c, b, gamma)
    assert len(packet) == g
    assert abs((angle - phase + math.pi) % (2 * math.pi) - math.pi) <= math.pi / 2**lam * (1 + 1e-9)
    assert abs(t_s - q) <= coding.timing_error_bound(g, b, gamma, header_bits=lam) * (1 + ULPS) + ULPS * t_c


@given(n=st.integers(0, 2**62), k=st.integers(0, 20), tail=st.text("01", max_size=8))
def test_exp_golomb_round_trip_and_prefix_free(n: int, k: int, tail: str) -> None:
    """The no-timing packet's cell count (ncs.scheme.cells): read back bit-exact, and the reader stops
    where the code word ends whatever follows it."""
    code = coding.exp_golomb(n, k)
    assert set(code) <= {"0", "1"} and len(code) == 2 * ((n >> k) + 1).bit_length() - 1 + k
    assert coding.read_exp_golomb(code + tail, k) == (n, tail)
