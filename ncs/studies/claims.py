"""What the paper states about a figure, checked against the figure's own numbers.

Each function takes the numbers a figure draws and returns a `Claim`: the statement in words,
whether these numbers show it (True), contradict it (False) or cannot decide it (None), and the
numbers that decide. `ncs figures` writes every claim into index.md beside the figure, so a
reader sees where the measured numbers do not show what the paper states.

Every check can fail (tests/test_claims.py feeds each numbers where the statement is false). A
measured statement holds only if it holds for every seed, never for a mean that hides one where
it fails; a statement that follows from how ncs builds the run is marked as such
(`by_construction`), and one that rests on a caption the paper prints garbled cannot be checked
(`on_garbled_caption`).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass

# a bound drawn on a grid "drops" where it falls by more than roundoff from one value to the next
DROP_TOLERANCE = 1e-12
# a mode "drifts" when its error grows at least like t^DRIFT over a run: a random walk (uniform w on
# a marginal mode) grows like t^0.5, a constant push like t; a bounded error levels off (t^0)
DRIFT = 0.25


@dataclass(frozen=True)
class Claim:
    statement: str  # what the paper states, in words
    holds: bool | None  # None: these numbers cannot decide it
    evidence: str  # the numbers that decide it
    construction: str = ""  # why it holds whatever the run, if it does: then holding is no evidence

    @property
    def verdict(self) -> str:
        if self.holds and self.construction:
            return "holds by construction (no evidence)"
        return {True: "holds", False: "does not hold here", None: "cannot be checked here"}[self.holds]

    def line(self) -> str:
        why = f" (by construction: {self.construction})" if self.construction else ""
        return f"**{self.verdict}**: {self.statement}: {self.evidence}{why}"


def by_construction(claim: Claim, why: str) -> Claim:
    """`claim`, marked as one that holds by how ncs builds the run (`why`): its holding is no
    evidence for the paper. Numbers that contradict it still say "does not hold"."""
    return Claim(claim.statement, claim.holds, claim.evidence, why)


def on_garbled_caption(claim: Claim, garble: str) -> Claim:
    """A statement about a figure whose caption prints a parameter in a form that cannot be what
    was run (`garble`): these numbers decide it only for ncs's own choice of that parameter, so not
    the paper's statement. Cannot be checked; what ncs's choice gives is said beside."""
    return Claim(claim.statement, None, f"it rests on {garble}; with ncs's own choice instead it would be "
                                        f"\"{claim.verdict}\" ({claim.evidence})")


def _at(xs: Sequence[float]) -> str:
    return ", ".join(f"{x:.3g}" for x in xs)


def _leading(flags: Sequence[bool]) -> int:
    """How many of the first values have `flags` set, before the first that has not."""
    return next((i for i, f in enumerate(flags) if not f), len(flags))


def below_at_small_gamma(what: str, x: Sequence[float], y: Sequence[float], line: float,
                         clamped: Sequence[bool] | None = None) -> Claim:
    """`what` is below the data-rate line `line` for small gamma: at the smallest gamma drawn and
    on from there, and not only where its packet size clamps at 0 (`clamped`: a rate of 0, no
    packet needed at all, says nothing about timing carrying information)."""
    statement = f"for small gamma, {what} is below the data-rate line {line:.4g} bit/s"
    below = [v < line for v in y]
    n = _leading(below)
    count = f"below it at {sum(below)} of {len(y)} values of gamma drawn"
    if n == 0:
        return Claim(statement, False, f"{count}; at the smallest, {x[0]:.3g} s, it is {y[0]:.4g} bit/s")
    zero = [xi for xi, c in zip(x[:n], clamped or [False] * n) if c]
    upto = f"for gamma up to {x[n - 1]:.3g} s" + (f", above it from {x[n]:.3g} s ({y[n]:.4g} bit/s)" if n < len(y) else "")
    if len(zero) == n:
        return Claim(statement, False, f"{count}; {upto}; but only where its packet size clamps at 0 "
                                       f"(gamma = {_at(zero)} s): a rate of 0, no packet needed at all")
    return Claim(statement, True, f"{count}: {upto} ({y[0]:.4g} bit/s at {x[0]:.3g} s)")


def every_seed_below_at_small_gamma(what: str, x: Sequence[float], runs: Sequence[Sequence[float]],
                                    line: float) -> Claim:
    """A measured `what` below `line` for small gamma, for every seed: `runs[i]` holds the value of
    each seed at x[i], and a gamma counts as below only if its highest seed is (a mean below the
    line can hide a seed above it)."""
    claim = below_at_small_gamma(f"{what} (every one of its {min(map(len, runs))} seed(s))", x,
                                 [max(r) for r in runs], line)
    spread = f"; seeds at {x[0]:.3g} s: {min(runs[0]):.4g} to {max(runs[0]):.4g} bit/s"
    return Claim(claim.statement, claim.holds, claim.evidence + spread)


def below_for_every_seed(statement: str, lower: str, upper: str, x: Sequence[float],
                         lower_runs: Sequence[Sequence[float]], upper_runs: Sequence[Sequence[float]]) -> Claim:
    """`statement`: `lower` needs less than `upper` at every gamma drawn, for every seed: at x[i] the
    highest of `lower_runs[i]` (one value per seed) below the lowest of `upper_runs[i]` (a mean below
    can hide a seed above). The evidence names where the seeds overlap and where the ranking flips
    (`upper`'s mean at or below `lower`'s); a gamma without runs of both leaves it undecided."""
    run = [i for i in range(len(x)) if lower_runs[i] and upper_runs[i]]
    apart = [i for i in run if max(lower_runs[i]) < min(upper_runs[i])]
    flips = [i for i in run if statistics.fmean(upper_runs[i]) <= statistics.fmean(lower_runs[i])]
    overlap = [i for i in run if i not in apart and i not in flips]
    parts = [f"every seed of {lower} below every seed of {upper} at {len(apart)} of {len(x)} values of gamma"]
    if overlap:
        parts.append(f"their seeds overlap at gamma = {_at([x[i] for i in overlap])} s")
    if flips:
        parts.append(f"the ranking flips at gamma = {_at([x[i] for i in flips])} s: " + ", ".join(
            f"{upper} {statistics.fmean(upper_runs[i]):.4g} against {lower} {statistics.fmean(lower_runs[i]):.4g} "
            "bit/s" for i in flips))
    if len(run) < len(x):
        parts.append(f"no runs of both at gamma = {_at([xi for i, xi in enumerate(x) if i not in run])} s")
    holds = False if len(apart) < len(run) else True if len(run) == len(x) else None
    return Claim(statement, holds, "; ".join(parts))


def above_at_large_gamma(what: str, x: Sequence[float], y: Sequence[float], line: float) -> Claim:
    """`what` exceeds the data-rate line for the larger gamma drawn (from some gamma on)."""
    statement = f"for larger gamma, {what} exceeds the data-rate line {line:.4g} bit/s"
    n = _leading([v > line for v in reversed(y)])
    if n == 0:
        return Claim(statement, False, f"at the largest gamma, {x[-1]:.3g} s, it is {y[-1]:.4g} bit/s")
    return Claim(statement, True, f"above it from gamma = {x[len(y) - n]:.3g} s on ({y[-1]:.4g} bit/s at {x[-1]:.3g} s)")


def increases_with_gamma(what: str, x: Sequence[float], y: Sequence[float]) -> Claim:
    """`what` increases as gamma increases: it never drops from one gamma drawn to the next."""
    drops = [(x[i + 1], y[i], y[i + 1]) for i in range(len(y) - 1)
             if y[i + 1] < y[i] - DROP_TOLERANCE * max(abs(y[i]), 1.0)]
    statement = f"as gamma increases, {what} increases"
    if not drops:
        return Claim(statement, True, f"it never drops over the {len(y)} values of gamma drawn")
    return Claim(statement, False, f"it drops {len(drops)} time(s) over the {len(y)} values of gamma drawn, at gamma = "
                                   + ", ".join(f"{g:.3g} s ({a:.4g} to {b:.4g} bit/s)" for g, a, b in drops))


def below_where_valid(what: str, other: str, x: Sequence[float], y: Sequence[float], valid: Sequence[bool],
                      bound: Sequence[float]) -> Claim:
    """`what` (drawn only where its hypotheses hold) lies at or below `other` wherever it is valid."""
    statement = f"{what} lies at or below {other}"
    checked = [(xi, a, b) for xi, a, b, v in zip(x, y, bound, valid) if v]
    if not checked:
        return Claim(statement, None, f"its hypotheses fail at every one of the {len(x)} values of gamma drawn")
    above = [xi for xi, a, b in checked if a > b]
    where = f"at the {len(checked)} of {len(x)} values of gamma where its hypotheses hold (from {checked[0][0]:.3g} s)"
    if above:
        return Claim(statement, False, f"above it {where}: at gamma = {_at(above)} s")
    return Claim(statement, True, where)


def at_most(statement: str, value: float, bound: float, value_name: str, bound_name: str = "") -> Claim:
    """A measured `value` within `bound`."""
    against = f"{bound_name} {bound:.6g}" if bound_name else f"{bound:.6g}"
    return Claim(statement, value <= bound, f"{value_name} {value:.6g} against {against}")


def exceeds(statement: str, value: float, bound: float, value_name: str, bound_name: str = "") -> Claim:
    """A measured `value` beyond `bound`."""
    against = f"{bound_name} {bound:.6g}" if bound_name else f"{bound:.6g}"
    return Claim(statement, value > bound, f"{value_name} {value:.6g} against {against}")


def _ranks(v: Sequence[float]) -> list[float]:
    """Each value's rank, ties at their mean rank."""
    order = sorted(range(len(v)), key=lambda i: v[i])
    out = [0.0] * len(v)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and v[order[j + 1]] == v[order[i]]:
            j += 1
        for k in order[i:j + 1]:
            out[k] = (i + j) / 2
        i = j + 1
    return out


