"""The run's clock: when each tick may start, for both drivers of a run (the in-memory loop of
`ncs sim`, ncs.transport.memory, and a role's loop of `ncs up`, ncs.runtime.node.RoleLoop).

Three clocks, one time source (time.monotonic) and one step each overrides, as SimPy's
RealtimeEnvironment overrides only `step()`:

- `Clock`, virtual time: a tick starts as soon as the one before is done (`clock.mode = "virtual"`);
- `Paced`, virtual time held to `pace` times real time, so a person can follow it (`--pace`,
  `--live`): tick k starts no earlier than k dt / pace after the start;
- `Realtime`, `clock.mode = "realtime"`: tick k starts no earlier than t0 + k dt, t0 a wall time
  every process of a run shares (time.time), turned into the monotonic clock once, at `start`.

A clock only waits; it never skips a tick. A run that falls behind real time is not held back here:
it is reported from what the wall clock saw of every tick (ncs.verdict.wallclock), in the summary's
"realtime" section and its warnings, the same for `ncs sim` and `ncs up`.
"""

from __future__ import annotations

import time


class Clock:
    """Virtual time: `step` never waits."""

    t0: float | None = None  # the wall time tick 0 is due at (realtime only)

    def start(self) -> None:
        """The run starts now: tick 0."""

    def step(self, tick: int) -> None:
        """Before tick `tick`: wait until it is due."""


class Paced(Clock):
    """Tick k is due k dt / pace after `start` (pace 1: real time, from whenever the run starts)."""

    def __init__(self, dt: float, pace: float) -> None:
        """`dt`: the tick in s of virtual time; `pace`: virtual seconds per second of real time (> 0)."""
        if not pace > 0:
            raise ValueError(f"pace {pace}: a positive factor (1: real time, 2: twice as fast)")
        self._period = dt / pace
        self._origin = time.monotonic()

    def start(self) -> None:
        self._origin = time.monotonic()

    def step(self, tick: int) -> None:
        delay = self._origin + tick * self._period - time.monotonic()
        if delay > 0:
            time.sleep(delay)


class Realtime(Paced):
    """`clock.mode = "realtime"`: tick k is due at t0 + k dt of the wall clock (t0 None: when the run starts)."""

    def __init__(self, dt: float, t0: float | None = None) -> None:
        super().__init__(dt, 1.0)
        self.t0 = t0

    def start(self) -> None:
        if self.t0 is None:
            self.t0 = time.time()
        # the wall clock read once: from here on only the monotonic one, which no NTP step moves
        self._origin = time.monotonic() + (self.t0 - time.time())


def for_run(dt: float, realtime: bool, pace: float | None, t0: float | None = None) -> Clock:
    """The clock of a run: realtime (tick 0 at wall time `t0`, or at its start), else paced when
    `pace` is given, else virtual."""
    if realtime:
        return Realtime(dt, t0)
    return Clock() if pace is None else Paced(dt, pace)
