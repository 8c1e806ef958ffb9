"""The tighter inter-event bound of ncs.scheme.cycle as a guarantee of every run that meets its
hypotheses: held by every shipped linear scenario against the strongest adversaries, skipped
with its reason where a hypothesis fails (an FMU plant, triggering at ticks, M below the mode's)."""

from __future__ import annotations

import os

import pytest

from ncs.plants.model import design_for
from ncs.runtime.local import simulate
from ncs.scheme import cycle
from ncs.verdict.monitor import Monitor
from ncs.verdict.report import format_check
from ncs.verdict.summary import Check

from support import LINEAR_SCENARIOS, SINGLE_LOOP_SCENARIOS, load

FULL = os.environ.get("NCS_FULL") == "1"
DURATION = "duration=300" if FULL else "duration=20"
STRONGEST = ('plant.disturbance.kind="adversarial"', 'channel.delay="adversarial"')
CYCLE = "inter-event time >= the cycle from t_s (ncs.scheme.cycle)"


def _cycle_checks(checks: tuple[Check, ...]) -> list[Check]:
    return [c for c in checks if c.rule == CYCLE]


@pytest.mark.parametrize("name", LINEAR_SCENARIOS)
@pytest.mark.parametrize("adversary", [(), STRONGEST], ids=["as shipped", "adversarial"])
def test_every_shipped_linear_scenario_is_held_to_it(name: str, adversary: tuple[str, ...]) -> None:
    """Each event-triggered mode of each shipped linear scenario is checked (no skip) and holds while
    the paper's assumptions do; the adversary brings the shortest inter-event time close to the
    bound (it is tight, not vacuous)."""
    d = design_for(load(name, DURATION, *adversary))
    s = simulate(d).summary
    checks = _cycle_checks(s.checks)
    assert len(checks) == sum(cm.event_triggered for cm in d.channel_modes) > 0
    for c, m, cm in zip(checks, s.modes, d.channel_modes):
        # a scenario whose channel breaks the paper's assumptions (scalar-trace: delays past gamma)
        # holds it for as long as they hold: no violation with every assumption holding
        held = c.held or (not s.assumptions_held and c.assumed == 0)
        assert not c.skipped and held and c.of == m.packets - 1 > 0, format_check(c)
        if adversary and [c.kind for c in d.channel_modes] == ["real"]:  # its timing move aims at a lone real mode
            assert m.min_inter_event is not None and m.min_inter_event < 1.1 * cycle.inter_event_from_trigger(cm).value


@pytest.mark.parametrize("name", [n for n in SINGLE_LOOP_SCENARIOS if n not in LINEAR_SCENARIOS])
def test_an_fmu_plant_is_not_held_to_it(name: str) -> None:
    d = design_for(load(name))
    for lim in Monitor(d).limits:
        assert lim.cycle_off.startswith("an FMU plant is not the linear model")


@pytest.mark.parametrize(("sets", "why"), [
    (("scheme.localize=false",), "scheme.localize = false"),
    (('scheme.disturbance_bound="paper"',), "the design's M = "),
])
def test_outside_its_hypotheses_the_check_is_skipped_with_the_reason(sets: tuple[str, ...], why: str) -> None:
    """Skipped, not failed, and said so in the check's line; a skipped check survives JSON."""
    name = "pendulum.toml" if "paper" in sets[0] else "scalar.toml"
    s = simulate(design_for(load(name, "duration=2", *sets))).summary
    (c,) = _cycle_checks(s.checks)
    assert c.skipped.startswith(why) and c.held and c.of == 0
    assert format_check(c).startswith("  skip ") and why in format_check(c)
    assert Check.from_dict(c.to_dict()) == c


def test_sampled_triggering_breaks_it() -> None:
    """Why localization is a hypothesis: triggering at ticks on the scalar plant at gamma = 0.2 s
    under the strongest adversaries sends packets closer than the bound (0.85 of it over 300 s)."""
    sc = load("scalar.toml", "channel.gamma=0.2", "duration=60", "scheme.localize=false", *STRONGEST)
    d = design_for(sc)
    (cm,) = d.channel_modes
    m = simulate(d).summary.modes[0]
    assert m.min_inter_event is not None and m.min_inter_event < 0.95 * cycle.inter_event_from_trigger(cm).value


@pytest.mark.parametrize("scheme", [('scheme.kind="no-timing"',),
                                    ('scheme.kind="periodic"', "scheme.period=0.11", "scheme.bits=4")])
def test_another_schemes_modes_are_not_held_to_it(scheme: tuple[str, ...]) -> None:
    """The bound is the paper's decoder's: a run of another scheme has no such check."""
    s = simulate(design_for(load("scalar.toml", "duration=2", *scheme))).summary
    assert s.checks and not _cycle_checks(s.checks)
