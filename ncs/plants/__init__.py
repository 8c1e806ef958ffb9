"""Plants: one interface, several kinds (a native linear model; an FMU)."""

from __future__ import annotations

from typing import Protocol


class Plant(Protocol):
    """The physical process: reset to x0, then advance one tick with u and w held constant."""

    def reset(self) -> tuple[float, ...]: ...

    def advance(self, u: tuple[float, ...], w: tuple[float, ...]) -> tuple[float, ...]: ...

    def close(self) -> None: ...
