"""Several unstable modes over one channel, each with its own trigger; the mode bits count."""

from __future__ import annotations

import pytest

from support import sim


@pytest.mark.parametrize("name", ["two-modes.toml", "complex-and-real.toml"])
@pytest.mark.parametrize("kind", ["uniform", "worst"])
def test_every_mode_keeps_its_guarantees(name: str, kind: str) -> None:
    s = sim(name, f'plant.disturbance.kind="{kind}"', 'channel.delay="max"')
    assert len(s["modes"]) == 2 and s["header_bits"] == 1
    for m in s["modes"]:
        assert m["receptions"] > 0 and m["post_over"] == 0
        assert m["max_abs_z"] <= m["z_bound"]
    assert s["payload_bits"] == sum(m["bits"] for m in s["modes"])
    # the bit naming the mode is part of every packet's payload
    assert s["payload_bits"] == sum(m["packets"] * (m["g"] + 1) for m in s["modes"])
    assert s["ok"]


def test_complex_pair_and_real_mode_are_both_on_the_channel() -> None:
    s = sim("complex-and-real.toml")
    kinds = sorted(isinstance(m["eigenvalue"], list) for m in s["modes"])
    assert kinds == [False, True]  # one real mode, one complex pair sent as one complex mode
