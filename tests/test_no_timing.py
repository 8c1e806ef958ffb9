"""The no-timing scheme's packet size (docs/no-timing.md, eqs. nt-eps, nt-g, nt-stamp, nt-rate),
checked against 40-digit values, against the ODE integrated on its own, and in runs."""

from __future__ import annotations

import functools
import math

import mpmath
import pytest
from hypothesis import given
from hypothesis import strategies as st

import ncs
from ncs.scheme import design, stamp, theory
from ncs.scheme.mode_kinds import ChannelMode

# Fig. comparision1's scalar plant over the horizon of scenarios/scalar.toml
A, RHO0, B, M, H = 5.5651, 0.1, 1.0001, 0.4, 20.0
# gamma: (J, eps*, g of eq. efkfek, g_nt of eq. nt-g), computed once at 40 digits (mpmath) from
# docs/no-timing.md's formulas; docs/no-timing.md's table gives them
WORKED = {
    0.01: (0.1411339574, 0.01165639659, 1, 11),
    0.05: (0.3305963696, 0.004068723947, 5, 13),
    0.1: (0.6351733500, 0.001614333435, 7, 14),
    0.2: (1.568822489, 0.0003759416061, 11, 16),
}


def paper_J(gamma: float) -> float:
    return M / (A * RHO0) * math.expm1(A * gamma) + 0.1


@pytest.mark.parametrize("gamma", sorted(WORKED))
def test_packet_size_matches_worked_values(gamma: float) -> None:
    J, eps, g_timing, g_nt = WORKED[gamma]
    assert paper_J(gamma) == pytest.approx(J, rel=1e-9)
    assert theory.timing_tolerance(A, J, M, RHO0, gamma) == pytest.approx(eps, rel=1e-8)
    assert theory.packet_size_integer(A, J, M, RHO0, B, gamma).value == g_timing
    assert stamp.packet_size(A, J, M, RHO0, gamma, H).value == g_nt
    # the smallest: its stamp is fine enough, one bit fewer is not (docs/no-timing.md, section 3)
    assert stamp.resolution(g_nt, H) <= eps < stamp.resolution(g_nt - 1, H)
    # and timing saves about log2(H/(2 b gamma)) bits
    assert abs((g_nt - g_timing) - math.log2(H / (2 * B * gamma))) <= 1.5


def _jump_after(J: float, gamma: float, stamp_error: float) -> mpmath.mpf:
    """|z(t_c+)| in the worst case of docs/no-timing.md, section 1: z(t_s) = J, delay gamma, w = -M
    throughout, q = t_s - stamp_error; z(t_c) by integrating z' = A z + w numerically (not its closed form)."""
    mpmath.mp.dps = 30
    z = mpmath.odefun(lambda t, z: A * z - M, 0, mpmath.mpf(J))
    zbar = J * mpmath.exp(A * (gamma + stamp_error))
    return abs(z(gamma) - zbar)


@pytest.mark.parametrize("gamma", [0.01, 0.1])
def test_the_tolerance_is_tight_and_the_stamp_meets_it(gamma: float) -> None:
    g_nt = WORKED[gamma][3]
    J = paper_J(gamma)
    eps = theory.timing_tolerance(A, J, M, RHO0, gamma)
    assert float(_jump_after(J, gamma, eps)) == pytest.approx(RHO0 * J, rel=1e-9)  # eq. nt-eps is exact
    assert _jump_after(J, gamma, stamp.resolution(g_nt, H)) <= RHO0 * J
    assert _jump_after(J, gamma, stamp.resolution(g_nt - 1, H)) > RHO0 * J  # one bit fewer can break it


@functools.cache
def _no_timing_mode() -> ChannelMode:
    return design.build(ncs.load("scalar", {"scheme.kind": "no-timing"})).channel_modes[0]


@given(t_s=st.floats(0, H, exclude_max=True), t_c=st.floats(0, 1e4), g=st.integers(1, 40), positive=st.booleans())
def test_the_decoder_reads_t_s_from_the_bits_alone(t_s: float, t_c: float, g: int, positive: bool) -> None:
    bits = stamp.encode(1.0 if positive else -1.0, t_s, g, H)
    assert len(bits) == g and set(bits) <= {"0", "1"}
    sign, q = stamp.decode(bits, H)
    assert sign == (1.0 if positive else -1.0)
    assert abs(t_s - q) <= stamp.resolution(g, H) * (1 + 1e-12)  # eq. nt-stamp
    cm = _no_timing_mode()
    code = cm.encode(complex(1.0), t_s, 0)
    assert cm.decoded_time(code, t_c) == cm.decoded_time(code, 0.0)  # t_c plays no part


@pytest.mark.parametrize("gamma", [0.01, 0.05, 0.1, 0.2])
def test_no_timing_runs_hold_their_guarantees_under_the_worst_disturbance(gamma: float) -> None:
    sc = ncs.load("scalar", {"scheme.kind": "no-timing", "channel.gamma": gamma, "plant.disturbance.kind": "worst",
                             "channel.delay": "max", "duration": 5.0})
    run = ncs.simulate(sc)
    assert run.ok, [c.name for c in run.checks if not c.held]
    m = run.summary.modes[0]
    assert m.g == stamp.packet_size(A, m.J, M, RHO0, gamma, sc.duration).value  # eq. nt-g over this run's H
    assert m.max_post_ratio is not None and m.max_post_ratio <= 1
    assert m.R_s_bound_finite is not None and m.R_s <= m.R_s_bound_finite
    assert m.sufficient_rate is not None and m.sufficient_rate.equation == stamp.EQ_RATE
