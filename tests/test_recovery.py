"""The recovery packet (ncs.scheme.recovery, docs/channel.md "Recovery"): after a give-up a real mode's
next packet tells |z(t_s)|/J, so a delivered one leaves |z(t_c+)| <= rho0 J however far z went; a
run without give-ups sends exactly the packets it sent without recovery."""

from __future__ import annotations

import cmath
import itertools
import json
import math

import pytest

from ncs.plants.model import design_for
from ncs.scheme.coding import elias_gamma, read_elias_gamma

from support import load, ncs, sim

pytestmark = pytest.mark.timeout(180)


def test_the_elias_gamma_code_reads_back_and_no_code_is_a_prefix_of_another() -> None:
    codes = {n: elias_gamma(n) for n in range(1, 300)}
    assert all(read_elias_gamma(c + "0110") == (n, "0110") for n, c in codes.items())
    assert not any(a != b and b.startswith(a) for a, b in itertools.product(codes.values(), repeat=2))
    assert [len(codes[n]) for n in (1, 2, 3, 4, 255, 256)] == [1, 3, 3, 5, 15, 17]


@pytest.mark.parametrize("name", ["scalar.toml", "pendulum.toml"])
def test_every_delivered_recovery_packet_leaves_z_within_rho0_J(name: str) -> None:
    """For |z_s|/J from 1 to 1e6, every delay d = 1..D a delivery within gamma can have, the send
    tick anywhere in a cycle of D, and the disturbance at either vertex +-M all the way (|z(t_c+)|
    is affine in w, so its largest value is at a vertex): the mode's exact flow to t_c, minus the
    controller's jump, is within rho0 J, with a margin no roundoff reaches."""
    design = design_for(load(name))
    cm = design.channel_modes[0]
    rec = cm.recovery
    assert rec is not None
    D, dt, A, J, M = design.scenario.max_delay_ticks, design.dt, cm.A, cm.J, cm.M
    worst = 0.0
    for ratio in [1.0, 1.0 + 1e-9, 1.3, 2.0, 7.77, 20.0, 1e3, 123456.7, 1e6]:
        for sign, d, s, w in itertools.product((1.0, -1.0), range(1, D + 1), range(1000, 1000 + D), (M, -M)):
            z_s = sign * ratio * J
            bits = rec.encode(z_s, s)
            assert len(bits) > cm.g and rec.sent_tick(bits, s + d) == s
            grow = math.exp(A * d * dt)
            z_c = grow * z_s + w * (grow - 1) / A
            worst = max(worst, abs(z_c - cm.zbar(bits, s + d, dt)) / (cm.rho0 * J))
    assert worst <= 1 - 1e-6, worst


@pytest.mark.parametrize("name", ["complex.toml", "complex-rate.toml"])
def test_every_delivered_complex_recovery_packet_leaves_z_within_rho0_J(name: str) -> None:
    """A complex mode's recovery packet (ncs.scheme.recovery.ComplexRecovery): for |z_s|/J from 1 to
    1e6, phases all round the circle (sector edges among them), every delay d = 1..D and send ticks
    over a cycle of D, |e^{lambda d dt} z_s - zbar| plus the most any |w| <= M adds over d dt,
    M (e^{Re A d dt} - 1)/Re A (a disturbance turning with the flow to line up with the error), is
    within rho0 J with a margin no roundoff reaches; and the phase bits grow with the magnitude."""
    design = design_for(load(name))
    cm = design.channel_modes[0]
    rec = cm.recovery
    assert cm.is_complex and rec is not None
    D, dt, A, J, M = design.scenario.max_delay_ticks, design.dt, cm.A, cm.J, cm.M
    worst = 0.0
    phases = [2 * math.pi * i / 64 + e for i in range(64) for e in (0.0, 1e-9, -1e-9)]
    for ratio in [1.0, 1.0 + 1e-9, 1.3, 2.0, 7.77, 20.0, 1e3, 123456.7, 1e6]:
        for n, (phi, d) in enumerate(itertools.product(phases, range(1, D + 1))):
            s = 1000 + n % D
            z_s = ratio * J * cmath.exp(1j * phi)
            bits = rec.encode(z_s, s)
            assert len(bits) > cm.g and rec.sent_tick(bits, s + d) == s
            z_c = cmath.exp(cm.eigenvalue * d * dt) * z_s
            worst = max(worst, (abs(z_c - cm.zbar(bits, s + d, dt)) + M * math.expm1(A * d * dt) / A) / (cm.rho0 * J))
    assert worst <= 1 - 1e-6, worst
    assert rec.size(1e6 * J) > rec.size(10 * J) > rec.size(J) >= cm.g + 1


