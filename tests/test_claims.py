"""Every check of ncs.studies.claims can fail: each is fed numbers where the paper's statement is
false and says "does not hold", and numbers where it is true and says "holds"; ISpS is judged mode
by mode, and on the pendulum the marginal mode's drift makes it fail."""

from __future__ import annotations

import math
from pathlib import Path

from ncs.studies import claims, figures
from ncs.studies.claims import Claim, ModeError

X = [0.01, 0.02, 0.03]


def test_below_at_small_gamma() -> None:
    assert claims.below_at_small_gamma("r", X, [1.0, 2.0, 9.0], 3.0).holds is True
    assert claims.below_at_small_gamma("r", X, [4.0, 2.0, 9.0], 3.0).holds is False
    # below only where the packet size clamps at 0: a rate of 0 says nothing about timing
    clamped = claims.below_at_small_gamma("r", X, [0.0, 9.0, 9.0], 3.0, [True, False, False])
    assert clamped.holds is False and "clamps at 0" in clamped.evidence


def test_every_seed_below_at_small_gamma() -> None:
    """A mean below the line does not hide a seed above it."""
    assert claims.every_seed_below_at_small_gamma("R_s", X, [[1.0, 2.0], [2.0, 2.5], [9.0, 9.0]], 3.0).holds is True
    hidden = claims.every_seed_below_at_small_gamma("R_s", X, [[1.0, 4.0], [2.0, 2.5], [9.0, 9.0]], 3.0)
    assert 2.5 < 3.0 and hidden.holds is False  # the mean at 0.01 s, 2.5, is below the line; a seed is not
    assert "1 to 4 bit/s" in hidden.evidence and "every one of its 2 seed(s)" in hidden.statement


def test_below_for_every_seed() -> None:
    """Timing below no-timing (the comparison figures' thesis): every seed below every seed at every
    gamma; seeds that overlap, a ranking that flips, or a gamma without runs do not make it hold."""
    timing, blind = [[1.0, 2.0], [5.0, 6.0], [9.0, 9.5]], [[4.0, 4.5], [7.0, 8.0], [12.0, 13.0]]
    assert claims.below_for_every_seed("s", "timing", "no-timing", X, timing, blind).holds is True
    overlap = claims.below_for_every_seed("s", "timing", "no-timing", X, timing, [[4.0, 4.5], [5.5, 8.0], [12.0, 13.0]])
    assert overlap.holds is False and "overlap at gamma = 0.02 s" in overlap.evidence  # means 5.5 < 6.75: a seed crosses
    flipped = claims.below_for_every_seed("s", "timing", "no-timing", X, timing, [[4.0, 4.5], [7.0, 8.0], [9.0, 9.2]])
    assert flipped.holds is False and "the ranking flips at gamma = 0.03 s: no-timing 9.1 against timing 9.25" \
        in flipped.evidence and "at 2 of 3 values" in flipped.evidence
    assert claims.below_for_every_seed("s", "timing", "no-timing", X, [*timing[:2], []], blind).holds is None


def test_above_at_large_gamma() -> None:
    assert claims.above_at_large_gamma("r", X, [1.0, 4.0, 5.0], 3.0).holds is True
    assert claims.above_at_large_gamma("r", X, [1.0, 4.0, 2.0], 3.0).holds is False


def test_increases_with_gamma() -> None:
    assert claims.increases_with_gamma("r", X, [1.0, 1.0, 2.0]).holds is True
    assert claims.increases_with_gamma("r", X, [1.0, 3.0, 2.0]).holds is False


def test_below_where_valid() -> None:
    assert claims.below_where_valid("n", "s", X, [5.0, 1.0, 2.0], [False, True, True], [2.0, 2.0, 3.0]).holds is True
    assert claims.below_where_valid("n", "s", X, [5.0, 1.0, 9.0], [False, True, True], [2.0, 2.0, 3.0]).holds is False
    assert claims.below_where_valid("n", "s", X, [5.0] * 3, [False] * 3, [2.0] * 3).holds is None


def test_at_most_and_exceeds() -> None:
    assert claims.at_most("s", 1.0, 2.0, "v").holds is True
    assert claims.at_most("s", 2.5, 2.0, "v").holds is False
    assert claims.exceeds("s", 2.5, 2.0, "v").holds is True
    assert claims.exceeds("s", 1.0, 2.0, "v").holds is False


def test_grows_with_delay() -> None:
    assert claims.grows_with_delay("o", [0.1, 0.3, 0.2, 0.4], [1.0, 3.0, 2.0, 3.5]).holds is True
    assert claims.grows_with_delay("o", [0.1, 0.3, 0.2, 0.4], [3.0, 1.0, 2.0, 0.5]).holds is False
    assert claims.grows_with_delay("o", [0.1, 0.2], [1.0, 2.0]).holds is None


