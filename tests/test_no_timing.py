"""The no-timing schemes (docs/no-timing.md): the tolerance cells of "no-timing" (eqs. nt-tol,
nt-w, nt-rate) and the whole-run stamp of "no-timing-stamp" (eqs. nt-g, nt-stamp), checked against
40-digit values, against the ODE integrated on its own, and in runs."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields, replace

import mpmath
import pytest
from hypothesis import given
from hypothesis import strategies as st

import ncs
from ncs.runtime.local import simulate
from ncs.scheme import cells, coding, design, stamp, theory
from ncs.scheme.mode_kinds import ChannelMode, NoTimingMode
from ncs.studies.compare import format_rows
from ncs.studies.sweep import format_points

from support import ncs as run_ncs
from support import ncs_json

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
    return design.build(ncs.load("scalar", {"scheme.kind": "no-timing-stamp"})).channel_modes[0]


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
def test_stamp_runs_hold_their_guarantees_under_the_worst_disturbance(gamma: float) -> None:
    sc = ncs.load("scalar", {"scheme.kind": "no-timing-stamp", "channel.gamma": gamma, "plant.disturbance.kind": "worst",
                             "channel.delay": "max", "duration": 5.0})
    run = ncs.simulate(sc)
    assert run.ok, [c.name for c in run.checks if not c.held]
    m = run.summary.modes[0]
    assert m.g == stamp.packet_size(A, m.J, M, RHO0, gamma, sc.duration).value  # eq. nt-g over this run's H
    assert m.max_post_ratio is not None and m.max_post_ratio <= 1
    assert m.R_s_bound_finite is not None and m.R_s <= m.R_s_bound_finite
    assert m.sufficient_rate is not None and m.sufficient_rate.equation == stamp.EQ_RATE


# ---- "no-timing": tolerance cells since the previous packet, no horizon ----------------------------

@pytest.mark.parametrize("gamma", [0.01, 0.1])
def test_the_window_is_asymmetric_and_exact_on_both_sides(gamma: float) -> None:
    """q may be early by ln(1 + eta)/A and late by -ln(1 - eta)/A (eq. nt-tol): at either end the
    worst case reaches rho0 J, the ODE integrated on its own; the late side is the wider."""
    J = paper_J(gamma)
    eta = theory.eta(A, J, M, RHO0, gamma)
    early, late = math.log1p(eta) / A, -math.log1p(-eta) / A
    assert float(_jump_after(J, gamma, early)) == pytest.approx(RHO0 * J, rel=1e-9)
    assert float(_worst_late(J, gamma, late)) == pytest.approx(RHO0 * J, rel=1e-9)
    assert late > early
    grid = cells.cells_for(A, J, M, RHO0, gamma)
    assert grid is not None and grid.width == pytest.approx(math.log((1 + eta) / (1 - eta)) / A, rel=1e-8)
    assert grid.early < early and grid.late < late  # the margin against roundoff


def _worst_late(J: float, gamma: float, late: float) -> mpmath.mpf:
    """|z(t_c+)| with q = t_s + late: z(t_s) = J, delay gamma, w = +M throughout (z grows past zbar's
    shortfall the other way), integrated numerically."""
    mpmath.mp.dps = 30
    z = mpmath.odefun(lambda t, z: A * z + M, 0, mpmath.mpf(J))
    return abs(z(gamma) - J * mpmath.exp(A * (gamma - late)))


@functools.cache
def _cells_mode(duration: float = 20.0) -> NoTimingMode:
    cm = design.build(ncs.load("scalar", {"scheme.kind": "no-timing", "channel.gamma": 0.2,
                                          "duration": duration})).channel_modes[0]
    assert isinstance(cm, NoTimingMode)
    return cm


@given(t_s=st.floats(0, 1e7), back=st.integers(-10**6, 10**6), positive=st.booleans())
def test_a_cell_packet_decodes_to_its_cell_from_the_bits_and_the_memory(t_s: float, back: int, positive: bool) -> None:
    """Bit-exact, from the bits and the memory alone; a cell before the memory too (Lemma le:mine broken)."""
    grid = _cells_mode().grid
    m = grid.cell(t_s)
    memory = max(m - back, 0)
    bits = grid.encode(1.0 if positive else -1.0, t_s, memory)
    sign, q, found = grid.decode(bits, memory)
    assert (sign, found) == (1.0 if positive else -1.0, m)
    assert -grid.late * (1 + 1e-12) <= t_s - q <= grid.early * (1 + 1e-12)  # eq. nt-tol
    assert grid.remember(bits, memory) == m + grid.skip
    if m >= memory:
        assert len(bits) == 1 + len(coding.exp_golomb(m - memory + 1, grid.order))


def test_the_packet_does_not_grow_with_the_horizon() -> None:
    """The design, and so every packet for a given time since the one before, is the same at 20 s
    and at 10^6 s; the whole-run stamp grows by about log2 of the ratio."""
    assert _cells_mode(20.0) == _cells_mode(1e6)
    stamps = [design.build(ncs.load("scalar", {"scheme.kind": "no-timing-stamp", "channel.gamma": 0.2,
                                               "duration": h})).channel_modes[0].g for h in (20.0, 1e6)]
    assert stamps[1] - stamps[0] >= 15


@pytest.mark.parametrize("gamma", [0.01, 0.05, 0.2])
@pytest.mark.parametrize("kind", ["uniform", "worst"])
def test_cell_runs_hold_their_guarantees(gamma: float, kind: str) -> None:
    sc = ncs.load("scalar", {"scheme.kind": "no-timing", "channel.gamma": gamma, "plant.disturbance.kind": kind,
                             "channel.delay": "max", "duration": 10.0})
    run = ncs.simulate(sc)
    assert run.ok, [c.name for c in run.checks if not c.held]
    m = run.summary.modes[0]
    assert m.packets > 5 and m.post_over == 0 and m.max_post_ratio is not None and m.max_post_ratio <= 1
    assert any(c.equation == cells.EQ_TOL and c.violations == 0 and c.of == m.receptions for c in run.checks)
    assert m.sufficient_rate is not None and m.sufficient_rate.equation == cells.EQ_RATE
    assert m.R_s <= m.sufficient_rate.value * (1 + m.g_max / (m.sufficient_rate.value * sc.duration))


@dataclass(frozen=True, kw_only=True)
class OffByOneCell(NoTimingMode):
    """A decoder that takes every packet one cell early: what the run's checks must catch."""

    def decoded_time_after(self, memory: int, bits: str, t_c: float) -> float:
        return super().decoded_time_after(memory - 1, bits, t_c)

    def zbar_after(self, memory: int, bits: str, tick: int, dt: float) -> float:
        return super().zbar_after(memory - 1, bits, tick, dt)


