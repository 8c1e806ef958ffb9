"""The native plant: x' = A x + B u + w, integrated exactly over each tick (zero-order hold)."""

from __future__ import annotations

from ncs.numeric.linmap import compile_matvec
from ncs.scheme.modes import Discrete


class LinearPlant:
    def __init__(self, model: Discrete, x0: list[float]) -> None:
        # one row [Ad | Bd | Wd] per state, applied to [x; u; w]: a single product per tick
        self._step = compile_matvec([a + b + w for a, b, w in zip(model.Ad, model.Bd, model.Wd)])
        self._x0 = tuple(float(v) for v in x0)
        self._x = self._x0

    def reset(self) -> tuple[float, ...]:
        self._x = self._x0
        return self._x

    def advance(self, u: tuple[float, ...], w: tuple[float, ...]) -> tuple[float, ...]:
        self._x = self._step(self._x + u + w)
        return self._x

    def close(self) -> None:
        pass
