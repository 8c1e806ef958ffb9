"""Paths in a scenario file are relative to the file, not to the folder ncs runs in."""

from __future__ import annotations

import shutil
from pathlib import Path

from ncs import scenario

from support import SCENARIOS, ncs, ncs_json


def test_a_user_fmu_and_the_recording_are_found_beside_the_scenario(tmp_path: Path) -> None:
    project = tmp_path / "project"
    project.mkdir()
    text = (SCENARIOS / "fmu-maglev.toml").read_text().replace('path = "fmus/maglev"', 'path = "plants/maglev.fmu"')
    (project / "maglev.toml").write_text(text + '\n[record]\nmcap = "runs/{name}.mcap"\n')
    sc, _ = scenario.load(project / "maglev.toml")
    assert sc.plant.fmu is not None and sc.plant.fmu.path == str(project / "plants" / "maglev.fmu")
    assert sc.record.mcap == str(project / "runs" / "{name}.mcap")


def test_paths_given_on_the_command_line_stay_the_users(tmp_path: Path) -> None:
    sc, _ = scenario.load(SCENARIOS / "pendulum.toml", ['record.mcap="here.mcap"'])
    assert sc.record.mcap == "here.mcap"
    shipped, _ = scenario.load(SCENARIOS / "fmu-pendulum.toml")
    assert shipped.plant.fmu is not None and shipped.plant.fmu.path == "fmus/pendulum"  # a shipped model's name


def test_a_run_from_another_folder_records_beside_its_scenario(tmp_path: Path) -> None:
    project = tmp_path / "project"
    project.mkdir()
    shutil.copy(SCENARIOS / "scalar.toml", project / "scalar.toml")
    with (project / "scalar.toml").open("a") as f:
        f.write('\n[record]\nmcap = "runs/scalar.mcap"\n')
    summary = ncs_json("sim", project / "scalar.toml", "--set", "duration=1")
    assert (project / "runs" / "scalar.mcap").is_file()
    assert ncs("analyze", project / "runs" / "scalar.mcap", "--json").returncode == 0
    assert summary["packets"] >= 0
