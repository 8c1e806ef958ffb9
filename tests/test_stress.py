"""The guarantee search at CI size: no admissible design breaks a guarantee of the paper against the adversaries."""

from __future__ import annotations

import pytest

from ncs import scenario
from ncs.runtime.local import simulate
from ncs.scheme import design
from ncs.studies import stress


@pytest.fixture(scope="module")
def report() -> stress.Report:
    return stress.run(seed=1, budget=stress.CI)


@pytest.mark.timeout(900)
def test_the_search_covers_every_family_and_guarantee(report: stress.Report) -> None:
    assert sum(report.designs.values()) >= 500
    assert set(report.designs) == set(stress.FAMILIES) and min(report.designs.values()) >= 150
    assert len(report.checked) == 8 and min(report.checked.values()) >= 600


@pytest.mark.timeout(900)
def test_no_guarantee_breaks(report: stress.Report) -> None:
    assert {g: report.count(g) for g in report.checked} == dict.fromkeys(report.checked, 0), stress.format_report(report)


def test_a_saved_scenario_reruns_as_it_ran(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from random import Random

    rng = Random(5)
    data = stress.fit(rng, stress.draw(rng, "two-mode", "saved"), stress.CI)
    sc = scenario.from_dict(data)
    path = stress.save(data, tmp_path)
    again, _ = scenario.load(path)
    assert again == sc
    assert simulate(design.build(again)).summary.digest == simulate(design.build(sc)).summary.digest
