"""Complex modes (Section V): the paper's two complex plants over the channel."""

from __future__ import annotations

import math

import pytest

from ncs.scheme import coding, design, theory

from support import load, sim


def test_smallest_admissible_phase_bits_for_the_circle_figure() -> None:
    """Fig. triggering-cricle: rho0 = 0.9 needs 2 sin(pi/2^(lambda+1)) e^(Re(A) gamma) below
    rho0 - (M/(Re(A) J))(e^(Re(A) gamma) - 1) = 0.3175..., which first holds at lambda = 4."""
    (cm,) = design.build(load("complex.toml")).channel_modes
    assert cm.is_complex and cm.eigenvalue == pytest.approx(0.3 + 2j)
    assert cm.M == pytest.approx(0.2)  # s = (x1 + i x2)/sqrt(2): a box |w_j| <= M gives |s_w| <= M
    slack = 0.9 - 0.2 / (0.3 * 0.0173) * math.expm1(0.3 * 0.05)
    assert 2 * math.sin(math.pi / 2**4) * math.exp(0.015) > slack > 2 * math.sin(math.pi / 2**5) * math.exp(0.015)
    assert cm.phase_bits == 4
    bound = theory.packet_size_complex(cm.A, cm.J, cm.M, cm.rho0, cm.b, cm.gamma, cm.phase_bits,
                                       theory.zeta_for(cm.omega, cm.b, cm.gamma, cm.g, cm.phase_bits))
    assert bound.valid and cm.g >= bound.value and cm.g > cm.phase_bits


@pytest.mark.parametrize("name", ["complex.toml", "complex-rate.toml"])
@pytest.mark.parametrize("kind", ["uniform", "worst"])
def test_complex_plants_stay_bounded_with_every_reception_inside_rho0_J(name: str, kind: str) -> None:
    s = sim(name, "duration=100", f'plant.disturbance.kind="{kind}"', 'channel.delay="max"')
    (m,) = s["modes"]
    assert m["receptions"] > 10
    assert m["post_over"] == 0 and m["max_post_ratio"] <= 1  # eq. eq:jump-upp-HD
    assert m["max_abs_z"] <= m["z_bound"]
    assert m["R_s"] <= m["R_s_bound_finite"]
    assert m["R_s"] <= m["theory"]["eq. (42)"]["value"]  # eq. inftranratecomplex
    assert max(x["max_abs"] for x in s["states"]) < 1.0
    assert s["ok"]


def test_rate_against_the_complex_data_rate_line() -> None:
    """With a random disturbance R_s stays below 2 Re(A)/ln 2; pushed by the worst constant one it
    rises above it, as the paper's sufficient curve does for larger delays."""
    calm = sim("complex-rate.toml", "duration=200")["modes"][0]
    pushed = sim("complex-rate.toml", "duration=200", 'plant.disturbance.kind="worst"')["modes"][0]
    line = theory.data_rate_complex(1.0).value
    assert calm["R_s"] < line < pushed["R_s"]


@pytest.mark.parametrize(("gamma", "g"), [(0.05, 3), (0.005, 2)])
def test_the_complex_packet_starts_at_lambda_phase_bits_as_the_paper_encoder_allows(gamma: float, g: int) -> None:
    """Fig. complex-rate-figures' plant: eq. SufiHDpacket's g_bar is below lambda, so the packet is
    the lambda phase bits alone (no timing bits, q = t_c), as the oracle's; ncs used to send lambda + 1."""
    (cm,) = design.build(load("complex-rate.toml", f"channel.gamma={gamma}")).channel_modes
    assert cm.g == cm.phase_bits == g
    zeta = theory.zeta_for(cm.omega, cm.b, cm.gamma, cm.g, cm.phase_bits)
    bound = theory.packet_size_complex(cm.A, cm.J, cm.M, cm.rho0, cm.b, cm.gamma, cm.phase_bits, zeta)
    assert bound.valid and bound.value <= g
    # a phase-only packet: q = t_c, so |t_s - q| is the delay, within gamma <= b gamma/2^(g - lambda)
    bits = cm.encode(complex(0.0, cm.J), 1.0, 0)
    assert len(bits) == g and cm.decoded_time(bits, 1.0 + gamma) == 1.0 + gamma
    assert gamma <= coding.timing_error_bound(cm.g, cm.b, cm.gamma, header_bits=cm.phase_bits)
