"""The scalar plant of Fig. 3: the reception guarantee over many receptions."""

from __future__ import annotations

import os

import pytest

from support import sim

# receptions to hold: 3,000 in CI (about 2,100 s of run), 10,000 with NCS_FULL=1 (7,000 s)
RECEPTIONS, DURATION = (10_000, 7000) if os.environ.get("NCS_FULL") == "1" else (3_000, 2100)


@pytest.mark.parametrize("delay", ["uniform", "max"])
def test_no_violation_without_disturbance_over_thousands_of_receptions(delay: str) -> None:
    s = sim("scalar.toml", "plant.disturbance.bound=0", f"duration={DURATION}", f'channel.delay="{delay}"')
    (mode,) = s["modes"]
    assert mode["receptions"] >= RECEPTIONS
    assert mode["post_over"] == 0, mode["max_post_ratio"]  # |z(t_c+)| <= rho0 J every time
    assert mode["max_abs_z"] <= mode["z_bound"]


@pytest.mark.parametrize("delay", ["uniform", "max"])
def test_in_tick_localization_removes_the_sampling_overshoot(delay: str) -> None:
    """Under the worst constant disturbance, triggering at ticks breaks |z(t_c+)| <= rho0 J;
    locating the crossing inside the tick (and encoding that time) keeps it."""
    common = ("duration=300", f'channel.delay="{delay}"', 'plant.disturbance.kind="worst"')
    located = sim("scalar.toml", *common)["modes"][0]
    sampled = sim("scalar.toml", *common, "scheme.localize=false")["modes"][0]
    assert located["post_over"] == 0 and located["max_post_ratio"] <= 1
    assert sampled["post_over"] > 0 and sampled["max_post_ratio"] > 1.1
    assert located["max_abs_z"] <= located["z_bound"] < sampled["max_abs_z"]
