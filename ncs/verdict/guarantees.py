"""The one table of the guarantees a run is held to: each rule is written here and nowhere else.

A row says what must hold (`rule`, in the paper's symbols, with the paper's `label`), what its
cases are counted in (`unit`), which channel-mode kinds it applies to ("real", "complex",
"periodic", "no-timing", "no-timing-stamp": a user's kind of mode names one of them as its
`held_as`; "plant", "network" and "real time" for the checks that are about no mode), and, for a
mode's row, how it is held:

- `event`: when a case of it comes: every "tick", every packet "sent", every "reception" (the
  controller's jump), every "delivery"; "run" for a row held once, over the whole run;
- `limit`: its bound for the mode, a function of the mode kind's formulas (ChannelMode.limits,
  or any method of the kind), computed once; `bound` where the bound moves case to case;
- `measure`: the value of one case (None: the event is no case of it), and `compare` how the
  value breaks the bound (`Above` it, `Below` it, outside a `Window`, a `Ratio` past 1);
- `skip`: why a run is not held to it ("" when it is), `detail`: the check's numbers;
- `judge`: a "run" row's verdict, (violations, numbers), from the mode's counts.

The monitor (ncs.verdict.monitor) counts each row's cases and violations under its `key` (a
`Tally` of the mode's `ModeStats.rows`) and calls `on_violation` with the row; the checks
(ncs.verdict.report.checks), the recorder's warnings, the summary, the sweep's totals and the text
output all take the row from here. A new guarantee is one row here and, at most, one formula on
the mode kind; a row added to `TABLE` is counted, checked and reported with no other change.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from ncs.paper import cite
from ncs.scheme import theory
from ncs.scheme.design import ChannelMode
from ncs.scheme.mode_kinds import HELD_KINDS, Limits
from ncs.verdict.counts import Case, ModeStats, Subject, Tally

MODE_KINDS = HELD_KINDS  # a kind of mode is refused unless its held_as (or kind) is one of these
# the event-triggered modes: Sections III-V's, and the no-timing schemes' (ncs.scheme.cells, ncs.scheme.stamp)
EVENT = frozenset({"real", "complex", "no-timing", "no-timing-stamp"})
ALL_MODES = frozenset(MODE_KINDS)

# Roundoff allowances of two counted comparisons, far below any real violation: t_c = k dt and
# the encoded t_s are each rounded, so a delay of exactly gamma can come out an ulp of t_c above it
# (`late`: the ulp grows with the run's time, past the relative DELAY_SLACK of gamma from some
# 200 s on); a located t_s is found to the last bit of dt, so two of them can lie a hair closer than le:mine.
DELAY_SLACK = 1 + 1e-12
INTER_EVENT_SLACK = 1 - 1e-9


def longest_in_time(gamma: float, t_c: float) -> float:
    """The longest t_c - t_s within `gamma` (eq. gammma) to roundoff: t_c and t_s, both near `t_c`, are
    each rounded to half an ulp of it and dt by its own relative error, so a delay of exactly gamma (a
    retransmission's t_s on a tick, D + 1 ticks before t_c) comes out within two ulps of t_c of it."""
    return gamma * DELAY_SLACK + 2 * math.ulp(t_c)


def late(delay: float, gamma: float, t_c: float) -> bool:
    """t_c - t_s = `delay` past `gamma` by more than roundoff (`longest_in_time`)."""
    return delay > longest_in_time(gamma, t_c)

Event = Literal["tick", "sent", "reception", "delivery", "run"]


@dataclass(frozen=True)
class Above:
    """Broken by a value above the bound (times `slack`, a roundoff allowance); the worst is the largest."""

    slack: float = 1.0
    start: float = 0.0

    def broken(self, value: float, limit: float) -> tuple[float, float] | None:
        """(the value, the bound) of a case that breaks it; None for one that holds."""
        return (value, limit) if value > limit * self.slack else None

    def worse(self, worst: float, value: float) -> float:
        return max(worst, value)


@dataclass(frozen=True)
class Below(Above):
    """Broken by a value below the bound (times `slack`); the worst is the smallest."""

    start: float = math.inf

    def broken(self, value: float, limit: float) -> tuple[float, float] | None:
        return (value, limit) if value < limit * self.slack else None

    def worse(self, worst: float, value: float) -> float:
        return min(worst, value)


@dataclass(frozen=True)
class Ratio(Above):
    """Broken when value / bound passes 1 (the ratio the summary reports); the worst is the largest value."""

    def broken(self, value: float, limit: float) -> tuple[float, float] | None:
        return (value, limit) if value / limit > 1 else None


@dataclass(frozen=True)
class Window(Above):
    """A signed value held to (how far above 0, how far below 0) it may be, each times `slack`;
    the worst is the largest size."""

    def broken(self, value: float, limit: tuple[float, float]) -> tuple[float, float] | None:  # type: ignore[override]
        bound = limit[0] if value > 0 else limit[1]
        return (abs(value), bound) if abs(value) > bound * self.slack else None

    def worse(self, worst: float, value: float) -> float:
        return max(worst, abs(value))


Measure = Callable[[Subject, Case], "float | None"]
Detail = Callable[[Subject, Tally], str]


@dataclass(frozen=True, kw_only=True)
class Guarantee:
    key: str  # the row's own name: its Tally in ModeStats.rows, its checks' `key`
    rule: str  # what must hold, in the paper's symbols
    label: str  # the paper's label for it; "" for a rule of ncs's own
    unit: str  # what its cases are: ticks, receptions, packets, ...
    kinds: frozenset[str]
    event: Event  # when a case of it comes
    labels: Mapping[str, str] = field(default_factory=dict)  # a kind whose label differs (Section V's own)
    limit: Callable[[Subject], Any] | None = None  # its bound for a mode, computed once
    bound: Callable[[Subject, Case], float] | None = None  # one case's bound, where it moves (not `limit`)
    measure: Measure | None = None  # one case's value; None: a row counted by its own code (plant, network, ...)
    compare: Above = Above()
    skip: Callable[[Subject], str] | None = None  # why a mode is not held to it ("" when it is)
    detail: Detail | None = None  # the check's numbers, from the mode's tally
    judge: Callable[[Subject, ModeStats, float], tuple[int, str]] | None = None  # a "run" row's verdict over T s

    def label_for(self, kind: str) -> str:
        return self.labels.get(kind, self.label)

    def citation(self, kind: str) -> str:
        """The label as the compiled paper numbers it: 'Lemma 2', 'eq. (14)', 'eq. (3)'."""
        return cite(self.label_for(kind))

    @property
    def name(self) -> str:
        """The rule with its paper label, as a check names it without its scope."""
        return self.rule + (f" ({cite(self.label)})" if self.label else "")

    def tally(self, subject: Subject) -> Tally:
        """A fresh tally of the row for a mode: its bound, and why the mode is not held to it."""
        return Tally(limit=None if self.limit is None else self.limit(subject), worst=self.compare.start,
                     off="" if self.skip is None else self.skip(subject))


def rate_bounds(cm: ChannelMode, st: ModeStats, lim: Limits, T: float) -> tuple[float, float]:
    """(the rate bound the run obeys, the same over a run of length T): eq. uppertrig1234 x the
    largest g sent, and g (1/tau + 1/T), since N packets span N - 1 inter-event times; for the
    periodic baseline R/T_p and R (1/T_p + 1/T), its first sample being at t = 0."""
    g_sent = st.g_max or cm.g
    period = cm.sample_period()
    if period is not None:
        return g_sent / period, g_sent * (1 / period + 1 / T)
    return (theory.sufficient_rate_integer(cm.A, cm.J, cm.M, cm.rho0, g_sent).value,
            g_sent * (1 / lim.inter_event + 1 / T))


def _rate(per: str) -> Callable[[Subject, ModeStats, float], tuple[int, str]]:
    """The rate row's verdict: R_s against `rate_bounds` over the run, the run bound named `per`."""
    def judge(m: Subject, st: ModeStats, T: float) -> tuple[int, str]:
        R_s = st.bits / T
        bound_run, finite = rate_bounds(m.cm, st, m.limits, T)
        return int(R_s > finite), f"R_s {R_s:.4g} bit/s; {per} {bound_run:.4g}, over T = {T:g} s: {finite:.4g} bit/s"
    return judge


def _shortest(t: Tally) -> str:
    return f"{t.worst:.6g}" if t.cases else "-"


QUANTIZER_RANGE = Guarantee(key="overflows", rule="z(t_s) inside the quantizer range", label="", unit="samples",
                            kinds=frozenset({"periodic"}), event="sent", measure=lambda m, c: abs(c.z),
                            bound=lambda m, c: m.cm.range(c.tick), detail=lambda m, t: f"{t.violations} outside")
ERROR = Guarantee(key="z_over", rule="|z| <= J e^(A gamma) + (M/A)(e^(A gamma) - 1)", label="lem:uperboundz",
                  unit="ticks", kinds=EVENT, event="tick", limit=lambda m: m.limits.z, measure=lambda m, c: abs(c.z),
                  detail=lambda m, t: f"max |z| {t.worst:.6g}, bound {t.limit:.6g}")
ERROR_PERIODIC = Guarantee(key="z_over_periodic", rule="|z| <= e^(A gamma) L + (M/A)(e^(A gamma) - 1)", label="",
                           unit="ticks", kinds=frozenset({"periodic"}), event="tick", limit=ERROR.limit,
                           measure=ERROR.measure, detail=ERROR.detail)
JUMP = Guarantee(key="post_over", rule="|z(t_c+)| <= rho0 J", label="eq:jump-upp-suffpart", unit="receptions",
                 kinds=EVENT, labels={"complex": "eq:jump-upp-HD"}, event="reception", limit=lambda m: m.limits.post,
                 measure=lambda m, c: abs(c.z_post), compare=Ratio(),
                 detail=lambda m, t: f"largest |z(t_c+)|/(rho0 J) {t.worst / t.limit:.4g}")
INTER_EVENT = Guarantee(key="short_intervals", rule="inter-event time >= tau", label="le:mine", unit="intervals",
                        kinds=EVENT, event="sent", limit=lambda m: m.limits.inter_event, measure=lambda m, c: c.gap,
                        compare=Below(INTER_EVENT_SLACK),
                        detail=lambda m, t: f"shortest {_shortest(t)} s, tau {t.limit:.6g} s")
# the tighter bound of ncs.scheme.cycle (the paper's decoder), where the run meets its hypotheses (skipped where not)
CYCLE = Guarantee(key="short_cycles", rule="inter-event time >= the cycle from t_s (ncs.scheme.cycle)", label="",
                  unit="intervals", kinds=frozenset({"real", "complex"}), event="sent",
                  limit=lambda m: m.limits.cycle, skip=lambda m: m.limits.cycle_off, measure=lambda m, c: c.gap,
                  compare=Below(INTER_EVENT_SLACK),
                  detail=lambda m, t: f"shortest {_shortest(t)} s, cycle from t_s {t.limit:.6g} s")
DELAY = Guarantee(key="late", rule="t_c - t_s <= gamma", label="gammma", unit="packets", kinds=ALL_MODES,
                  event="delivery", limit=lambda m: m.limits.delay, measure=lambda m, c: c.delay,
                  bound=lambda m, c: longest_in_time(m.limits.delay, c.t),
                  detail=lambda m, t: f"longest {t.worst:.6g} s, gamma {m.cm.gamma:g} s")


def _stamp_error(m: Subject, c: Case) -> float:
    """t_s - q(t_s): how far the decoder's q(t_s) is from the t_s the sensor encoded."""
    return c.t_s - m.cm.decoded_time_after(c.memory, c.bits, c.t)


def _window(m: Subject, t: Tally) -> str:
    return (f"largest |t_s - q| {t.worst:.6g} s, q early by at most {t.limit[0]:.6g} s, "
            f"late by at most {t.limit[1]:.6g} s")


# how close the no-timing decoders' q(t_s) is to t_s, against how early and how late the kind allows it
CELL = Guarantee(key="cell_over", rule="-ln(1 - eta)/A >= q(t_s) - t_s >= -ln(1 + eta)/A (the cell's window)",
                 label="nt-tol", unit="packets", kinds=frozenset({"no-timing"}), event="delivery",
                 limit=lambda m: m.limits.stamp, measure=_stamp_error, compare=Window(DELAY_SLACK), detail=_window)
STAMP = Guarantee(key="stamp_over", rule="|t_s - q(t_s)| <= H/2^g (the stamp's resolution)", label="nt-stamp",
                  unit="packets", kinds=frozenset({"no-timing-stamp"}), event="delivery", limit=CELL.limit,
                  measure=_stamp_error, compare=Window(DELAY_SLACK), detail=_window)
RATE = Guarantee(key="rate", rule="R_s <= g (1/tau + 1/T)", label="uppertrig1234", unit="run", kinds=EVENT,
                 event="run", judge=_rate("g/tau"))
# the baseline's: N samples at 0, T_p, 2 T_p, ... within a run of length T, N <= T/T_p + 1, so R_s <= R (1/T_p + 1/T)
RATE_PERIODIC = Guarantee(key="rate_periodic", rule="R_s <= R (1/T_p + 1/T)", label="", unit="run",
                          kinds=frozenset({"periodic"}), event="run", judge=_rate("R/T_p"))
# a channel mode past its point of no return (ncs.scheme.no_return), or a state beyond the bound its design
# implies (ncs.scheme.state_bound) or plant.state_bound, or not finite: counted by the monitor's own code
DIVERGED = Guarantee(key="diverged_ticks",
                     rule="not diverged: no |z| past its point of no return, every state finite and within the state bound",
                     label="", unit="ticks", kinds=frozenset({"plant"}), event="tick")
# a shared network's delay: each packet's exact delay (from the tick it left to its arrival) within the
# worst case the network's analysis derives for its flow (ncs.network, docs/network.md)
NETWORK_DELAY = Guarantee(key="over_bound", rule="delta <= the delay bound the network's analysis derives", label="",
                          unit="packets", kinds=frozenset({"network"}), event="delivery")
# a realtime run kept real time: at most 1 % of its ticks later than the limit (ncs.verdict.wallclock)
REAL_TIME_KEPT = Guarantee(key="tick_late", rule="p99 tick lateness <= clock.lateness_limit (real time kept)", label="",
                           unit="run", kinds=frozenset({"real time"}), event="run")
WALL_CLOCK_DELAY = Guarantee(key="wall_late", rule="wall-clock t_c - t_s <= gamma", label="gammma", unit="packets",
                             kinds=frozenset({"real time"}), event="delivery")

# in the order a run's checks list them: per mode, then the plant; a real-time run's apart
TABLE = (QUANTIZER_RANGE, ERROR, ERROR_PERIODIC, JUMP, INTER_EVENT, CYCLE, DELAY, CELL, STAMP, RATE, RATE_PERIODIC,
         DIVERGED,
         NETWORK_DELAY,
         REAL_TIME_KEPT,
         WALL_CLOCK_DELAY)


def for_kind(kind: str) -> tuple[Guarantee, ...]:
    """The rows a mode of `kind` (or "plant", "network", "real time") is held to, in the table's order."""
    return tuple(g for g in TABLE if kind in g.kinds)


def by_key(key: str) -> Guarantee | None:
    """The row of `key` (a check's `key`); None for a key the table has not (a check of an older ncs)."""
    return next((g for g in TABLE if g.key == key), None)