def rank_correlation(a: Sequence[float], b: Sequence[float]) -> float:
    """Spearman's rank correlation of a and b; nan for fewer than 3 pairs or a constant one."""
    try:
        return statistics.correlation(_ranks(a), _ranks(b)) if len(a) >= 3 else math.nan
    except statistics.StatisticsError:  # one of them constant
        return math.nan


def grows_with_delay(what: str, delays: Sequence[float], amounts: Sequence[float]) -> Claim:
    """`what` depends on the delay: per event, it rises with t_c - t_s (rank correlation > 0)."""
    statement = f"{what} depends on the delay"
    r = rank_correlation(delays, amounts)
    if math.isnan(r):
        return Claim(statement, None, f"{len(delays)} event(s): too few to tell")
    return Claim(statement, r > 0, f"rank correlation with t_c - t_s {r:.3g} over {len(delays)} events")


@dataclass(frozen=True)
class ModeError:
    """One mode's estimation error z_i = (P^-1 (x - x^))_i over a run, for `isps_per_mode`."""

    name: str  # "mode 3 (eigenvalue 0, estimated open loop)"
    bound: float  # bounds |z_i| whatever the run's length; math.inf: no such bound (a marginal mode)
    max_abs: float  # the run's largest |z_i|
    growth: float  # p: |z_i - z_i(0)| grew like t^p over the run (drift_exponent); nan: it stayed 0


