"""What the wall clock saw in a `clock.mode = "realtime"` run of `ncs up`, and the checks it is held to.

Wall-clock figures are not reproducible by design, so they stay out of the run's checks (which
`ncs sim` gives bit for bit) and out of its digest; they go into the summary's "realtime" section,
whose checks have the same shape and count towards the exit code: whether the run kept real time
(p99 tick lateness within `clock.lateness_limit`, dt by default) and whether every packet's
wall-clock delay stayed within gamma. The recording keeps every tick's wall times (/clock/wall),
so `ncs analyze` computes the same section from the file.
"""

from __future__ import annotations

from ncs.roles.frames import ControllerFrame, SensorFrame
from ncs.scenario import Scenario
from ncs.verdict.guarantees import REAL_TIME_KEPT, WALL_CLOCK_DELAY
from ncs.verdict.summary import Check, RealtimeSummary


class RealtimeStats:
    """Lateness of every role's ticks and the wall-clock delay of every packet, as the nodes saw them.

    Lateness of role r at tick k: its publication time minus t0 + k dt. A packet's delay: the wall
    time the controller published the tick that applied it, minus the wall time the sensor
    published the tick that sent it; compared with gamma (eq. gammma)."""

    def __init__(self, scenario: Scenario, t0: float) -> None:
        self._t0, self._dt, self._gamma = t0, scenario.dt, scenario.channel.gamma
        self.limit = scenario.clock.limit(scenario.dt)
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
        p99 = _quantile(late, 0.99)
        longest = max(self.delays, default=0.0)
        over = sum(v > self.limit for v in late)
        kept = Check.of_guarantee(REAL_TIME_KEPT, "real time", "real time", int(p99 > self.limit), 1,
                                  f"p99 {p99 * 1e3:.4g} ms, max {(late[-1] if late else 0.0) * 1e3:.4g} ms; {over} of "
                                  f"{len(late)} role ticks later than {self.limit * 1e3:.4g} ms")
        delay = Check.of_guarantee(WALL_CLOCK_DELAY, "real time", "real time", self._over_gamma(), len(self.delays),
                                   f"longest {longest:.6g} s, gamma {self._gamma:g} s")
        return RealtimeSummary(lateness_p50=_quantile(late, 0.50), lateness_p99=p99,
                               lateness_max=late[-1] if late else 0.0, lateness_limit=self.limit,
                               packets=len(self.delays), delay_max=longest, delay_over_gamma=self._over_gamma(),
                               checks=(kept, delay))

    def _over_gamma(self) -> int:
        return sum(d > self._gamma for d in self.delays)


def _quantile(sorted_values: list[float], q: float) -> float:
    if not sorted_values:
        return 0.0
    return sorted_values[min(len(sorted_values) - 1, int(q * len(sorted_values)))]
