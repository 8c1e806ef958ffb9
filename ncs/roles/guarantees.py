"""The one table of the guarantees a run is held to: each rule is written here and nowhere else.

A row says what must hold (`rule`, in the paper's symbols, with the paper's `label`), what its
cases are counted in (`unit`), which bound of `Limits` it is held to, and which channel-mode kinds
it applies to ("real", "complex", "periodic", "no-timing", "no-timing-stamp": a user's kind of mode names
one of them as its `held_as`; "plant", "network" and "real time" for the checks that are about no mode). The monitor
counts each row's violations under its `key` (a `ModeStats` counter) and calls `on_violation` with
the row; the checks (ncs.record.report.checks), the recorder's
warnings, the summary, the sweep's totals and the text output all take the row from here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from ncs.paper import cite
from ncs.scheme.mode_kinds import HELD_KINDS

MODE_KINDS = HELD_KINDS  # a kind of mode is refused unless its held_as (or kind) is one of these
# the event-triggered modes: Sections III-V's, and the no-timing schemes' (ncs.scheme.cells, ncs.scheme.stamp)
EVENT = frozenset({"real", "complex", "no-timing", "no-timing-stamp"})
ALL_MODES = frozenset(MODE_KINDS)


@dataclass(frozen=True, kw_only=True)
class Guarantee:
    key: str  # the ModeStats counter of its violations (a check made once per run: its own key)
    rule: str  # what must hold, in the paper's symbols
    label: str  # the paper's label for it; "" for a rule of ncs's own
    unit: str  # what its cases are: ticks, receptions, packets, ...
    limit: str  # the Limits field it is held to ("" when the bound is not one number per mode)
    kinds: frozenset[str]
    labels: Mapping[str, str] = field(default_factory=dict)  # a kind whose label differs (Section V's own)

    def label_for(self, kind: str) -> str:
        return self.labels.get(kind, self.label)

    def citation(self, kind: str) -> str:
        """The label as the compiled paper numbers it: 'Lemma 2', 'eq. (14)', 'eq. (3)'."""
        return cite(self.label_for(kind))


QUANTIZER_RANGE = Guarantee(key="overflows", rule="z(t_s) inside the quantizer range", label="", unit="samples",
                            limit="", kinds=frozenset({"periodic"}))
ERROR = Guarantee(key="z_over", rule="|z| <= J e^(A gamma) + (M/A)(e^(A gamma) - 1)", label="lem:uperboundz",
                  unit="ticks", limit="z", kinds=EVENT)
ERROR_PERIODIC = Guarantee(key="z_over", rule="|z| <= e^(A gamma) L + (M/A)(e^(A gamma) - 1)", label="",
                           unit="ticks", limit="z", kinds=frozenset({"periodic"}))
JUMP = Guarantee(key="post_over", rule="|z(t_c+)| <= rho0 J", label="eq:jump-upp-suffpart", unit="receptions",
                 limit="post", kinds=EVENT, labels={"complex": "eq:jump-upp-HD"})
INTER_EVENT = Guarantee(key="short_intervals", rule="inter-event time >= tau", label="le:mine", unit="intervals",
                        limit="inter_event", kinds=EVENT)
# the tighter bound of ncs.scheme.cycle (the paper's decoder), where the run meets its hypotheses (skipped where not)
CYCLE = Guarantee(key="short_cycles", rule="inter-event time >= the cycle from t_s (ncs.scheme.cycle)", label="",
                  unit="intervals", limit="cycle", kinds=frozenset({"real", "complex"}))
DELAY = Guarantee(key="late", rule="t_c - t_s <= gamma", label="gammma", unit="packets", limit="delay",
                  kinds=ALL_MODES)
# how close the no-timing decoders' q(t_s) is to t_s: one counter, a rule per scheme
STAMP_KEY = "stamp_over"
CELL = Guarantee(key=STAMP_KEY, rule="-ln(1 - eta)/A >= q(t_s) - t_s >= -ln(1 + eta)/A (the cell's window)",
                 label="nt-tol", unit="packets", limit="stamp", kinds=frozenset({"no-timing"}))
STAMP = Guarantee(key=STAMP_KEY, rule="|t_s - q(t_s)| <= H/2^g (the stamp's resolution)", label="nt-stamp",
                  unit="packets", limit="stamp", kinds=frozenset({"no-timing-stamp"}))
RATE = Guarantee(key="rate", rule="R_s <= g (1/tau + 1/T)", label="uppertrig1234", unit="run", limit="",
                 kinds=EVENT)
# the baseline's: N samples at 0, T_p, 2 T_p, ... within a run of length T, N <= T/T_p + 1, so R_s <= R (1/T_p + 1/T)
RATE_PERIODIC = Guarantee(key="rate", rule="R_s <= R (1/T_p + 1/T)", label="", unit="run", limit="",
                          kinds=frozenset({"periodic"}))
# a channel mode past its point of no return (ncs.scheme.no_return), or a state beyond the bound its design
# implies (ncs.scheme.state_bound) or plant.state_bound, or not finite
DIVERGED = Guarantee(key="diverged_ticks",
                     rule="not diverged: no |z| past its point of no return, every state finite and within the state bound",
                     label="", unit="ticks", limit="", kinds=frozenset({"plant"}))
# a shared network's delay: each packet's exact delay (from the tick it left to its arrival) within the
# worst case the network's analysis derives for its flow (ncs.network, docs/network.md)
NETWORK_DELAY = Guarantee(key="over_bound", rule="delta <= the delay bound the network's analysis derives", label="",
                          unit="packets", limit="", kinds=frozenset({"network"}))
# a realtime run kept real time: at most 1 % of its ticks later than the limit (ncs.record.wallclock)
REAL_TIME_KEPT = Guarantee(key="tick_late", rule="p99 tick lateness <= clock.lateness_limit (real time kept)", label="",
                           unit="run", limit="", kinds=frozenset({"real time"}))
WALL_CLOCK_DELAY = Guarantee(key="wall_late", rule="wall-clock t_c - t_s <= gamma", label="gammma", unit="packets",
                             limit="", kinds=frozenset({"real time"}))

# in the order a run's checks list them: per mode, then the plant; a real-time run's apart
TABLE = (QUANTIZER_RANGE, ERROR, ERROR_PERIODIC, JUMP, INTER_EVENT, CYCLE, DELAY, CELL, STAMP, RATE, RATE_PERIODIC,
         DIVERGED,
         NETWORK_DELAY,
         REAL_TIME_KEPT,
         WALL_CLOCK_DELAY)


def for_kind(kind: str) -> tuple[Guarantee, ...]:
    """The rows a mode of `kind` (or "plant", "network", "real time") is held to, in the table's order."""
    return tuple(g for g in TABLE if kind in g.kinds)


def counted(kind: str) -> dict[str, Guarantee]:
    """A mode kind's rows by the monitor's counter."""
    return {g.key: g for g in for_kind(kind)}
