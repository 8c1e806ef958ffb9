"""The periodic baseline: ranges, the data-rate condition, and the comparison command."""

from __future__ import annotations

import math

import pytest

import ncs
from ncs.errors import ScenarioError
from ncs.scheme import design, periodic
from ncs.studies.baseline import compare

from support import load, sim

PERIODIC = ('scheme.kind="periodic"', "scheme.period=0.11")


def test_quantizer_ranges_converge_to_the_stationary_range() -> None:
    q = periodic.Quantizer(A=5.5, M=0.5, T=0.1, R=3, L0=2.0)
    assert q.range(200) == pytest.approx(periodic.stationary_range(5.5, 0.5, 0.1, 3), rel=1e-9)
    for j in (0, 5, 50):
        L = q.range(j)
        for z in (-L, -0.3 * L, 0.0, 0.7 * L, L * (1 - 1e-12)):
            assert abs(q.decode(q.encode(z, j), j) - z) <= L / 2**q.R * (1 + 1e-12)


def test_too_few_bits_is_refused_with_the_data_rate_theorem() -> None:
    with pytest.raises(ScenarioError, match=r"scheme.bits = 1: e\^\(A T\) = .* >= 2\^R"):
        design.build(load("pendulum.toml", 'scheme.kind="periodic"', "scheme.period=0.2", "scheme.bits=1"))


def test_period_must_exceed_the_delays() -> None:
    """gamma = 0.1 s, dt = 0.005 s, in-tick localization: D = 19 ticks, so the floor is 20 ticks."""
    with pytest.raises(ScenarioError, match=r"scheme\.period = 0\.095: must be a whole number of ticks of at least "
                                            r"\(D \+ 1\) dt = 0\.1 s"):
        load("pendulum.toml", 'scheme.kind="periodic"', "scheme.period=0.095", "scheme.bits=4")


@pytest.mark.parametrize("delay", ["max", "adversarial"])
def test_the_shortest_period_d_plus_1_holds_every_guarantee_at_the_longest_delays(delay: str) -> None:
    """T = (D + 1) dt: every sample arrives D ticks late (or as the adversary draws), its
    acknowledgement reaches the sensor on the tick of the next sample, before it samples
    (ncs.scheme.periodic): no sample is decoded as the next one, no range is broken."""
    s = sim("pendulum.toml", 'scheme.kind="periodic"', "scheme.period=0.1", "scheme.bits=5", "duration=10",
            'plant.disturbance.kind="worst"', f'channel.delay="{delay}"')
    (m,) = s["modes"]
    assert m["period"] == 0.1 and m["label"] == "T >= (D + 1) dt = 0.1 s"
    delays = {int(d): n for d, n in m["delay_ticks"].items()}
    assert sum(delays.values()) == m["packets"] == 100 and max(delays) == 19 and (delay != "max" or len(delays) == 1)
    assert m["overflows"] == 0 and m["max_abs_z"] <= m["z_bound"]
    assert m["theory"]["periodic T_min"]["value"] == 0.1 and s["ok"]


@pytest.mark.parametrize("kind", ["uniform", "worst"])
def test_periodic_run_stays_inside_its_ranges(kind: str) -> None:
    s = sim("pendulum.toml", *PERIODIC, "scheme.bits=5", f'plant.disturbance.kind="{kind}"', 'channel.delay="max"')
    (m,) = s["modes"]
    assert m["overflows"] == 0 and m["max_abs_z"] <= m["z_bound"]
    assert m["R_s"] == pytest.approx(5 / 0.11, rel=0.05)
    assert s["ok"]


def test_comparison_on_the_pendulum() -> None:
    c = compare(load("pendulum.toml", "duration=20"))
    event, equal, bounded = c["rows"]
    assert equal["z_bound"] <= event["z_bound"] and equal["ok"] and equal["overflows"] == 0
    # under a random disturbance the event-triggered loop sends far less for the same guarantee
    assert event["R_s"] < equal["R_s"]
    # periodic sampling cannot go below the data-rate theorem, whatever error it accepts
    assert bounded["rate"] > c["data_rate"] == pytest.approx(5.56494 / math.log(2), rel=1e-5)


def test_the_periodic_design_of_a_comparison_starts_at_d_plus_1() -> None:
    """On the pendulum at gamma = 0.0733 s (D = 13 ticks), the lowest-rate periodic design with the timing
    design's |z| bound is 3 bits every (D + 1) dt = 0.07 s, 42.86 bit/s (from (D + 2) dt: 4 bits every
    0.075 s, 53.33 bit/s), and its row says the floor; its bound over the 1 s run counts the sample at
    t = 0: R (1/T + 1/H)."""
    (row,) = ncs.compare(load("pendulum.toml", "duration=1"), {"channel.gamma": [0.0733333]}, schemes=["periodic"],
                         disturbances=["scenario"]).rows
    assert row.bits_per_packet == "3" and row.bound == pytest.approx(3 / 0.07 + 3 / 1.0, rel=1e-12)
    assert row.label == "T >= (D + 1) dt = 0.07 s" and row.to_dict()["label"] == row.label and row.ok


def test_a_periodic_run_is_held_to_its_rate_over_the_run() -> None:
    """N samples at 0, T, 2T, ... within a run of H: N <= H/T + 1, so R_s <= R (1/T + 1/H); one sample
    more than the schedule has breaks the check."""
    from ncs.verdict.counts import ModeStats, Subject
    from ncs.verdict.guarantees import RATE_PERIODIC
    from ncs.verdict.report import _mode_check

    (cm,) = design.build(load("pendulum.toml", *PERIODIC, "scheme.bits=5")).channel_modes
    ticks = 1000  # 5 s at dt = 0.005 s: samples at ticks 0, 22, ..., 990
    scheduled = math.ceil(ticks / cm.schedule())
    for samples, held in ((scheduled, True), (scheduled + 1, False)):
        stats = ModeStats(packets=samples, bits=5 * samples, g_max=5)
        check = _mode_check(RATE_PERIODIC, Subject(cm, cm.limits()), stats, ticks * 0.005, True)
        assert check.held is held and check.rule == "R_s <= R (1/T_p + 1/T)", check.detail