PERIODIC = ('scheme.kind="periodic"', "scheme.period=0.11", "scheme.bits=5")


def test_a_delivered_periodic_recovery_packet_leaves_the_error_an_in_range_sample_leaves() -> None:
    """The periodic baseline's recovery packet (ncs.scheme.recovery.PeriodicRecovery): for |z_j| from
    inside the range L_j to 1e6 L_j and every delay d = 1..D, the controller's estimate is within the
    quantizer's half cell L_j/2^R of z_j, so with the worst disturbance +-M the next sample is within
    L_{j+1} again (its fixed recursion); an ordinary packet of z_j past L_j is not."""
    design = design_for(load("pendulum.toml", *PERIODIC))
    cm = design.channel_modes[0]
    rec, q = cm.recovery, cm.quantizer
    assert rec is not None
    D, dt, A, M, P = design.scenario.max_delay_ticks, design.dt, cm.A, cm.M, cm.period
    worst = 0.0
    for j, ratio, sign, d in itertools.product((0, 1, 7, 300), (0.3, 0.9, 1.7, 20.3, 1e3 + 0.37, 1e6 + 0.21),
                                               (1.0, -1.0), range(1, D + 1)):
        L = q.range(j)
        z_j = sign * ratio * L
        bits = rec.encode(z_j, j * P)
        assert len(bits) > cm.g
        z_hat = cm.zbar(bits, j * P + d, dt) / math.exp(A * d * dt)
        worst = max(worst, abs(z_j - z_hat) / (L / 2**q.R))
        z_next = math.exp(A * P * dt) * (z_j - z_hat) + M * math.expm1(A * P * dt) / A
        assert abs(z_next) <= q.range(j + 1) * (1 + 1e-9)
    assert worst <= 1 + 1e-9, worst
    out = q.range(1) * 20.3
    assert abs(out - cm.zbar(cm.encode(out, 0.0, P), P + 1, dt) / math.exp(A * dt)) > q.range(1)


def test_the_periodic_baseline_survives_loss_with_recovery_only() -> None:
    """The pendulum's periodic baseline (T = 0.11 s, R = 5), 20 % of the samples lost (below its
    p* = e^{-2 A T} = 0.294), the worst disturbance, every delay gamma: with recovery only the samples
    after a loss leave the range and the run stays bounded; without, the fixed ranges never widen,
    nearly every sample overflows and the run diverges."""
    hard = (*PERIODIC, "channel.loss=0.2", 'plant.disturbance.kind="worst"', 'channel.delay="max"')
    kept = _run(*hard)
    mode = kept["modes"][0]
    assert mode["lost"] > 10 and mode["g_max"] > mode["g"] and mode["overflows"] <= mode["lost"]
    assert kept["diverged_at"] is None
    lost = _run(*hard, "scheme.recovery=false")
    assert lost["modes"][0]["g_max"] == lost["modes"][0]["g"] and lost["diverged_at"] is not None
    assert lost["modes"][0]["overflows"] > 2 * lost["modes"][0]["lost"]


def _run(*sets: str, name: str = "pendulum") -> dict:
    return json.loads(ncs("sim", name, "--json", "--set", "duration=20", *(f"--set={s}" for s in sets)).stdout)


def test_the_pendulum_survives_loss_under_the_worst_disturbance_and_longest_delays_with_recovery_only() -> None:
    """30 % of the packets lost, the disturbance that pushes the mode hardest, every delay gamma: with
    recovery every reception keeps |z(t_c+)| <= rho0 J and the run stays bounded; without, the
    pendulum passes its point of no return. Both exit 0: every violation came after a loss."""
    hard = ("channel.loss=0.3", 'plant.disturbance.kind="worst"', 'channel.delay="max"')
    kept = _run(*hard)
    mode = kept["modes"][0]
    assert mode["lost"] > 10 and mode["g_max"] > mode["g"]  # recovery packets went out, longer than g
    assert mode["post_over"] == 0 and mode["max_post_ratio"] <= 1 and kept["diverged_at"] is None
    lost = _run(*hard, "scheme.recovery=false")
    assert lost["modes"][0]["g_max"] == lost["modes"][0]["g"] and lost["diverged_at"] is not None
    assert lost["modes"][0]["max_abs_z"] > 1e6 * lost["modes"][0]["J"]


