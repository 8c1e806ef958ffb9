"""What the rows of the guarantee table (ncs.verdict.guarantees) read and the monitor fills.

`Subject` is one channel mode as a row sees it (its design and its bounds), `Case` one case of a
row at its event (what the monitor saw then), `Tally` a row's counts for one mode and `ModeStats`
a mode's figures over a run with its tallies keyed by row.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ncs.scheme.design import ChannelMode
from ncs.scheme.mode_kinds import Limits


@dataclass(frozen=True)
class Subject:
    """A channel mode as the guarantee table holds it: `cm` its design, `limits` its bounds
    (ChannelMode.limits, with the cycle from t_s where its kind is held to it)."""

    cm: ChannelMode
    limits: Limits


@dataclass(slots=True)
class Case:
    """One case of a row at its event, as the monitor saw it (a field the event has not: its default)."""

    tick: int
    t: float = 0.0  # tick * dt
    z: complex | float = 0.0  # tick: z(t_k); sent: z(t_s)
    gap: float | None = None  # sent: t_s minus the previous packet's t_s (None: the mode's first packet)
    z_post: complex | float = 0.0  # reception: z(t_c+)
    delay: float = 0.0  # delivery: t_c - t_s
    t_s: float = 0.0  # sent, delivery: the t_s the sensor encoded
    bits: str = ""  # sent, delivery: the packet's bits
    memory: int = 0  # delivery: what the decoder remembered before this packet (ChannelMode.remember)


@dataclass(slots=True)
class Tally:
    """One row's counts for one mode: `cases` seen at its event, `violations` of them (`assumed`:
    those while every channel assumption held), the `worst` value measured, against `limit` (the
    row's bound for the mode), and why the run is not held to it (`off`, "" when it is)."""

    limit: Any
    worst: float
    off: str = ""
    cases: int = 0
    violations: int = 0
    assumed: int = 0


@dataclass
class ModeStats:
    """A channel mode's figures over a run and, in `rows`, each of its rows' tally by the row's key."""

    packets: int = 0
    bits: int = 0
    g_min: int = 0
    g_max: int = 0
    receptions: int = 0
    delivered: int = 0
    delay_ticks: dict[int, int] = field(default_factory=dict)  # histogram of t_c - sent tick
    last_t_s: float | None = None
    lost: int = 0  # packets the channel lost
    delays_over_gamma: int = 0  # packets delayed past the longest draw within gamma (Scenario.max_delay_ticks)
    retransmissions: int = 0  # packets sent at the tick the previous one was given up at
    rows: dict[str, Tally] = field(default_factory=dict)

    @property
    def intervals(self) -> int:
        """Inter-event times: N packets span N - 1 of them."""
        return max(self.packets - 1, 0)

    def worst(self, key: str, default: float) -> float:
        """The worst value row `key` measured; `default` for a mode not held to it."""
        tally = self.rows.get(key)
        return default if tally is None else tally.worst

    def violations(self, key: str) -> int:
        """The cases that broke row `key` (0 for a mode not held to it)."""
        tally = self.rows.get(key)
        return 0 if tally is None else tally.violations
