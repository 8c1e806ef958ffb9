"""The estimator both ends run: x^' = A x^ + B u between receptions, a jump at each (eq. eq:jumpst).

The sensor's copy (Assumption xhatassump!) is this same class fed the same packets and
acknowledged reception ticks, so the two copies agree to the bit.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from ncs import coding
from ncs.design import ChannelMode, Design


def matvec(M: tuple[tuple[float, ...], ...], v: list[float] | tuple[float, ...]) -> list[float]:
    return [sum([a * b for a, b in zip(row, v)]) for row in M]


def dot(a: tuple[float, ...], b: list[float] | tuple[float, ...]) -> float:
    return sum([p * q for p, q in zip(a, b)])


def zbar(cm: ChannelMode, bits: str, t_c: float) -> float:
    """Eq. ctrlapp1: zbar(t_c) = sign(z(t_s)) J e^{A (t_c - q(t_s))}; +-J for a sign-only packet."""
    sign, q = coding.decode_real(bits, t_c, cm.b, cm.gamma)
    return sign * cm.J if q is None else sign * cm.J * math.exp(cm.A * (t_c - q))


class Estimator:
    def __init__(self, design: Design) -> None:
        self._modes = design.channel_modes
        self._dt = design.dt
        self._Ad, self._Bd = design.model.Ad, design.model.Bd
        self._minus_K = tuple(tuple(-k for k in row) for row in design.K)
        self.xhat: list[float] = [float(v) for v in design.scenario.plant.xhat_initial]

    def receive(self, tick: int, deliveries: Iterable[tuple[int, str]]) -> None:
        """Jump strategy eq. eq:jumpst at t_c = tick dt: x^(t_c+) = x^(t_c) + zbar along the mode."""
        t_c = tick * self._dt
        for slot, bits in deliveries:
            cm = self._modes[slot]
            jump = zbar(cm, bits, t_c)
            self.xhat = [x + v * jump for x, v in zip(self.xhat, cm.vector)]

    def control(self) -> list[float]:
        """u = -K x^ (Proposition practicalstb, with the estimate: the controller never sees x)."""
        return matvec(self._minus_K, self.xhat)

    def advance(self, u: list[float] | tuple[float, ...]) -> None:
        """One tick of x^' = A x^ + B u with u held: exact zero-order hold."""
        Ad, Bd = self._Ad, self._Bd
        self.xhat = [a + b for a, b in zip(matvec(Ad, self.xhat), matvec(Bd, u))]

    def error(self, cm: ChannelMode, x: tuple[float, ...]) -> float:
        """z_i = s_i - s^_i = row_i(P^-1) (x - x^)."""
        return dot(cm.row, [a - b for a, b in zip(x, self.xhat)])
