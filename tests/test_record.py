"""The recorder: exact replay, schemas, the mcap library's readers, chunks bounded in time, cut files."""

from __future__ import annotations

import json
from pathlib import Path

import foxglove.messages as fg
import pytest
from mcap.reader import NonSeekingReader, make_reader

from ncs.record import mcap as record
from ncs.record.analysis import analyze, file_status

from support import BROKEN, PENDULUM, SCENARIOS, ncs


def test_replay_gives_the_runs_summary_exactly(pendulum_run):
    summary, path = pendulum_run
    a = analyze(path)
    assert a.summary.to_dict() == summary  # every number, not just R_s, packets and digest
    assert (a.summary.R_s, a.summary.packets, a.summary.digest) == \
        (summary["R_s"], summary["packets"], summary["digest"])
    assert not a.recording.cut and a.recording.end["complete"] == "true"


def test_every_channel_has_a_json_schema_and_the_seeking_reader_opens_the_file(pendulum_run):
    _, path = pendulum_run
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert {c.topic for c in summary.channels.values()} == set(record.TOPICS)
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            assert json.loads(schema.data)["type"] == "object"
        counts = {}
        for schema, channel, message in reader.iter_messages():
            fields = json.loads(schema.data)["required"]
            assert set(json.loads(message.data)) == set(fields), channel.topic
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        assert counts == {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
        names = {m.name for m in reader.iter_metadata()}
        assert {"ncs.run", "ncs.scenario", "ncs.versions", "ncs.plant", "ncs.design", "ncs.end"} <= names


def test_the_non_seeking_reader_reads_every_message(pendulum_run):
    _, path = pendulum_run
    with open(path, "rb") as f:
        n = sum(1 for _ in NonSeekingReader(f).iter_messages(log_time_order=False))
    assert n == analyze(path).recording.messages


def test_log_time_is_the_wall_clock_start_plus_virtual_time_and_chunks_span_at_most_half_a_second(pendulum_run):
    summary, path = pendulum_run
    rec, _ = record.read(path)
    start = int(rec.metadata["ncs.run"]["start_ns"])
    assert start > 1_577_836_800 * 10**9  # after 2020: lines up with other recordings in Foxglove
    with open(path, "rb") as f:
        reader = make_reader(f)
        for _, _, message in reader.iter_messages(topics=["/plant/state"]):
            assert message.log_time == start + json.loads(message.data)["tick"] * 5_000_000  # dt = 0.005 s
        chunks = reader.get_summary().chunk_indexes
    assert len(chunks) >= summary["ticks"] // 100
    assert max(c.message_end_time - c.message_start_time for c in chunks) < 0.5e9


def test_fields_carry_the_scenarios_names_and_units_and_modes_their_eigenvalue(pendulum_run):
    _, path = pendulum_run
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        by_topic = {c.topic: c for c in summary.channels.values()}
        state = json.loads(summary.schemas[by_topic["/plant/state"].schema_id].data)["properties"]
        assert {k: record.unit_of(state[k]) for k in ("y", "ydot", "phi", "phidot")} == \
            {"y": "m", "ydot": "m/s", "phi": "rad", "phidot": "rad/s"}
        assert state["ydot"]["description"] == "state ydot [m/s]"  # the unit where a reader of the schema sees it
        assert record.unit_of(state["w"]["properties"]["phidot"]) == "rad/s/s"
        assert record.unit_of(state["t"]) == "s" and record.unit_of(state["tick"]) == ""
        command = json.loads(summary.schemas[by_topic["/controller/command"].schema_id].data)["properties"]
        assert record.unit_of(command["u"]["properties"]["F"]) == "N"
        eigenvalue = float(by_topic["/sensor/error"].metadata["mode1.eigenvalue"])
        assert 5 < eigenvalue < 6  # the pendulum's unstable mode, sqrt(31.18) about 5.58
        _, _, first = next(reader.iter_messages(topics=["/plant/state"]))
        assert json.loads(first.data)["phidot"] == 0.1001  # plant.x0, by name


# foxglove.Log's fields, as foxglove-sdk's schemas/jsonschema/Log.json (of the SDK ncs pins) requires them
FOXGLOVE_LOG = ["timestamp", "level", "message", "name", "file", "line"]


def test_events_are_foxglove_logs_of_every_packet_exactly_as_the_official_schema(pendulum_run):
    summary, path = pendulum_run
    rec, _ = record.read(path)
    start = int(rec.metadata["ncs.run"]["start_ns"])
    levels: dict[str, int] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, _, message in reader.iter_messages(topics=[record.EVENTS]):
            assert schema.name == "foxglove.Log"
            written = json.loads(schema.data)
            assert written["required"] == FOXGLOVE_LOG and list(written["properties"]) == FOXGLOVE_LOG
            log = json.loads(message.data)
            assert list(log) == FOXGLOVE_LOG  # no field of ncs's own
            # the SDK's own foxglove.Log takes these fields and no other
            fg.Log(timestamp=fg.Timestamp(**log["timestamp"]), level=fg.LogLevel.Info, message=log["message"],
                   name=log["name"], file=log["file"], line=log["line"])
            assert log["timestamp"]["sec"] * 10**9 + log["timestamp"]["nsec"] == message.log_time
            assert (log["file"], log["line"]) == ("tick", (message.log_time - start) // 5_000_000)  # its tick
            assert log["message"].startswith(f"tick {log['line']}: ")
            levels[log["name"]] = levels.get(log["name"], 0) + 1
    assert levels == {"sensor": summary["packets"], "channel": summary["delivered"]}  # every guarantee held


def test_metadata_carry_the_scenario_and_design(pendulum_run):
    _, path = pendulum_run
    rec, ticks = record.read(path)
    assert sum(1 for _ in ticks) == rec.ticks
    assert rec.metadata["ncs.scenario"]["toml"] == PENDULUM.read_text()
    assert rec.scenario_json["duration"] == 10.0  # the override, resolved
    assert json.loads(rec.metadata["ncs.design"]["json"])["modes"][0]["g"] >= 1
    assert rec.metadata["ncs.versions"]["mcap"] == "1.6.0"


@pytest.mark.parametrize("keep", [0.2, 0.4, 0.6, 0.9, 0.999])
def test_a_file_cut_anywhere_reads_cleanly_up_to_the_damage(pendulum_run, tmp_path, keep):
    summary, path = pendulum_run
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * keep)])
    a = analyze(cut)
    assert a.recording.cut
    # a cut in the summary section (after the end record) loses no tick, but is still a cut
    assert 0 < a.recording.ticks <= summary["ticks"]
    assert a.recording.ticks < summary["ticks"] or keep > 0.95
    assert file_status(a)["note"].startswith("file cut")


