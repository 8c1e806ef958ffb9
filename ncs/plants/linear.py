"""The native plant: x' = A x + B u + w, integrated exactly over each tick (zero-order hold)."""

from __future__ import annotations

from ncs.modes import Discrete
from ncs.roles.estimator import matvec


class LinearPlant:
    def __init__(self, model: Discrete, x0: list[float]) -> None:
        self._model = model
        self._x0 = tuple(float(v) for v in x0)
        self._x = self._x0

    def reset(self) -> tuple[float, ...]:
        self._x = self._x0
        return self._x

    def advance(self, u: tuple[float, ...], w: tuple[float, ...]) -> tuple[float, ...]:
        m = self._model
        self._x = tuple(a + b + c for a, b, c in zip(matvec(m.Ad, self._x), matvec(m.Bd, u), matvec(m.Wd, w)))
        return self._x

    def close(self) -> None:
        pass
