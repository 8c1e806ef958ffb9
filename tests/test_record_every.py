"""record.every = N: a recording of every Nth tick (and of every tick with a packet, a delivery or a
reception, and the last), which `ncs analyze` replays by re-simulating the ticks between, checking
each tick the file holds against the re-simulation bit for bit: the same summary, digest and trace."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import ncs
from ncs.plants.model import design_for
from ncs.record import mcap as record
from ncs.record.analysis import analyze, file_status
from ncs.roles.frames import PlantFrame
from ncs.runtime.local import resimulate, simulate

from support import PENDULUM, SCENARIOS

EVERY = 10


def _recorded_ticks(path) -> list[int]:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [json.loads(m.data)["tick"] for _, _, m in make_reader(f).iter_messages(topics=[record.CLOSING_TOPIC])]


def _ticks_with_packets(path) -> set[int]:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return {json.loads(m.data)["tick"]
                for _, _, m in make_reader(f).iter_messages(topics=["/sensor/packet", "/channel/delivery"])}


def test_a_file_of_every_nth_tick_replays_to_the_summary_and_trace_of_the_whole_file(tmp_path) -> None:
    full, sparse = tmp_path / "full.mcap", tmp_path / "sparse.mcap"
    run = ncs.simulate(ncs.load(PENDULUM, {"duration": 10}), record=full)
    ncs.simulate(ncs.load(PENDULUM, {"duration": 10, "record.every": EVERY}), record=sparse)
    whole, kept = ncs.open_recording(full), ncs.open_recording(sparse)
    assert kept.summary == whole.summary and kept.summary.digest == run.summary.digest
    assert kept.trace is not None and whole.trace is not None
    arrays = kept.trace.arrays()
    assert arrays.keys() == whole.trace.arrays().keys()
    assert all(np.array_equal(a, whole.trace.arrays()[k], equal_nan=True) for k, a in arrays.items())
    ticks = set(_recorded_ticks(sparse))
    assert set(range(0, 2000, EVERY)) | {1999} | _ticks_with_packets(full) <= ticks
    assert _ticks_with_packets(full) and len(ticks) < 2000 // 3
    assert file_status(analyze(sparse, resimulate))["every"] == EVERY
    with pytest.raises(record.RecordingError, match=r"record\.every"):
        analyze(sparse)  # without a way to re-simulate, it says what replays it


def _record_sparse(path: Path, through: Callable[[record.Recorder, int, dict[str, object]], None]) -> None:
    """A 2 s pendulum run recorded with record.every, each tick's frames passed to the recorder by `through`."""
    design = design_for(ncs.load(PENDULUM, {"duration": 2, "record.every": EVERY}))
    with record.Recorder(path, design, "") as rec:
        simulate(design, [lambda tick, frames: through(rec, tick, frames)])


def test_a_tick_that_differs_from_the_re_simulation_is_named(tmp_path) -> None:
    """The file is held to the run its scenario gives: one altered state is found, at its tick."""
    def altered(rec: record.Recorder, tick: int, frames: dict[str, object]) -> None:
        plant = frames["plant"]
        assert isinstance(plant, PlantFrame)
        if tick == 3 * EVERY:
            frames = {**frames, "plant": plant._replace(x=(plant.x[0] + 1e-12, *plant.x[1:]))}
        rec.observe(tick, frames)

    path = tmp_path / "altered.mcap"
    _record_sparse(path, altered)
    with pytest.raises(record.RecordingError, match=f"tick {3 * EVERY} \\(plant\\) differs"):
        analyze(path, resimulate)


def test_a_run_stopped_on_a_tick_left_out_ends_the_file_there(tmp_path) -> None:
    def stop_at_13(rec: record.Recorder, tick: int, frames: dict[str, object]) -> None:
        rec.observe(tick, frames)
        if tick == 13:
            raise KeyboardInterrupt

    path = tmp_path / "stopped.mcap"
    with pytest.raises(KeyboardInterrupt):
        _record_sparse(path, stop_at_13)
    assert _recorded_ticks(path)[-1] == 13
    a = analyze(path, resimulate)
    assert a.recording.ticks == a.summary.ticks == 14 and a.recording.end["ticks"] == "14"


@pytest.mark.parametrize("name,sets,named", [
    (PENDULUM, {"record.every": 10, "clock.mode": "realtime"}, "virtual time"),
    (SCENARIOS / "fmu-pendulum.toml", {"record.every": 10}, "native linear plant"),
    (PENDULUM, {"record.every": 0}, "greater than or equal to 1"),
])
def test_record_every_is_refused_where_a_replay_cannot_re_simulate(name: Path, sets: dict[str, object],
                                                                    named: str) -> None:
    with pytest.raises(ncs.ScenarioError, match=r"record\.every") as refused:
        ncs.load(name, sets)
    assert named in str(refused.value)
