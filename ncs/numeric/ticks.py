"""Seconds to whole ticks of dt: one function, with the rounding each use needs named where it
is used (a rule changed at one place would move a run's events, and its digest, by a tick).

- "nearest": a length the scenario gives as a whole number of ticks (duration, a fixed delay, a
  period), whose quotient is off by a rounding error (0.3 / 0.1 = 2.9999999999999996);
- "down": the most whole ticks that fit in a bound (gamma: no delay may pass it);
- "up": the fewest whole ticks that cover a span (a recording's chunk).
"down" and "up" take a quotient within TOLERANCE of a whole number as that number.
"""

from __future__ import annotations

import math
from typing import Literal

TOLERANCE = 1e-9  # ticks
Rounding = Literal["nearest", "down", "up"]


def in_ticks(seconds: float, dt: float, rounding: Rounding = "nearest") -> int:
    """`seconds` in ticks of `dt`, rounded as `rounding` says."""
    quotient = seconds / dt
    if rounding == "nearest":
        return round(quotient)
    if rounding == "down":
        return math.floor(quotient + TOLERANCE)
    return math.ceil(quotient - TOLERANCE)


def whole_ticks(seconds: float, dt: float) -> int | None:
    """`seconds` in ticks of `dt` if it is a whole number of them (within TOLERANCE), else None."""
    quotient = seconds / dt
    nearest = round(quotient)
    return nearest if abs(quotient - nearest) <= TOLERANCE else None
