"""The estimator both ends run: x^' = A x^ + B u between receptions, a jump at each (eq. eq:jumpst).

The sensor's copy (Assumption xhatassump!) is this same class fed the same packets and
acknowledged reception ticks, so the two copies agree to the bit.
"""

from __future__ import annotations

from collections.abc import Iterable

from ncs.numeric.linmap import compile_dot, compile_matvec
from ncs.scheme.design import ChannelMode, Design


class Estimator:
    def __init__(self, design: Design) -> None:
        self._modes = design.channel_modes
        self._dt = design.dt
        Ad, Bd, K = design.model.Ad, design.model.Bd, design.K
        self._minus_K = compile_matvec([[-k for k in row] for row in K])
        # x^_{k+1} = Ad x^_k + Bd u_k with u_k = -K x^_k held over the tick: one matrix F = Ad - Bd K
        n, m = len(Ad), len(K)
        self._F = compile_matvec([[Ad[i][j] - sum(Bd[i][r] * K[r][j] for r in range(m)) for j in range(n)]
                                  for i in range(n)])
        self._rows = [compile_dot(cm.row) for cm in self._modes]
        self.xhat: tuple[float, ...] = tuple(float(v) for v in design.scenario.plant.xhat_initial)
        # per channel mode, what its decoder remembers of the packets it decoded (ChannelMode.remember)
        self.memory: list[int] = [0] * len(self._modes)

    def receive(self, tick: int, deliveries: Iterable[tuple[int, str]]) -> None:
        """Jump strategy eq. eq:jumpst at t_c = tick dt: x^(t_c+) = x^(t_c) + zbar along the mode,
        zbar from the packet bits, t_c and what the decoder remembers (the mode kind's estimate)."""
        deliveries = list(deliveries)
        self.xhat = self.jumped(tick, deliveries)
        self.remember(tick, deliveries)

    def remember(self, tick: int, deliveries: Iterable[tuple[int, str]]) -> None:
        """Each mode's decoder memory after `deliveries` received at `tick`, decoded in order."""
        for slot, bits in deliveries:
            self.memory[slot] = self._modes[slot].remember(self.memory[slot], bits, tick)

    def jumped(self, tick: int, deliveries: Iterable[tuple[int, str]]) -> tuple[float, ...]:
        """x^ after the jumps of `deliveries` at t_c = tick dt, without making them."""
        xhat, memory = self.xhat, list(self.memory)
        for slot, bits in deliveries:
            cm = self._modes[slot]
            xhat = tuple([x + d for x, d in zip(xhat, cm.shift(cm.zbar_after(memory[slot], bits, tick, self._dt)))])
            memory[slot] = cm.remember(memory[slot], bits, tick)
        return xhat

    def control(self) -> tuple[float, ...]:
        """u = -K x^ (Proposition practicalstb, with the estimate: the controller never sees x)."""
        return self._minus_K(self.xhat)

    def advance(self) -> None:
        """One tick of x^' = A x^ + B u with u = -K x^(t_k+) held: exact zero-order hold."""
        self.xhat = self._F(self.xhat)

    def errors(self, x: tuple[float, ...]) -> list[complex]:
        """z of every channel mode, in slot order."""
        xhat = self.xhat
        return [row(x) - row(xhat) for row in self._rows]

    def error(self, cm: ChannelMode, x: tuple[float, ...]) -> complex:
        """z_i = s_i - s^_i = row_i(P^-1) (x - x^): a float for a real mode, complex otherwise."""
        row = self._rows[cm.slot]
        return row(x) - row(self.xhat)
