"""A shipped scenario can be named instead of given by path; a file of that name wins; an unknown
name is told apart with the list of shipped ones; a shipped scenario is never edited in place."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from ncs import scenario, shipped
from ncs.cli.main import main

from support import SCENARIOS


def test_every_scenario_of_the_repository_is_shipped_under_its_stem() -> None:
    assert shipped.scenario_names() == sorted(p.stem for p in SCENARIOS.glob("*.toml"))


@pytest.mark.parametrize("name", shipped.scenario_names())
def test_a_shipped_scenario_loads_by_name_as_by_path(name: str) -> None:
    by_name, text = scenario.load(name)
    by_path, path_text = scenario.load(SCENARIOS / f"{name}.toml")
    assert text == path_text and by_name == by_path


def test_a_file_of_that_name_wins(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    scalar = (SCENARIOS / "scalar.toml").read_text()
    (tmp_path / "pendulum").write_text(scalar)
    monkeypatch.chdir(tmp_path)
    assert scenario.load("pendulum")[1] == scalar


def test_an_unknown_name_exits_2_listing_the_shipped_ones(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    for command in (["sim"], ["theory"], ["up"], ["sweep", "--set", "channel.gamma=0.02:0.04:2"]):
        result = CliRunner().invoke(main, [*command, "pendulm"])
        assert result.exit_code == 2, result.output
        lines = result.output.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: pendulm: cannot read the scenario (no such file)"), lines
        assert lines[0].endswith("the shipped scenarios are: " + ", ".join(shipped.scenario_names()))


def test_a_sweep_takes_a_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, ["sweep", "pendulum", "--set", "channel.gamma=0.02:0.04:2", "--set", "duration=0.5",
                                       "--no-record", "--out", str(tmp_path / "out"), "--json"])
    assert result.exit_code == 0, result.output


def test_linearize_never_writes_into_a_shipped_scenario(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    before = (SCENARIOS / "fmu-pendulum.toml").read_text()
    result = CliRunner().invoke(main, ["fmu", "linearize", "fmus/pendulum", "fmu-pendulum", "--write"])
    assert result.exit_code == 2
    assert "--write edits a scenario file, and this names a shipped scenario; copy" in result.output
    assert (SCENARIOS / "fmu-pendulum.toml").read_text() == before
