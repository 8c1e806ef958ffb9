"""The validated scenario is what every run gets: once `ncs.load` has read a file (its paths
resolved, relative to the file), nothing reads it again. A sweep's points, `with_overrides`
and `ncs up` start from the value, so the working folder and later edits of the file change
nothing; the design of an `ncs sim` is built once."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

import ncs
from ncs import scenario
from ncs.cli.main import main
from ncs.plants import model
from ncs.studies import sweep

from support import SCENARIOS, ncs_json

SETS = {"duration": 1.0}
GAMMAS = [0.05, 0.08]


def _beside(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """scalar.toml in tmp_path/sc with a delay trace of its own beside it, named relative to the
    file; the working folder is tmp_path, where no such trace lies."""
    folder = tmp_path / "sc"
    folder.mkdir()
    (folder / "mytrace.txt").write_text("0.01\n0.03\n0.02\n0.045\n")
    text = (SCENARIOS / "scalar.toml").read_text().replace('delay = "uniform"', 'delay = "trace"\ntrace = "mytrace.txt"')
    (folder / "my.toml").write_text(text)
    monkeypatch.chdir(tmp_path)
    return Path("sc") / "my.toml"


def _digests(sweep: ncs.Sweep) -> list[str]:
    assert all(not r["error"] for r in sweep.rows), [r["error"] for r in sweep.rows]
    return [r["digest"] for r in sweep.rows]


def _simulated(sc: ncs.Scenario) -> list[str]:
    return [ncs.simulate(ncs.with_overrides(sc, {"channel.gamma": g})).summary.digest for g in GAMMAS]


def test_a_sweep_reads_the_trace_beside_its_scenario(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    sc = ncs.load(_beside(tmp_path, monkeypatch), SETS)
    assert sc.channel.trace == str(tmp_path / "sc" / "mytrace.txt")  # resolved once, at load
    assert _digests(ncs.sweep(sc, {"channel.gamma": GAMMAS})) == _simulated(sc)
    # as `ncs up` in a child process, in a folder of its own: the point's JSON names the trace absolutely
    assert _digests(ncs.sweep(sc, {"channel.gamma": GAMMAS[1:]}, runner="up")) == _simulated(sc)[1:]


def test_each_grid_point_is_validated_once(monkeypatch: pytest.MonkeyPatch) -> None:
    sc = ncs.load(SCENARIOS / "scalar.toml", SETS)
    validated: list[str] = []
    from_dict = scenario.from_dict

    def counted(data: dict[str, Any], source: str = "scenario") -> ncs.Scenario:
        validated.append(source)
        return from_dict(data, source)

    monkeypatch.setattr(scenario, "from_dict", counted)
    tasks = sweep.tasks_for(sc, "", [sweep.Axis("channel.gamma", tuple(GAMMAS))], 3, None)
    assert len(tasks) == 6 and len(validated) == 2
    assert [sweep.scenario_of(t).seed for t in tasks] == [1, 2, 3] * 2  # read back from JSON, validated there


def test_with_overrides_after_a_change_of_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    sc = ncs.load(_beside(tmp_path, monkeypatch), SETS)
    monkeypatch.chdir(tmp_path / "sc")  # as a notebook's os.chdir: the path it was loaded by names nothing here
    moved = ncs.with_overrides(sc, {"channel.gamma": 0.08})
    assert moved == ncs.load(tmp_path / "sc" / "my.toml", {**SETS, "channel.gamma": 0.08})
    assert moved.origin is not None and moved.origin.overrides == ("duration=1.0", "channel.gamma=0.08")
    assert ncs.simulate(moved).summary.digest == _simulated(sc)[1]


def test_a_file_edited_after_load_changes_no_sweep(tmp_path: Path) -> None:
    file = tmp_path / "scalar.toml"
    file.write_text((SCENARIOS / "scalar.toml").read_text())
    sc = ncs.load(file, SETS)
    before = _digests(ncs.sweep(sc, {"channel.gamma": GAMMAS}))
    file.write_text(file.read_text().replace("bound = 0.4", "bound = 0.1").replace("seed = 1", "seed = 7"))
    assert _digests(ncs.sweep(sc, {"channel.gamma": GAMMAS})) == before
    assert ncs.load(file, SETS).seed == 7  # the edit is there, for whoever loads the file again


def test_an_override_of_the_value_names_the_key_and_the_rule(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    sc = ncs.load(_beside(tmp_path, monkeypatch), SETS)
    with pytest.raises(ncs.ScenarioError, match=r"^sc/my.toml: scheme.rho0 = 1.2: must satisfy 0 < rho0 < 1"):
        ncs.with_overrides(sc, {"scheme.rho0": 1.2})
    with pytest.raises(ncs.ScenarioError, match=r"channel.gamma = 0.001: must satisfy gamma >= dt"):
        ncs.sweep(sc, {"channel.gamma": [0.05, 0.001]})  # every point validated before any run


@pytest.mark.parametrize("name", ["pendulum", "complex-rate", "fmu-pendulum"])
def test_a_scenario_read_back_from_its_json_file_is_the_same(tmp_path: Path, name: str) -> None:
    sc = ncs.load(name, {"channel.gamma": 0.06})
    file = tmp_path / "point.json"
    file.write_text(sc.model_dump_json())  # what a sweep hands `ncs up` for a point
    assert ncs.load(file) == sc == ncs.with_overrides(ncs.load(name), {"channel.gamma": 0.06})


def test_ncs_sim_of_a_json_scenario_gives_the_digest_of_its_toml(tmp_path: Path) -> None:
    sc = ncs.load(SCENARIOS / "scalar.toml", SETS)
    file = tmp_path / "scalar.json"
    file.write_text(sc.model_dump_json())
    assert ncs_json("sim", file)["digest"] == ncs.simulate(sc).summary.digest


def test_ncs_sim_builds_the_design_once(monkeypatch: pytest.MonkeyPatch) -> None:
    built: list[Any] = []
    design_for = model.design_for

    def counted(sc: ncs.Scenario) -> Any:
        built.append(sc.name)
        return design_for(sc)

    monkeypatch.setattr(model, "design_for", counted)
    result = CliRunner().invoke(main, ["sim", str(SCENARIOS / "scalar.toml"), "--set", "duration=1", "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["ticks"] == 200 and built == ["scalar"]