def test_a_wrong_decoder_fails_the_window_check() -> None:
    sc = ncs.load("scalar", {"scheme.kind": "no-timing", "channel.gamma": 0.2, "plant.disturbance.kind": "worst",
                             "channel.delay": "max", "duration": 10.0})
    d = design.build(sc)
    (cm,) = d.channel_modes
    wrong = OffByOneCell(**{f.name: getattr(cm, f.name) for f in fields(cm)})
    run = simulate(replace(d, channel_modes=(wrong,)))
    window = next(c for c in run.summary.checks if c.equation == cells.EQ_TOL)
    assert window.violations == window.of > 0 and not run.summary.ok


def test_the_stamp_is_labelled_with_its_horizon_wherever_it_shows() -> None:
    """Its numbers hold for one H only: the run's summary (text and JSON), `ncs theory` (text and
    JSON), the points of `ncs sweep` and the rows of `ncs compare` (text, JSON, the figure's CSV)
    name it; the horizon-free no-timing scheme needs no such label."""
    stamp_run = ("scenarios/scalar.toml", "--set", 'scheme.kind="no-timing-stamp"', "--set", "duration=3")
    label = "stamp over H = 3 s"
    assert f"no-timing-stamp ({label})" in run_ncs("sim", *stamp_run).stdout
    assert ncs_json("sim", *stamp_run)["modes"][0]["label"] == label
    assert f"no-timing-stamp ({label})" in run_ncs("theory", *stamp_run).stdout
    assert ncs_json("theory", *stamp_run)["modes"][0]["label"] == label
    c = ncs.compare(ncs.load("scalar", {"duration": 3.0}), schemes=["no-timing-stamp", "no-timing"])
    # a row per disturbance and scheme, each stamp row labelled, under the worst disturbance too
    assert [(r.disturbance, r.label) for r in c.rows] == [("scenario", label), ("scenario", ""), ("worst", label),
                                                          ("worst", "")]
    table = [line for line in format_rows(c).splitlines() if line.startswith(("scenario ", "worst "))]
    assert [line.split()[1] for line in table] == ["no-timing-stamp", "no-timing"] * 2
    assert all(line.endswith(f"[{label}]") for line in table[::2]) and not any("[" in line for line in table[1::2])
    swept = ncs.sweep(ncs.load("scalar", {"duration": 3.0, "scheme.kind": "no-timing-stamp"}), {"channel.gamma": [0.05]})
    (point,) = swept.points
    assert point["label"] == label and format_points(swept.points, ["channel.gamma"]).splitlines()[1].endswith(f"[{label}]")
