"""The delay check t_c - t_s <= gamma (eq. gammma) against roundoff (docs/channel.md, "Delays past
gamma"): without recovery a retransmission's t_s is the tick before it leaves (|z| >= J there
already), so a draw of D ticks gives t_c - t_s = (D + 1) dt = gamma exactly; as floats t_c = c dt
and t_s are each rounded to an ulp of the run's time, which passes the relative allowance
DELAY_SLACK of gamma from some 200 s on. Such a delay is within the bound, not a violation."""

from __future__ import annotations

from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st

from ncs.plants.model import design_for
from ncs.runtime.local import simulate
from ncs.scenario import load
from ncs.verdict.guarantees import late

SCALAR = Path(__file__).resolve().parent.parent / "scenarios" / "scalar.toml"
DT, GAMMA, D = 0.005, 0.05, 9  # scalar.toml: gamma = 10 dt, D = 9 with scheme.localize


@given(tick=st.integers(1, 2 * 10**8))
def test_a_delay_of_exactly_gamma_is_not_late_at_any_time_and_one_past_it_is(tick: int) -> None:
    """A t_s on tick k - 1, delivered D ticks after tick k: (D + 1) dt = gamma exactly, at any time
    up to 10^6 s; a tick later, or a t_s a microsecond earlier, is late."""
    t_s, t_c = (tick - 1) * DT, (tick + D) * DT
    assert not late(t_c - t_s, GAMMA, t_c)
    assert late(t_c + DT - t_s, GAMMA, t_c + DT)
    assert late(t_c - (t_s - 1e-6), GAMMA, t_c)


def test_a_long_lossy_run_without_recovery_counts_no_delay_of_exactly_gamma_as_late() -> None:
    """The scalar plant, 20 % lost, every draw D ticks, the paper's packet after every give-up, 600 s:
    every retransmission delivered has t_c - t_s = gamma exactly (the longest delay the run saw is
    gamma to roundoff), and none is counted past it (18 were, before the allowance grew with t_c)."""
    sc, _ = load(SCALAR, ["channel.loss=0.2", 'channel.delay="max"', "duration=600", "scheme.recovery=false"])
    assert (sc.dt, sc.channel.gamma, sc.max_delay_ticks) == (DT, GAMMA, D)
    run = simulate(design_for(sc)).summary
    mode = run.modes[0]
    assert mode.lost > 100 and mode.retransmissions == mode.lost
    assert abs(mode.max_delay - GAMMA) < 1e-12
    check = next(c for c in run.checks if c.name.endswith("t_c - t_s <= gamma (eq. (3))"))
    assert check.violations == 0 and check.of == mode.receptions
