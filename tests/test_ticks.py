"""ncs.numeric.ticks: the one seconds -> ticks conversion gives, for each rounding, what each place
that converts computed before it (so no event, and no digest, moves by a tick)."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from ncs.numeric.ticks import in_ticks, whole_ticks

dts = st.sampled_from([0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 1 / 3, 0.0123])
seconds = st.one_of(st.integers(0, 10**6).map(lambda n: n * 0.001), st.floats(0, 1e5, allow_nan=False))


@given(seconds, dts)
def test_each_rounding_is_the_expression_it_replaced(s: float, dt: float) -> None:
    assert in_ticks(s, dt) == round(s / dt)  # duration, a fixed delay, a periodic T, a baseline's period
    assert in_ticks(s, dt, "down") == math.floor(s / dt + 1e-9)  # the largest delay within gamma
    assert in_ticks(s, dt, "up") == math.ceil(s / dt - 1e-9)  # a recording's chunk


@given(seconds, dts)
def test_a_whole_number_of_ticks_is_told_as_the_scenario_rules_did(s: float, dt: float) -> None:
    q = s / dt
    assert (whole_ticks(s, dt) is None) == (abs(q - round(q)) > 1e-9)
    if whole_ticks(s, dt) is not None:
        assert whole_ticks(s, dt) == round(q)


def test_binary_fractions_of_dt_land_on_the_tick_they_name() -> None:
    assert 0.3 / 0.1 < 3 and in_ticks(0.3, 0.1, "down") == 3 and whole_ticks(0.3, 0.1) == 3
    assert 0.07 / 0.01 > 7 and in_ticks(0.07, 0.01, "up") == 7 and whole_ticks(0.07, 0.01) == 7
