"""`clock.mode = "realtime"`: ticks paced to the wall clock, and what the wall clock saw.

Wall-clock figures are not reproducible by design, so they stay out of the run's checks (which
`ncs sim` and `ncs analyze` give bit for bit) and out of its digest; they go into the summary's
"realtime" section, whose checks have the same shape and count towards the exit code.
"""

from __future__ import annotations

import time

from ncs.record.summary import Check, RealtimeSummary
from ncs.roles.frames import ControllerFrame, SensorFrame
from ncs.roles.guarantees import WALL_CLOCK_DELAY
from ncs.scenario import Scenario


def sleep_until(deadline: float) -> None:
    """Wait for the wall clock (time.time, the clock every host of a run can share)."""
    delay = deadline - time.time()
    if delay > 0:
        time.sleep(delay)


class RealtimeStats:
    """Lateness of every role's ticks and the wall-clock delay of every packet, as the nodes saw them.

    Lateness of role r at tick k: its publication time minus t0 + k dt. A packet's delay: the wall
    time the controller published the tick that applied it, minus the wall time the sensor
    published the tick that sent it; compared with gamma (eq. gammma)."""

    def __init__(self, scenario: Scenario, t0: float) -> None:
        self._t0, self._dt, self._gamma = t0, scenario.dt, scenario.channel.gamma
        self.lateness: list[float] = []
        self.delays: list[float] = []
        self._sent: dict[int, float] = {}

    def observe(self, tick: int, frames: dict[str, object], walls: dict[str, float]) -> None:
        sensor, ctrl = frames["sensor"], frames["controller"]
        assert isinstance(sensor, SensorFrame) and isinstance(ctrl, ControllerFrame)
        due = self._t0 + tick * self._dt
        self.lateness.extend(w - due for w in walls.values())
        for p in sensor.packets:  # one packet in flight per mode (eq. eq:ets): a slot pairs them
            self._sent[p.slot] = walls["sensor"]
        for slot in ctrl.received:
            self.delays.append(walls["controller"] - self._sent.pop(slot))

    def summary(self) -> RealtimeSummary:
        late = sorted(self.lateness)
        longest = max(self.delays, default=0.0)
        check = Check.of_guarantee(WALL_CLOCK_DELAY, "real time", "real time", self._over_gamma(), len(self.delays),
                                   f"longest {longest:.6g} s, gamma {self._gamma:g} s")
        return RealtimeSummary(lateness_p50=_quantile(late, 0.50), lateness_p99=_quantile(late, 0.99),
                               lateness_max=late[-1] if late else 0.0, packets=len(self.delays), delay_max=longest,
                               delay_over_gamma=self._over_gamma(), checks=(check,))

    def _over_gamma(self) -> int:
        return sum(d > self._gamma for d in self.delays)


def _quantile(sorted_values: list[float], q: float) -> float:
    if not sorted_values:
        return 0.0
    return sorted_values[min(len(sorted_values) - 1, int(q * len(sorted_values)))]
