"""The scenarios as files: `ncs list` names every shipped one with a line saying what it is, `ncs show`
prints a scenario resolved as TOML, `ncs.save` writes one that `ncs.load` reads back to the same
scenario and digest, and a recording given where a scenario is expected is named as a recording."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import ncs
from ncs import shipped

from support import SCENARIOS
from support import ncs as command


def test_ncs_list_names_every_shipped_scenario_with_one_line() -> None:
    listed = json.loads(command("list", "--json").stdout)
    assert [s["name"] for s in listed] == sorted(p.stem for p in SCENARIOS.glob("*.toml"))
    for s in listed:
        assert s["description"].endswith(".") and len(s["description"]) <= 110, s
    text = command("list").stdout.splitlines()
    assert len(text) == len(listed) and text[0].split()[0] == listed[0]["name"]
    assert listed[0]["description"] in text[0]


def test_ncs_show_prints_the_resolved_scenario_that_loads_back_equal(tmp_path: Path) -> None:
    shown = command("show", "pendulum", "--set", "channel.gamma=0.04").stdout
    assert "gamma = 0.04" in shown and 'kind = "linear"' in shown  # a default, filled in
    (tmp_path / "shown.toml").write_text(shown)
    assert ncs.load(tmp_path / "shown.toml") == ncs.load("pendulum", {"channel.gamma": 0.04})
    wrong = command("show", "pendulum", "--set", "channel.gamma=-1", check=False)
    assert wrong.returncode == 2 and "channel.gamma" in wrong.stderr and "Traceback" not in wrong.stderr


@pytest.mark.timeout(240)
@pytest.mark.parametrize("name", shipped.scenario_names())
def test_save_then_load_gives_the_same_scenario_and_digest(tmp_path: Path, name: str) -> None:
    loaded = ncs.load(name)
    short = ncs.with_overrides(loaded, {"duration": 25 * loaded.dt})  # 25 ticks: the digest covers every one
    path = ncs.save(short, tmp_path / f"{name}.toml")
    back = ncs.load(path)
    assert back == short
    if short.network.loops > 1:  # many loops on one network: their runner, the same rule
        assert ncs.simulate_network(back).summary.digest == ncs.simulate_network(short).summary.digest
    else:
        assert ncs.simulate(back).summary.digest == ncs.simulate(short).summary.digest


def test_save_refuses_an_existing_file_unless_told_to_overwrite(tmp_path: Path) -> None:
    path = tmp_path / "mine.toml"
    path.write_text("# mine\n")
    sc = ncs.load("scalar", {"channel.gamma": 0.02})
    with pytest.raises(ncs.ScenarioError, match="exists already"):
        ncs.save(sc, path)
    assert path.read_text() == "# mine\n"  # nothing written
    ncs.save(sc, path, overwrite=True)
    assert ncs.load(path) == sc


def test_a_recording_given_as_a_scenario_points_to_ncs_analyze(tmp_path: Path) -> None:
    mcap = tmp_path / "run.mcap"
    command("sim", "scalar", "--set", "duration=0.1", "--record", mcap)
    done = command("sim", mcap, check=False)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "recording" in done.stderr and f"ncs analyze {mcap}" in done.stderr, done.stderr
    assert "not a text file" not in done.stderr


def test_one_check_is_counted_as_one_check() -> None:
    from ncs.verdict.report import format_verdict

    checks = ncs.simulate(ncs.load("scalar", {"duration": 0.1})).checks
    assert format_verdict(checks[:1]) == ["guarantees: all hold (1 check)"]
    assert format_verdict(checks[:2]) == ["guarantees: all hold (2 checks)"]
