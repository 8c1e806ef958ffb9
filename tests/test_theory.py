"""The paper's bounds against the closed forms worked by hand for Fig. comparision1's parameters."""

from __future__ import annotations

import math

import pytest

from ncs.scheme import design, theory

from support import load

# Fig. comparision1: A = 5.5651, rho0 = 0.1, b = 1.0001, M = 0.4, J = M (e^(A gamma) - 1)/(A rho0) + 0.1.
# Values worked once by hand from the printed formulas (eqs. Sufi!!221, efkfek, uppertrig1234 with
# the Lemma's JA + M, inftranrate, g'eq, necessT, necessT!!34, upponz), to 9 significant digits.
A, RHO0, B, M = 5.5651, 0.1, 1.0001, 0.4
HAND = {  # gamma: (J, g real, g integer, R_tr bound, sufficient R_s, necessary R_s or None, |z| bound)
    0.01: (0.141133957, 0.779022393, 1, 6.13496899, 4.77927822, None, 0.153324258),
    0.05: (0.330596370, 4.61942405, 5, 4.13985040, 19.1237245, None, 0.459718914),
    0.1: (0.635173350, 6.95306186, 7, 3.36684336, 23.4098702, None, 1.16162380),
    0.2: (1.56882249, 10.0554200, 11, 2.82462328, 28.4027733, 3.54671165, 4.92164998),
}


def paper_J(gamma: float) -> float:
    return M / (A * RHO0) * (math.exp(A * gamma) - 1) + 0.1


@pytest.mark.parametrize("gamma", sorted(HAND))
def test_bounds_match_hand_worked_values(gamma: float) -> None:
    J, g_real, g_int, r_tr, suff, nec, z_bound = HAND[gamma]
    assert paper_J(gamma) == pytest.approx(J, rel=1e-8)
    assert theory.packet_size_real(A, J, M, RHO0, B, gamma).value == pytest.approx(g_real, rel=1e-7)
    assert theory.packet_size_integer(A, J, M, RHO0, B, gamma).value == g_int
    assert theory.trigger_rate_upper(A, J, M, RHO0).value == pytest.approx(r_tr, rel=1e-7)
    assert theory.sufficient_rate(A, J, M, RHO0, B, gamma).value == pytest.approx(suff, rel=1e-7)
    assert theory.error_bound(A, J, M, gamma).value == pytest.approx(z_bound, rel=1e-7)
    necessary = theory.necessary_rate(A, J, M, gamma)
    if nec is None:
        assert not necessary.valid  # beta > gamma: the theorem says nothing, and says so
    else:
        assert necessary.valid and necessary.value == pytest.approx(nec, rel=1e-7)


def test_sufficient_exceeds_necessary_where_both_hold() -> None:
    gamma = 0.2
    J = paper_J(gamma)
    assert theory.sufficient_rate(A, J, M, RHO0, B, gamma).value > theory.necessary_rate(A, J, M, gamma).value
    # the tighter necessary bound of Theorem THM:NECESAAPP is above the any-policy one of eq. necessT!!34
    assert theory.necessary_rate(A, J, M, gamma).value > theory.necessary_rate_any_policy(A, J, M, gamma).value


def test_data_rate_baseline() -> None:
    assert theory.data_rate_real(A).value == pytest.approx(8.02874, abs=1e-5)  # Fig. comparision1 caption
    assert theory.data_rate_complex(1.0).value == pytest.approx(2.885, abs=1e-3)  # Fig. complex-rate-figures


def test_invalid_design_is_reported_not_silent() -> None:
    gamma = 0.05
    too_small = 0.5 * theory.j_lower_bound(A, M, RHO0, gamma)
    bound = theory.packet_size_real(A, too_small, M, RHO0, B, gamma)
    assert not bound.valid
    assert any("J >" in c.text and not c.holds for c in bound.conditions)


def test_marginal_mode_limits_are_finite() -> None:
    """As A -> 0: inter-event bound -> J (1 - rho0)/M, g -> 1, J floor -> M gamma / rho0."""
    J, rho0, gamma, m = 0.3, 0.9, 0.05, 0.2
    assert theory.inter_event_lower(0.0, J, m, rho0).value == pytest.approx(J * (1 - rho0) / m)
    assert theory.inter_event_lower(1e-9, J, m, rho0).value == pytest.approx(J * (1 - rho0) / m, rel=1e-6)
    assert theory.packet_size_integer(0.0, J, m, rho0, 1.0001, gamma).value == 1
    assert theory.j_lower_bound(0.0, m, rho0, gamma) == pytest.approx(m * gamma / rho0)
    assert theory.j_lower_bound(1e-12, m, rho0, gamma) == pytest.approx(m * gamma / rho0)


def test_theory_for_the_scalar_scenario_uses_its_parameters() -> None:
    d = design.build(load("scalar.toml"))
    (cm,) = d.channel_modes
    gamma = 0.05
    assert (cm.A, cm.M, cm.rho0, cm.b, cm.gamma) == (A, M, RHO0, B, gamma)
    assert cm.J == pytest.approx(HAND[gamma][0], rel=1e-8)
    assert cm.g == HAND[gamma][2]
