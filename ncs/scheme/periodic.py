"""The time-triggered baseline: sample every T, quantize z with R bits, the classic design.

Both ends track the range L_j that holds z at sample j: after a reception the error left is at
most e^{A Delta} L_j / 2^R plus what the disturbance adds, so at the next sample
L_{j+1} = e^{A T} L_j / 2^R + M (e^{A T} - 1)/A. The ranges stay bounded iff e^{A T} < 2^R,
i.e. R/T > A/ln 2: the data-rate theorem. The controller knows t_s = jT exactly (T exceeds the
largest delay), so the timing carries no information here; that is the point of comparison.

The shortest period is (D + 1) dt (EQ_FLOOR; D the channel's longest draw within gamma,
Scenario.max_delay_ticks). A sample sent at tick k reaches the controller at tick k + d, d in
{1 ... D} (the channel's lookahead of one tick), and the controller's frame of that tick reaches the
sensor one tick later, at k + d + 1 <= k + D + 1. A period of P ticks needs two things:
* the controller finds the sample's index j = floor((k + d)/P) = k/P, which holds for every draw
  iff d < P for d = D: P >= D + 1;
* the sensor's z at the next sample, tick k + P, includes the jump (the range recursion above
  assumes it): the sensor learns it at k + d + 1 <= k + D + 1 <= k + P and takes a tick's
  acknowledgements before it samples at that tick (ncs.roles.sensor.SensorRole.step), so
  P >= D + 1 is enough; the jump itself is made at (k + d) dt < (k + P) dt, before the sample.
P = D fails the first (a draw d = D lands on the next sample's tick), so D + 1 is the floor.
The acknowledgement's time-out (ncs.scheme.acks) is D + 1 ticks as well: a sample delivered within
gamma is acknowledged by the next one, never given up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ncs.numeric import exact
from ncs.scheme import theory

EQ_FLOOR = "periodic T_min"  # T >= (D + 1) dt, the module's docstring


def stationary_range(A: float, M: float, T: float, R: int) -> float:
    """L* = M (e^{AT} - 1)/A / (1 - e^{AT}/2^R), inf when the quantizer cannot keep up."""
    contraction = exact.exp(A * T) / 2**R
    return math.inf if contraction >= 1 else M * theory.growth(A, T) / (1 - contraction)


def error_bound(A: float, M: float, gamma: float, L_max: float) -> float:
    """sup |z|: the largest range grown over the longest delay, before the jump."""
    return exact.exp(A * gamma) * L_max + M * theory.growth(A, gamma)


@dataclass
class Quantizer:
    A: float
    M: float
    T: float
    R: int
    L0: float
    _ranges: list[float] = field(default_factory=list)

    def range(self, j: int) -> float:
        if not self._ranges:
            self._ranges.append(self.L0)
        contraction = exact.exp(self.A * self.T) / 2**self.R
        spread = self.M * theory.growth(self.A, self.T)
        while len(self._ranges) <= j:
            self._ranges.append(contraction * self._ranges[-1] + spread)
        return self._ranges[j]

    def encode(self, z: float, j: int) -> str:
        """The cell of z among 2^R equal cells of [-L_j, L_j] (clipped: an overflow is counted elsewhere)."""
        L, cells = self.range(j), 1 << self.R
        cell = min(max(int((z + L) / (2 * L) * cells), 0), cells - 1)
        return format(cell, f"0{self.R}b")

    def decode(self, bits: str, j: int) -> float:
        L, cells = self.range(j), 1 << self.R
        return -L + (int(bits, 2) + 0.5) * 2 * L / cells


def worst_error(q: Quantizer, gamma: float) -> float:
    """sup |z| of a baseline run: `error_bound` at the largest range it tracks (the ranges move
    monotonically from L0 to L*, so that is max(L*, L0))."""
    return error_bound(q.A, q.M, gamma, max(stationary_range(q.A, q.M, q.T, q.R), q.L0))
