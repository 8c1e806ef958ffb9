"""Foxglove layouts: `ncs layout SCENARIO` for any plant, the pendulum's shipped as what it writes,
and every topic and message path of a scenario's layout exists in a recording of that scenario."""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import pytest

from ncs import api
from ncs.cli.layout import scenario_layout
from ncs.record import layout as fl

from support import SCENARIOS, layout_paths_in_recording, ncs


def _layout_text() -> str:
    return resources.files("ncs.record").joinpath("layouts/pendulum.json").read_text()


def test_the_shipped_layout_is_what_ncs_layout_writes():
    assert _layout_text() == ncs("layout", "pendulum").stdout, \
        "run ncs layout pendulum -o ncs/record/layouts/pendulum.json --force"


def test_every_path_of_the_shipped_layout_exists_in_a_pendulum_recording(pendulum_run):
    _, path = pendulum_run
    references, plotted = layout_paths_in_recording(json.loads(_layout_text()), path)
    assert {kind for kind, _ in references} == {"Plot", "Log"}
    assert plotted == 14  # (a) seven series, (b) two, (c) four states, (d) one input


@pytest.mark.parametrize("name", sorted(p.stem for p in SCENARIOS.glob("*.toml")))
def test_every_path_of_a_scenarios_layout_exists_in_its_recording(name: str, tmp_path: Path):
    """Its states, inputs and every channel mode, as the recording of a short run names them."""
    sc = api.load(name, {"duration": 5.0})  # each sends a packet by then (complex-rate at 4.1 s)
    design = api.design(sc)
    layout = json.loads(fl.text(scenario_layout(design)))
    path = tmp_path / f"{name}.mcap"
    if sc.network.shared:
        run = api.simulate_network(design, record=path)
        assert run.layout is not None and json.loads(run.layout.read_text()) == layout  # as ncs sim writes it
        plotted_per_loop, first = 2 + 1, run.loops[0]  # |z| and J of mode 1, the first state
    else:
        run = api.simulate(design, record=path)
        plotted_per_loop, first = 9 * len(design.channel_modes) + sc.plant.n + sc.plant.m, run.summary
    assert first.packets > 0  # (loop 0's) event log's topic is in the file
    references, plotted = layout_paths_in_recording(layout, path)
    assert {kind for kind, _ in references} == {"Plot", "Log"}
    assert plotted >= len(run.loops if sc.network.shared else [run]) * plotted_per_loop


def test_ncs_layout_keeps_a_file_already_there_unless_forced(tmp_path: Path):
    mine = tmp_path / "mine.json"
    mine.write_text("mine")
    refused = ncs("layout", "scalar", "-o", mine, check=False)
    assert refused.returncode == 2 and "a file is there already, kept; --force replaces it" in refused.stderr
    assert "Traceback" not in refused.stderr and mine.read_text() == "mine"
    ncs("layout", "scalar", "-o", mine, "--force")
    assert json.loads(mine.read_text()) == json.loads(fl.text(scenario_layout(api.design(api.load("scalar")))))
    folder = ncs("layout", "scalar", "-o", tmp_path, check=False)
    assert folder.returncode == 2 and "cannot write the layout there" in folder.stderr
