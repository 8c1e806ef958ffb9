"""The dataflow graph: one order computes a tick, and every cycle can run ahead."""

from __future__ import annotations

from ncs.roles.dataflow import INPUTS, ORDER


def test_order_gives_each_role_the_frames_of_its_lookaheads() -> None:
    """In ORDER a lookahead-0 producer steps before its consumer and a lookahead-1 producer after,
    which is what lets one process keep a single latest frame per role."""
    position = {name: i for i, name in enumerate(ORDER)}
    assert set(ORDER) == set(INPUTS)
    for consumer, producers in INPUTS.items():
        for producer, lag in producers.items():
            assert lag in (0, 1)
            assert (position[producer] < position[consumer]) == (lag == 0), (producer, consumer)


def test_every_cycle_has_a_positive_lookahead() -> None:
    """A cycle of lookahead-0 edges would deadlock the null-message dataflow."""
    zero = {c: {p for p, lag in ps.items() if lag == 0} for c, ps in INPUTS.items()}

    def reaches(start: str, target: str, seen: frozenset[str] = frozenset()) -> bool:
        return any(p == target or (p not in seen and reaches(p, target, seen | {p})) for p in zero[start])

    assert not any(reaches(role, role) for role in INPUTS)
