"""Many loops recorded (docs/network.md, "Recorded, live, analyzed"): `ncs sim --record` of a
shared network writes each loop's topics under /loop/<i> and the network's under /network, files
the mcap library's readers open; `ncs analyze` replays every loop's checks and the network's from
the file alone to the run's summary and digest, a cut file up to the cut; the layout beside the
file plots paths the file holds; a recording of one loop keeps today's topics."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import NonSeekingReader, make_reader

from ncs import api
from ncs.record import mcap as record
from ncs.record.analysis import analyze_loops

from support import PENDULUM, layout_paths_in_recording, ncs

EIGHT = "pendulum-8-link"
LOOP_TOPIC = re.compile(r"/loop/(\d+)(/.*)")
# at 6 kbit/s one 288-bit packet takes 48 ms and eight of them 0.384 s, past gamma = 0.1 s
CUT = ("--set", "network.capacity=6000")


def _recorded(folder: Path, name: str, *sets: str) -> tuple[dict[str, Any], Path]:
    """`ncs sim EIGHT --record` for 2 s with `sets`: (the summary it printed, the file)."""
    path = folder / f"{name}.mcap"
    done = ncs("sim", EIGHT, "--json", "--set", "duration=2", *sets, "--record", path, check=False)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout), path


@pytest.fixture(scope="module")
def eight(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], Path]:
    return _recorded(tmp_path_factory.mktemp("loops"), "eight")


@pytest.fixture(scope="module")
def cut_capacity(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], Path]:
    return _recorded(tmp_path_factory.mktemp("loops"), "cut", *CUT)


def _as_printed(summary: dict[str, Any]) -> Any:
    """A summary as `--json` prints it (JSON: its integer keys as strings)."""
    return json.loads(json.dumps(summary))


def _messages(path: Path) -> dict[str, list[dict[str, Any]]]:
    """Every message by topic, through the mcap library's seeking reader, each holding exactly the
    fields its channel's JSON Schema requires."""
    found: dict[str, list[dict[str, Any]]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            assert json.loads(schema.data)["type"] == "object"
        for schema, channel, message in reader.iter_messages():
            data = json.loads(message.data)
            assert set(data) == set(json.loads(schema.data)["required"]), channel.topic
            found.setdefault(channel.topic, []).append(data)
        assert {t: len(m) for t, m in found.items()} == \
            {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    return found


def test_each_loop_has_todays_topics_under_its_prefix_and_the_network_its_own(eight):
    summary, path = eight
    messages = _messages(path)
    loops: dict[int, set[str]] = {}
    for topic in messages:
        if topic.startswith("/network/"):
            assert topic in record.NETWORK_TOPICS
            continue
        found = LOOP_TOPIC.fullmatch(topic)
        assert found is not None, topic
        assert found[2] in record.TOPICS, topic
        loops.setdefault(int(found[1]), set()).add(found[2])
    assert sorted(loops) == list(range(8))
    for topics in loops.values():  # every tick of every loop: its state, its error, its command
        assert {"/plant/state", "/sensor/error", "/controller/command"} <= topics
    for n, loop in enumerate(summary["loops"]):  # each loop's packets on its own topics
        assert len(messages.get(f"/loop/{n}/sensor/packet", [])) == loop["packets"]
    queue = messages[record.NETWORK_QUEUE]
    assert [m["tick"] for m in queue] == list(range(summary["loops"][0]["ticks"]))
    assert max(m["queue"] for m in queue) == summary["network"]["queue_max"]
    assert queue[-1]["utilization"] == pytest.approx(summary["network"]["utilization"], rel=1e-12)
    packets = messages[record.NETWORK_PACKET]
    assert len(packets) == sum(p["delivered"] for p in summary["network"]["per_loop"])
    assert all(p["delay"] <= p["bound"] for p in packets)
    assert max(p["delay"] for p in packets) == summary["network"]["delay_max"]
    with open(path, "rb") as f:  # the streaming reader too
        assert sum(1 for _ in NonSeekingReader(f).iter_messages(log_time_order=False)) == \
            sum(map(len, messages.values()))


def test_analyze_replays_every_loop_and_the_network_to_the_runs_summary(eight):
    summary, path = eight
    a = analyze_loops(path)
    assert _as_printed(a.summary.to_dict()) == summary  # every loop's checks and digest, the network's figures
    assert a.recording.complete and a.recording.loops == 8
    out = json.loads(ncs("analyze", path, "--json").stdout)
    assert out["summary"] == summary and out["file"]["complete"]
    text = ncs("analyze", path).stdout
    assert f"digest {summary['digest']}" in text and "network checks per loop" in text
    assert text.count(": 0 past it; 0 delays past gamma") == 8


def test_a_capacity_cut_until_delays_pass_gamma_is_counted_per_loop_from_the_file(cut_capacity):
    summary, path = cut_capacity
    net = summary["network"]
    assert net["delays_past_gamma"] > 0 and net["delay_max"] <= net["delay_bound"]
    a = analyze_loops(path)
    assert _as_printed(a.summary.to_dict()) == summary
    assert a.summary.network is not None
    assert [p.delays_past_gamma for p in a.summary.network.per_loop] == [p["delays_past_gamma"] for p in net["per_loop"]]
    assert not a.summary.assumptions_held and not a.summary.ok
    # each late packet's delay on /network/packet, past its loop's gamma, within the derived bound
    packets = _messages(path)[record.NETWORK_PACKET]
    assert any(p["delay"] > p["gamma"] for p in packets) and all(p["delay"] <= p["bound"] for p in packets)
    done = ncs("analyze", path, check=False)  # broken only after an assumption broke: exit 0, said so
    assert done.returncode == 0 and "only after an assumption broke" in done.stdout, done.stderr


def test_a_cut_file_replays_every_loop_up_to_the_cut(cut_capacity, tmp_path):
    summary, path = cut_capacity
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:len(data) // 2])
    a = analyze_loops(cut)
    rec = a.recording
    assert rec.cut and 0 < rec.ticks < summary["loops"][0]["ticks"]
    sent = _messages(path)
    for n, loop in enumerate(a.summary.loops):
        assert loop.ticks == rec.ticks
        assert loop.packets == sum(1 for m in sent.get(f"/loop/{n}/sensor/packet", []) if m["tick"] < rec.ticks)
    done = ncs("analyze", cut, check=False)
    assert done.returncode == 4 and "file cut" in done.stdout, done.stderr


def test_the_layout_beside_the_recording_plots_what_it_holds(eight):
    _, path = eight
    layout = json.loads(path.with_name("eight.layout.json").read_text())
    references, plotted = layout_paths_in_recording(layout, path)
    topics = {r.partition(".")[0] for _, r in references}
    assert {f"/loop/{n}/sensor/error" for n in range(8)} <= topics
    assert {record.NETWORK_PACKET, record.NETWORK_QUEUE} <= topics
    assert plotted == 8 * 2 + 8 + 3 + 2  # |z| and J, a state per loop; delay, bound, gamma; queue, utilization


def test_a_recording_of_one_loop_keeps_todays_topics(tmp_path):
    path = tmp_path / "one.mcap"
    summary = json.loads(ncs("sim", PENDULUM, "--json", "--set", "duration=2", "--record", path).stdout)
    assert set(_messages(path)) <= set(record.TOPICS)
    rec, ticks = record.read(path)
    assert sum(1 for _ in ticks) == summary["ticks"] and rec.loops == 0 and "ncs.loops" not in rec.metadata
    assert not path.with_name("one.layout.json").exists()


def test_the_python_call_records_two_loops_with_their_layout(tmp_path):
    path = tmp_path / "two.mcap"
    run = api.simulate_network(api.load(EIGHT, {"network.loops": 2, "duration": 1.0}), record=path)
    assert run.recording == path and run.layout == path.with_name("two.layout.json") and run.layout.exists()
    a = analyze_loops(path)
    assert a.summary == run.summary and len(a.summary.loops) == 2
    with pytest.raises(record.RecordingError, match="a recording of 2 loops; read it with ncs analyze"):
        api.open_recording(path)
    mine = tmp_path / "kept.layout.json"  # a file of that name is kept, as a recording is
    mine.write_text("mine")
    again = api.simulate_network(api.load(EIGHT, {"network.loops": 2, "duration": 0.5}), record=tmp_path / "kept.mcap")
    assert again.recording is not None and again.layout is None and mine.read_text() == "mine"


def test_recording_every_nth_tick_of_many_loops_is_refused_in_one_line(tmp_path):
    done = ncs("sim", EIGHT, "--set", "duration=1", "--set", "record.every=2", "--record", tmp_path / "x.mcap",
                   check=False)
    assert done.returncode == 2 and "record.every = 2: a run of many loops is recorded at every tick" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and not (tmp_path / "x.mcap").exists()


def test_a_recording_whose_network_steps_do_not_match_its_loops_is_refused(tmp_path):
    """The replay checks every loop's controller frame against what the recorded steps deliver: a
    file whose /network/packet lacks a delivery the loop's channel frame has is named, not analyzed."""
    from dataclasses import replace

    from ncs.runtime.local import loops_of, loops_recorder, simulate_network

    sc = api.load(EIGHT, {"network.loops": 2, "duration": 1.0})
    loops = loops_of(api.design(sc))
    path = tmp_path / "altered.mcap"
    with loops_recorder(loops, path, sc.to_toml()) as rec:
        write = rec.network

        def without_deliveries(tick, step, role):  # the network's messages lose every delivery
            write(tick, replace(step, delivered=()), role)

        rec.network = without_deliveries
        assert simulate_network(loops, rec).summary.loops[1].delivered > 0
    with pytest.raises(record.RecordingError, match="differs from the run rebuilt from its scenario"):
        analyze_loops(path)
