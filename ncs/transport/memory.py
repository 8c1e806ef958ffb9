"""The in-memory transport: every role in one process, frames passed by reference."""

from __future__ import annotations

from collections.abc import Callable, Mapping

from ncs.roles.dataflow import ORDER, Role

Observer = Callable[[int, dict[str, object]], None]


def run(roles: Mapping[str, Role], ticks: int, observe: Observer) -> None:
    """Step every role through ticks 0 .. ticks-1 in dataflow order; `observe` sees each tick's frames.

    One dict holds each role's latest frame: stepping in ORDER, that is exactly the frame of tick
    k - L for every input with lookahead L (None before the first), so no per-role inputs are built."""
    plan = [(name, roles[name].step) for name in ORDER]
    latest: dict[str, object] = dict.fromkeys(ORDER)
    for tick in range(ticks):
        for name, step in plan:
            latest[name] = step(tick, latest)
        observe(tick, dict(latest))