def drift_exponent(values: Sequence[float]) -> float:
    """How |v - v(0)| grows over a run sampled evenly in time: p with max_{t <= T} |v - v(0)| growing
    like t^p from T/4 to T (log(R(T)/R(T/4))/log 4 of the running maximum R). About 0 for an error
    that levels off, 0.5 for a random walk, 1 for a constant push; nan if it never moved by T/4."""
    v0 = values[0]
    quarter = max(abs(v - v0) for v in values[:(len(values) - 1) // 4 + 1])  # up to a quarter of the run
    whole = max(abs(v - v0) for v in values)
    return math.log(whole / quarter) / math.log(4) if quarter > 0 else math.nan


def isps_per_mode(runs: Sequence[tuple[str, Sequence[ModeError]]]) -> Claim:
    """The plant is ISpS (bounded state for a bounded disturbance, whatever the run's length), judged
    mode by mode: A - BK Hurwitz makes x bounded iff the estimation error e is (the paper's
    Proposition practicalstb), and e is bounded iff every mode's z_i is. A mode with a bound
    independent of t (Lemma 1's for a channel mode, |z_i(0)| + M_i/|Re lambda_i| for a stable one
    estimated open loop) holds if the run stays within it; a mode with none (a marginal one
    estimated open loop: z_i integrates its disturbance) contradicts the statement when a run
    shows it drifting (|z_i - z_i(0)| growing like t^p, p >= DRIFT), and leaves it undecided when
    none does. `runs`: (the run's disturbance, its modes) for each run."""
    statement = "the plant is ISpS: every mode's estimation error stays within a bound independent of the run's length"
    failed = undecided = False
    parts = []
    for label, modes in runs:
        said = []
        for m in modes:
            if math.isfinite(m.bound):
                over = not m.max_abs <= m.bound
                failed |= over
                said.append((0 if over else 2, f"{m.name}: max |z| {m.max_abs:.4g} {'beyond' if over else 'within'} "
                                               f"its bound {m.bound:.4g}"))
            else:
                drifts = m.growth >= DRIFT
                failed, undecided = failed or drifts, undecided or not drifts
                grew = f"like t^{m.growth:.2f}" if math.isfinite(m.growth) else "not at all"
                said.append((0 if drifts else 1, f"{m.name}: {'drifts' if drifts else 'no drift in this run'}, no "
                                                 f"bound independent of t, |z - z(0)| grew {grew} (max |z| {m.max_abs:.4g})"))
        parts.append(f"under {label}: " + "; ".join(text for _, text in sorted(said, key=lambda p: p[0])))
    return Claim(statement, False if failed else None if undecided else True, ". ".join(parts))