def _first_chunk(path: Path) -> int:
    """The byte offset of the recording's first chunk record (MCAP: an 8-byte magic, then records of
    an opcode byte, a little-endian uint64 length and the content; a chunk's opcode is 0x06): what
    comes before it is the header and the metadata, whatever their size."""
    data = path.read_bytes()
    at = 8
    while data[at] != 0x06:
        at += 9 + int.from_bytes(data[at + 1:at + 9], "little")
    return at


def test_a_file_cut_before_its_first_tick_says_so(pendulum_run, tmp_path):
    _, path = pendulum_run
    cut = tmp_path / "early.mcap"
    cut.write_bytes(path.read_bytes()[:_first_chunk(path)])  # the header and metadata only
    with pytest.raises(record.RecordingError, match=r"no whole tick.*cut before its first chunk"):
        analyze(cut)


def test_a_file_that_is_not_a_recording_is_refused_with_its_name(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    with pytest.raises(record.RecordingError, match=r"bad\.mcap"):
        analyze(bad)


def test_close_is_idempotent_and_an_exception_is_named_in_the_end_record(tmp_path):
    from ncs import scenario
    from ncs.runtime.local import simulate
    from ncs.scheme import design

    sc, text = scenario.load(PENDULUM, ["duration=1"])
    path = tmp_path / "x.mcap"

    def fail_at_tick_50(tick, frames):
        if tick == 50:
            raise RuntimeError("disk on fire")

    d = design.build(sc)
    with pytest.raises(RuntimeError), record.Recorder(path, d, text) as rec:
        simulate(d, [rec.observe, fail_at_tick_50])
    rec.close()
    rec2, ticks = record.read(path)
    assert sum(1 for _ in ticks) == 51 and not rec2.cut
    assert rec2.end["complete"] == "false" and "disk on fire" in rec2.end["reason"]


def test_record_path_placeholders():
    p = record.resolve_path("runs/{name}-{seed}-{stamp}.mcap", "pendulum", 3)
    assert p.name.startswith("pendulum-3-") and p.suffix == ".mcap"
    with pytest.raises(ValueError, match="placeholder"):
        record.resolve_path("runs/{nope}.mcap", "pendulum", 3)


def test_sim_cli_records_and_analyze_cli_reports_the_same_numbers(tmp_path):
    out = tmp_path / "run-{name}.mcap"
    sim = json.loads(ncs("sim", str(PENDULUM), "--json", "--record", str(out)).stdout)
    path = tmp_path / "run-pendulum.mcap"
    result = json.loads(ncs("analyze", str(path), "--json").stdout)
    s = result["summary"]
    assert (s["R_s"], s["packets"], s["digest"]) == (sim["R_s"], sim["packets"], sim["digest"])
    assert result["file"]["cut"] is False
    text = ncs("analyze", str(path)).stdout
    assert f"digest {sim['digest']}" in text and "complete: 1000 ticks" in text


def test_an_fmu_run_names_the_fmu_file_and_its_hash(tmp_path):
    import hashlib

    from mcap.reader import make_reader

    path = tmp_path / "fmu.mcap"
    ncs("sim", str(SCENARIOS / "fmu-pendulum.toml"), "--set", "duration=1", "--record", str(path))
    with path.open("rb") as f:
        plant = next(m.metadata for m in make_reader(f).iter_metadata() if m.name == "ncs.plant")
    assert plant["kind"] == "fmu" and plant["path"] == "fmus/pendulum"
    assert plant["sha256"] == hashlib.sha256(open(plant["file"], "rb").read()).hexdigest()


def test_a_broken_guarantee_is_a_warning_on_the_event_topic(tmp_path):
    from ncs import scenario
    from ncs.runtime.local import simulate
    from ncs.scheme import design

    sc, text = scenario.load(PENDULUM, ["duration=2", *BROKEN[1::2]])
    path = tmp_path / "broken.mcap"
    d = design.build(sc)
    with record.Recorder(path, d, text) as rec:
        summary = simulate(d, [rec.observe], rec.violation).summary.to_dict()
    with open(path, "rb") as f:
        warnings = [json.loads(m.data)["message"] for _, _, m in make_reader(f).iter_messages(topics=[record.EVENTS])
                    if json.loads(m.data)["level"] == record.WARNING]
    post = sum(1 for w in warnings if "rho0 J" in w)
    assert post == summary["modes"][0]["post_over"] > 0
