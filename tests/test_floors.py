"""The declared floors are the tested floors. .ci/run installs ncs with every dependency of
pyproject.toml at its lowest declared version (tools/floors.py) in a venv of its own and runs the
tests marked `floors` there: each shipped linear scenario designed and run (mpmath, numpy,
pydantic; a 1-state plant among them), an FMU plant (fmpy), a run recorded and read back with
its plots (mcap, zstandard, foxglove-sdk, orjson, matplotlib), a scenario from a dict recorded
(tomlkit), `ncs up` (Zenoh) and a sweep on a Dask cluster (dask, distributed). In the full suite
they run with the versions CI installs. This file imports only pytest, ncs and support, all the
floors' venv has."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

import ncs as api

import support
from support import LINEAR_SCENARIOS, ROOT, SCENARIOS, leftovers, new_run_id, wait_for

SHORT = {"duration": 0.5}


def _floors() -> list[str]:
    spec = importlib.util.spec_from_file_location("floors", ROOT / "tools" / "floors.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return list(module.floors())


def test_every_dependency_is_pinned_at_its_floor() -> None:
    pins = _floors()
    assert "mpmath==1.4" in pins and "mcap==1.6.0" in pins
    assert len(pins) == len({p.split("==")[0] for p in pins}) >= 16


@pytest.mark.floors
@pytest.mark.parametrize("name", LINEAR_SCENARIOS)
def test_every_shipped_linear_scenario_runs(name: str) -> None:
    run = api.simulate(api.load(SCENARIOS / name, SHORT))
    assert run.summary.ticks == run.planned > 0


@pytest.mark.floors
def test_an_fmu_plant_runs() -> None:
    run = api.simulate(api.load("fmu-pendulum", {"duration": 0.2}))
    assert run.summary.ticks == run.planned


@pytest.mark.floors
def test_a_recording_reads_back_with_its_plots(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    run = api.simulate(api.load("scalar", SHORT), record=path)
    assert api.open_recording(path).summary == run.summary
    support.ncs("analyze", path, "--plots", tmp_path / "plots")
    assert any((tmp_path / "plots").iterdir())


@pytest.mark.floors
def test_a_scenario_from_a_dict_records_its_tables_as_toml(tmp_path: Path) -> None:
    data = {"plant": {"A": [[1.0]], "B": [[1.0]], "x0": [0.0]}, "controller": {"K": [[2.0]]}, "duration": 0.2}
    path = tmp_path / "dict.mcap"
    api.simulate(api.load(data), record=path)
    assert api.open_recording(path).summary.ticks == 40


@pytest.mark.floors
def test_up_and_a_cluster_sweep_give_the_digest_of_simulate() -> None:
    sc = api.load("scalar", SHORT)
    expected = api.simulate(sc).summary.digest
    run_id = new_run_id("floors")
    assert api.up(sc, run_id=run_id, join_timeout=60).summary.digest == expected
    assert wait_for(lambda: not leftovers(run_id), 10.0), leftovers(run_id)
    swept = api.sweep(sc, {"channel.gamma": [sc.channel.gamma]}, cluster="local:1")
    assert [r["digest"] for r in swept.rows] == [expected], swept.rows
