"""Paths in a scenario file are relative to the file, not to the folder ncs runs in; a scenario
file's recording stays inside its folder (or the working folder), and no run overwrites a file
unless told to (`--force`, `record.overwrite = true`)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from ncs import scenario

from support import SCENARIOS, leftovers, ncs, ncs_json, new_run_id

IMPORTANT = "a file the run must not touch\n"
MCAP = b"\x89MCAP0\r\n"  # how a recording begins
SHORT = ("--set", "duration=0.5")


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


def _victim(tmp_path: Path) -> Path:
    victim = tmp_path / "victim" / "important.txt"
    victim.parent.mkdir()
    victim.write_text(IMPORTANT)
    return victim


def _refused(done: object, *says: str) -> str:
    """The one error line of a run refused as a usage error (exit 2), with no traceback."""
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr  # type: ignore[attr-defined]
    (line,) = [x for x in done.stderr.splitlines() if x.startswith("error:")]  # type: ignore[attr-defined]
    assert all(s in line for s in says), line
    return line


@pytest.mark.parametrize("mcap", ["../victim/important.txt", "{victim}", "out/important.txt", "{name}.mcap"],
                         ids=["dot-dot", "absolute", "symlink", "name"])
def test_a_scenario_file_records_only_inside_its_folder_or_the_working_folder(tmp_path: Path, mcap: str) -> None:
    victim = _victim(tmp_path)
    project = tmp_path / "project"
    project.mkdir()
    (project / "out").symlink_to(victim.parent)  # a folder inside the project that leads out of it
    name = '\nname = "../victim/important.txt"' if "{name}" in mcap else ""
    text = (SCENARIOS / "scalar.toml").read_text().replace('name = "scalar"', name.strip() or 'name = "scalar"')
    (project / "s.toml").write_text(text + f'\n[record]\nmcap = "{mcap.format(victim=victim, name="{name}")}"\n')
    for command in ("sim", "up"):
        done = ncs(command, project / "s.toml", *SHORT, check=False)
        line = _refused(done, "record")
        assert "--record PATH" in line or "must name no folder" in line, line
        assert victim.read_text() == IMPORTANT
    assert [p.name for p in victim.parent.iterdir()] == ["important.txt"]


@pytest.mark.parametrize("command", ["sim", "up"])
def test_no_run_overwrites_a_file_unless_forced(tmp_path: Path, command: str) -> None:
    """A file at the recording path, an ncs recording or any other, is refused in one line naming it
    and --force; with --force (or record.overwrite = true) the run replaces it."""
    own = ("--run-id", new_run_id("clobber")) if command == "up" else ()
    victim = _victim(tmp_path)
    _refused(ncs(command, SCENARIOS / "scalar.toml", *SHORT, "--record", victim, *own, check=False),
             str(victim), "is not an ncs recording", "--force")
    assert victim.read_text() == IMPORTANT
    run = tmp_path / "run.mcap"
    ncs(command, SCENARIOS / "scalar.toml", *SHORT, "--record", run)
    first = run.read_bytes()
    _refused(ncs(command, SCENARIOS / "scalar.toml", *SHORT, "--record", run, check=False),
             str(run), "is an ncs recording", "--force")
    assert run.read_bytes() == first
    ncs(command, SCENARIOS / "scalar.toml", *SHORT, "--record", victim, "--force")
    ncs(command, SCENARIOS / "scalar.toml", *SHORT, "--set", "record.overwrite=true", "--record", run)
    assert victim.read_bytes().startswith(MCAP) and run.read_bytes().startswith(MCAP)
    if own:
        assert not leftovers(own[1]), leftovers(own[1])


def test_a_sweep_refuses_to_overwrite_its_recordings_unless_forced(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    grid = ("--set", "channel.gamma=0.04:0.05:2", *SHORT, "--out", out)
    ncs("sweep", SCENARIOS / "scalar.toml", *grid)
    runs = sorted((out / "runs").iterdir())
    before = [p.read_bytes() for p in runs]
    assert len(runs) == 2 and all(p.read_bytes().startswith(MCAP) for p in runs)
    _refused(ncs("sweep", SCENARIOS / "scalar.toml", *grid, check=False), str(runs[0]), "--force")
    assert [p.read_bytes() for p in runs] == before
    ncs("sweep", SCENARIOS / "scalar.toml", *grid, "--force")
