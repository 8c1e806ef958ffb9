"""`clock.mode = "realtime"` in a role: ticks paced to the wall clock (what the wall clock saw is
counted in ncs.verdict.wallclock)."""

from __future__ import annotations

import time


def sleep_until(deadline: float) -> None:
    """Wait for the wall clock (time.time, the clock every host of a run can share)."""
    delay = deadline - time.time()
    if delay > 0:
        time.sleep(delay)
