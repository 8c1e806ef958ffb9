"""The in-memory transport: every role in one process, frames passed by reference."""

from __future__ import annotations

from collections.abc import Callable, Mapping

from ncs.dataflow import INPUTS, ORDER, Role

Observer = Callable[[int, dict[str, object]], None]


def run(roles: Mapping[str, Role], ticks: int, observe: Observer) -> None:
    """Step every role through ticks 0 .. ticks-1 in dataflow order; `observe` sees each tick's frames."""
    plan = [(name, roles[name].step, tuple(INPUTS[name].items())) for name in ORDER]
    previous: dict[str, object] = {}
    for tick in range(ticks):
        current: dict[str, object] = {}
        for name, step, deps in plan:
            current[name] = step(tick, {src: (current if lag == 0 else previous).get(src) for src, lag in deps})
        observe(tick, current)
        previous = current