def test_a_statement_that_holds_by_construction_says_so() -> None:
    """Holding by construction is no evidence, and the line says so; numbers that contradict it
    still say "does not hold"."""
    held = claims.by_construction(Claim("s", True, "e"), "the stamp spans the run")
    assert held.verdict == "holds by construction (no evidence)" and "by construction: the stamp" in held.line()
    assert claims.by_construction(Claim("s", False, "e"), "why").verdict == "does not hold here"


def test_a_statement_on_a_garbled_caption_cannot_be_checked() -> None:
    """Whatever ncs's own choice of the garbled parameter gives, the paper's statement is not decided."""
    for inner in (Claim("s", True, "e1"), Claim("s", False, "e2")):
        c = claims.on_garbled_caption(inner, "the caption's lambda")
        assert c.holds is None and c.verdict == "cannot be checked here"
        assert "the caption's lambda" in c.evidence and inner.verdict in c.evidence and inner.evidence in c.evidence


def test_drift_exponent() -> None:
    """t^p read from a run: 1 for a constant push, 0.5 for sqrt(t) (a random walk's scale), about 0
    for an error that levels off within the run's first quarter; nan for one that never moved."""
    t = [k / 1000 for k in range(1001)]
    assert math.isclose(claims.drift_exponent([3.0 + 2 * s for s in t]), 1.0, rel_tol=1e-9)
    assert math.isclose(claims.drift_exponent([math.sqrt(s) for s in t]), 0.5, rel_tol=1e-2)
    assert claims.drift_exponent([1 - math.exp(-50 * s) for s in t]) < 0.01
    assert math.isnan(claims.drift_exponent([1.0] * 10))


def _mode(name: str, bound: float, max_abs: float, growth: float) -> ModeError:
    return ModeError(name, bound, max_abs, growth)


def test_isps_per_mode() -> None:
    """Bounded modes within their bounds and no mode without one: holds. A mode beyond its bound, or
    one without a bound that drifts, in any run: does not hold. A mode without a bound that no run
    moves: cannot be decided from these runs."""
    stable, unstable = _mode("mode 3", 2.0, 1.0, 0.4), _mode("mode 1", 0.08, 0.07, 0.0)
    assert claims.isps_per_mode([("uniform", [unstable, stable])]).holds is True
    assert claims.isps_per_mode([("uniform", [unstable, _mode("mode 3", 2.0, 2.5, 0.4)])]).holds is False
    drift = claims.isps_per_mode([("uniform", [unstable, stable]),
                                  ("worst", [unstable, _mode("mode 2", math.inf, 1.6, 1.0), stable])])
    assert drift.holds is False and "under worst: mode 2: drifts" in drift.evidence and "like t^1.00" in drift.evidence
    still = claims.isps_per_mode([("none", [unstable, _mode("mode 2", math.inf, 0.0, math.nan)])])
    assert still.holds is None and "no drift in this run" in still.evidence


def test_the_pendulum_is_not_isps_its_marginal_mode_drifts(tmp_path: Path) -> None:
    """Fig. 6(c)'s run under the worst constant w: the unstable mode (on the channel) and the stable
    ones stay within their bounds, the marginal mode (eigenvalue 0, estimated open loop) integrates
    its disturbance, |z| growing like t (measured: t^1.00, 1.65 at 5 s), and the cart with it; the
    paper's "the plant is ISpS" does not hold. Sending the marginal mode too bounds every mode."""
    a = figures._recorded("pendulum", (*figures.SIMRESPAND_ABC, figures.WORST), tmp_path / "worst.mcap")
    modes = figures.mode_errors(a)
    marginal = [m for m in modes if not math.isfinite(m.bound)]
    assert len(marginal) == 1 and "eigenvalue 0," in marginal[0].name and marginal[0].growth > 0.9
    assert all(m.max_abs <= m.bound for m in modes if m is not marginal[0])
    claim = claims.isps_per_mode([("worst", modes)])
    assert claim.holds is False and "drifts" in claim.evidence
    cart = [x[0] for x in a.series.x]
    assert claims.drift_exponent(cart) > 0.9  # the cart's position grows like t with it

    sent = figures._recorded("pendulum", (*figures.SIMRESPAND_ABC, figures.WORST, 'scheme.modes="unstable+marginal"'),
                             tmp_path / "sent.mcap")
    assert claims.isps_per_mode([("worst", figures.mode_errors(sent))]).holds is True