def test_the_complex_plant_keeps_every_reception_within_rho0_J_under_loss_with_recovery_only() -> None:
    """complex.toml, 30 % of the packets lost, the worst disturbance, every delay gamma: with recovery
    every reception keeps |z(t_c+)| <= rho0 J and the run stays bounded; without, receptions after a
    loss land past rho0 J (its point of no return, far above J, is not reached in 20 s)."""
    hard = ("channel.loss=0.3", 'plant.disturbance.kind="worst"', 'channel.delay="max"')
    kept = _run(*hard, name="complex")
    mode = kept["modes"][0]
    assert mode["lost"] > 10 and mode["g_max"] > mode["g"]  # recovery packets went out, longer than g
    assert mode["post_over"] == 0 and mode["max_post_ratio"] <= 1 and kept["diverged_at"] is None
    lost = _run(*hard, "scheme.recovery=false", name="complex")["modes"][0]
    assert lost["g_max"] == lost["g"] and lost["post_over"] > 10 and lost["max_post_ratio"] > 2


@pytest.mark.parametrize(("name", "sets"), [("scalar", ()), ("pendulum", ()), ("scalar", ('scheme.kind="no-timing"',)),
                                            ("complex", ()), ("complex-rate", ()), ("pendulum", PERIODIC)])
def test_a_run_without_give_ups_is_the_same_with_and_without_recovery(name: str, sets: tuple[str, ...]) -> None:
    runs = [sim(f"{name}.toml", "duration=5", *sets, f"scheme.recovery={flag}") for flag in ("true", "false")]
    assert all(r["assumptions_broken_at"] is None for r in runs)
    assert runs[0]["digest"] == runs[1]["digest"] and runs[0]["R_s"] == runs[1]["R_s"]


def test_ncs_theory_states_the_mean_square_loss_condition_and_the_point_of_no_return() -> None:
    """p < e^{-2 A (D + 1) dt}: the scalar design has A = 5.5651, D = 9, dt = 0.005."""
    bounds = {b["equation"]: b for b in json.loads(ncs("theory", "scalar", "--json").stdout)["modes"][0]["bounds"]}
    assert bounds["recovery p*"]["value"] == pytest.approx(math.exp(-2 * 5.5651 * 10 * 0.005), rel=1e-12)
    assert bounds["recovery p*"]["valid"] and not bounds["no-return Z*"]["valid"]  # recovery on: Z* is not the rule
    off = json.loads(ncs("theory", "scalar", "--json", "--set", "scheme.recovery=false").stdout)["modes"][0]["bounds"]
    assert not next(b for b in off if b["equation"] == "recovery p*")["valid"]


def test_ncs_theory_states_the_mean_square_loss_condition_of_a_complex_mode_with_its_real_part() -> None:
    """complex-rate: p* = e^{-2 Re(A) (D + 1) dt}, Re(A) = 1, valid with recovery (the default) only."""
    design = design_for(load("complex-rate.toml"))
    D, dt = design.scenario.max_delay_ticks, design.dt
    bounds = {b["equation"]: b for b in json.loads(ncs("theory", "complex-rate", "--json").stdout)["modes"][0]["bounds"]}
    assert bounds["recovery p*"]["value"] == pytest.approx(math.exp(-2 * 1.0 * (D + 1) * dt), rel=1e-12)
    assert bounds["recovery p*"]["valid"] and not bounds["no-return Z*"]["valid"]
    assert bounds["recovery g1"]["value"] > design.channel_modes[0].g


def test_a_run_whose_every_packet_is_lost_runs_to_its_end_past_any_double() -> None:
    """|z| overflows to inf after some 130 s without a reception: the recovery packet then tells the
    largest magnitude it can, and the run ends with its summary (diverged), no traceback."""
    done = ncs("sim", "scalar", "--set", "channel.loss=1", "--set", "duration=200", "--json", check=False)
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    assert json.loads(done.stdout)["diverged_at"] is not None
