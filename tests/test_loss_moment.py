"""The measured second moment of the channel mode against the mean-square loss condition of the
recovery packet (ncs.scheme.recovery, ncs.studies.loss_moment, docs/channel.md "Recovery"): bounded
below p* = e^{-2 A (D + 1) dt}, growing with the horizon above it; the Gilbert-Elliott condition
rho(diag(1 - k, 1 - h) P) < p* and its i.i.d. limits. NCS_FULL=1 measures the Gilbert-Elliott
chain on both sides too."""

from __future__ import annotations

import json
import os
import random

import numpy as np
import pytest

from ncs.scenario import GilbertLoss
from ncs.scheme.recovery import gilbert_rate
from ncs.studies import loss_moment

from support import ncs

pytestmark = pytest.mark.timeout(600)
FULL = os.environ.get("NCS_FULL") == "1"
HORIZON = 1000.0  # s: 200,000 ticks of the scalar plant, some 2 s of CPU a run


def _gilbert(p: float, r: float, k: float, h: float) -> GilbertLoss:
    return GilbertLoss(kind="gilbert", p=p, r=r, k=k, h=h)


def test_the_gilbert_elliott_rate_is_the_spectral_radius_and_has_the_iid_limits() -> None:
    """rho(diag(1 - k, 1 - h) P) against numpy's eigenvalues on random chains; rows of P alike (p + r = 1)
    give the mean loss rate, equal losses in both states the loss itself, k = 1 the stay in B lost."""
    rng = random.Random(7)
    for _ in range(200):
        p, r, k, h = (rng.random() for _ in range(4))
        matrix = np.diag([1 - k, 1 - h]) @ np.array([[1 - p, p], [r, 1 - r]])
        assert gilbert_rate(_gilbert(p, r, k, h)) == pytest.approx(max(abs(np.linalg.eigvals(matrix))), rel=1e-12)
        alike = _gilbert(p, 1 - p, k, h)
        assert gilbert_rate(alike) == pytest.approx(alike.rate, rel=1e-12)
        assert gilbert_rate(_gilbert(p, r, k, k)) == pytest.approx(1 - k, rel=1e-12, abs=1e-15)
        assert gilbert_rate(_gilbert(p, r, 1.0, h)) == pytest.approx((1 - h) * (1 - r), rel=1e-12, abs=1e-15)


def test_the_gilbert_elliott_rate_is_the_decay_of_loss_streaks_of_the_channel_s_own_chain() -> None:
    """P(n packets in a row lost) from ncs's chain (ncs.network.loss.GilbertElliott, 400,000 packets)
    falls by rho per packet: the ratio of the counts at n = 8 and n = 4 against rho^4, within 10 % (its
    sampling error is some 2 %)."""
    from ncs.network.loss import GilbertElliott

    loss = _gilbert(0.05, 0.1, 1.0, 0.1)
    chain = GilbertElliott(loss, random.Random(3))
    lost = [chain() for _ in range(400_000)]
    runs = [sum(all(lost[i:i + n]) for i in range(len(lost) - n)) for n in (4, 8)]
    assert runs[1] / runs[0] == pytest.approx(gilbert_rate(loss) ** 4, rel=0.1)


def test_ncs_theory_states_the_gilbert_elliott_condition_only_for_a_gilbert_elliott_channel() -> None:
    def bounds(*sets: str) -> dict[str, dict]:
        out = json.loads(ncs("theory", "scalar", "--json", *(f"--set={s}" for s in sets)).stdout)
        return {b["equation"]: b for b in out["modes"][0]["bounds"]}

    assert "recovery rho_GE" not in bounds("channel.loss=0.3")
    above = bounds(f"channel.loss={loss_moment.LAWS[-1]}")["recovery rho_GE"]
    assert above["value"] == pytest.approx(0.81) and above["valid"] and above["note"].startswith("not below p*")
    below = bounds(f"channel.loss={loss_moment.LAWS[-2]}")["recovery rho_GE"]
    assert below["value"] == pytest.approx(0.3) and below["note"].startswith("below p*")
    assert not bounds(f"channel.loss={loss_moment.LAWS[-2]}", "scheme.recovery=false")["recovery rho_GE"]["valid"]


def _growth(law: str, seeds: range) -> loss_moment.Moment:
    return loss_moment.measure(loss_moment.scenario(law, HORIZON), seeds)


def test_the_second_moment_levels_off_below_p_star_and_grows_with_the_horizon_above_it() -> None:
    """The scalar design (p* = 0.573, D = 9), its own channel, 1000 s, the running average of |z|^2/J^2
    at 1000 s over at 10 s ("growth"). Why neither side can flip:

    * p = 0.3: p e^{4 A (D + 1) dt} = 0.91 < 1, so even |z|^4 has a finite mean and the average over
      some 2,000 loss-and-recovery cycles concentrates: growth 1.06 and 1.19 on seeds 1 and 2 (the
      initial state weighs on the first 10 s), against the bound 2;
    * p = 0.8: the average rides on the longest streak of losses, which grows as ln t / ln(1/p), so the
      average grows as t^(2 A (D + 1) dt / ln(1/p) - 1) = t^1.49, ~950 over two decades; one seed's
      log-growth spreads by ~3 (a Gumbel streak length of scale 1/ln(1/p) = 4.5 losses, each a
      factor e^{2 A (D + 1) dt} = 1.74); the geometric mean over 4 seeds measured 1.8e4, against the
      bound 30: 6.4 in log, over 3 standard deviations of that mean (1.7);
    * the losses come from their own random stream (ncs.network.loss), and both margins are factors
      of 2 and 600: no roundoff reaches them.
    """
    below = _growth("0.3", range(1, 3))
    above = _growth("0.8", range(1, 5))
    assert below.rate < below.limit < above.rate
    assert 0.5 < below.growth < 2, below
    assert above.growth > 30, above
    assert min(r[-1] for r in above.running) > 100 * max(r[-1] for r in below.running)


@pytest.mark.skipif(not FULL, reason="NCS_FULL=1: 6 runs of 1000 s")
def test_the_gilbert_elliott_condition_holds_the_measured_second_moment_on_both_sides() -> None:
    """The chain of rate 0.3 (mean loss 0.107) levels off; that of rate 0.81 grows, at the mean loss 0.3
    that independent losses survive (the test above): growth measured 1.04 (2 seeds) and 1.4e3 (4)."""
    below = _growth(loss_moment.LAWS[-2], range(1, 3))
    above = _growth(loss_moment.LAWS[-1], range(1, 5))
    assert below.rate < below.limit < above.rate
    assert 0.5 < below.growth < 2, below
    assert above.growth > 30, above
