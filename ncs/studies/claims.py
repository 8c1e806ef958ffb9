"""What the paper states about a figure, checked against the figure's own numbers.

Each function takes the numbers a figure draws and returns a `Claim`: the statement in words,
whether these numbers show it (True), contradict it (False) or cannot decide it (None), and the
numbers that decide. `ncs figures` writes every claim into index.md beside the figure, so a
reader sees where the measured numbers do not show what the paper states.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass

# a bound drawn on a grid "drops" where it falls by more than roundoff from one value to the next
DROP_TOLERANCE = 1e-12


@dataclass(frozen=True)
class Claim:
    statement: str  # what the paper states, in words
    holds: bool | None  # None: these numbers cannot decide it
    evidence: str  # the numbers that decide it

    @property
    def verdict(self) -> str:
        return {True: "holds", False: "does not hold here", None: "cannot be checked here"}[self.holds]

    def line(self) -> str:
        return f"**{self.verdict}**: {self.statement}: {self.evidence}"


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
