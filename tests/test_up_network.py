"""`ncs up` of many loops on one shared network (docs/network.md, "Many loops under `ncs up`"): one
process per role per loop and one network process over Zenoh, the summary and digest of `ncs sim`,
a dead role named with its loop, the recording of `ncs sim --record`, what is not run yet refused in
one line."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader

from ncs.record.analysis import analyze_loops

from support import ENDLESS, SCENARIOS, Lines, leftovers, ncs, new_run_id, role_pid, started, up_args, wait_for, wait_started

EIGHT = SCENARIOS / "pendulum-8-link.toml"
TWO = ("--set", "network.loops=2", "--set", "duration=2")
# two loops on a link so slow that acknowledgements come late (holds), a buffer of one packet drops,
# and delays pass gamma: every path of the network role, its windows and the recorder's replay
CONGESTED = (*TWO, "--set", "network.capacity=2000", "--set", "network.buffer=1")
ENDS_WITHIN = 60  # s: a generous bound on a loaded machine, never asserted as a duration


def _sim_and_up(*sets: str, timeout: float) -> tuple[dict, dict]:
    sim = json.loads(ncs("sim", EIGHT, *sets, "--json", "--allow-violations").stdout)
    up = json.loads(ncs("up", EIGHT, *sets, "--json", "--allow-violations", timeout=timeout).stdout)
    return sim, up


@pytest.mark.timeout(300)
@pytest.mark.parametrize("sets", [TWO, CONGESTED], ids=["two-loops", "two-loops-congested"])
def test_up_of_two_loops_gives_the_summary_and_digest_of_sim(sets: tuple[str, ...]) -> None:
    sim, up = _sim_and_up(*sets, timeout=240)
    assert up["digest"] == sim["digest"]
    assert len(up["loops"]) == 2 and [s["digest"] for s in up["loops"]] == [s["digest"] for s in sim["loops"]]
    assert up["network"] == sim["network"]
    assert up["transport"]["windows"]["network"] >= 1 and "network" in up["transport"]["cpu_s"]
    if sets == CONGESTED:  # the case is what it claims to be: drops, and delays past gamma
        assert up["network"]["dropped"] and up["network"]["delays_past_gamma"] > 0


MIXED = """
[[loop]]

[[loop]]
seed = 7
disturbance = { bound = 0.1 }

[[loop]]
scenario = "scalar"
scheme = { kind = "no-timing" }
"""


@pytest.mark.timeout(300)
def test_up_of_loop_tables_of_their_own_gives_the_digest_of_sim(tmp_path: Path) -> None:
    text = EIGHT.read_text().replace("loops = 8", "loops = 3").replace("duration = 5.0", "duration = 1.0")
    mixed = tmp_path / "mixed.toml"
    mixed.write_text(text + MIXED)
    sim = json.loads(ncs("sim", mixed, "--json").stdout)
    up = json.loads(ncs("up", mixed, "--json", timeout=240).stdout)
    assert up["digest"] == sim["digest"] and len(up["loops"]) == 3 and up["network"] == sim["network"]


@pytest.mark.timeout(300)
def test_up_of_copies_each_on_its_own_channel_gives_the_digest_of_sim() -> None:
    sets = ("--set", "network.loops=2", "--set", "duration=1")
    sim = json.loads(ncs("sim", SCENARIOS / "pendulum.toml", *sets, "--json").stdout)
    up = json.loads(ncs("up", SCENARIOS / "pendulum.toml", *sets, "--json", timeout=240).stdout)
    assert up["digest"] == sim["digest"] and up["network"] is None and len(up["loops"]) == 2
    assert {"channel.0", "channel.1"} <= set(up["transport"]["cpu_s"])  # each loop its own channel process


@pytest.mark.timeout(600)
def test_up_of_the_eight_pendulums_gives_the_digest_of_sim_and_records_it(tmp_path: Path) -> None:
    path = tmp_path / "eight.mcap"
    sim = json.loads(ncs("sim", EIGHT, "--json").stdout)
    up = json.loads(ncs("up", EIGHT, "--json", "--record", path, timeout=540).stdout)
    assert up["digest"] == sim["digest"] and len(up["loops"]) == 8 and up["network"] == sim["network"]
    assert up["ok"] and up["network"]["delay_max"] <= up["network"]["delay_bound"]
    a = analyze_loops(path)  # the file alone replays to the run's digest
    assert a.recording.complete and a.summary.digest == sim["digest"] and len(a.summary.loops) == 8


def _messages(path: Path) -> dict[str, list[Any]]:
    """Every message by topic, in the file's order: its data, but a log line's wall-clock
    timestamp (the run's start plus its tick's time) taken from the run's start."""
    found: dict[str, list[Any]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        start = _start_ns(reader)
        for _, channel, message in reader.iter_messages(log_time_order=False):
            data = json.loads(message.data)
            if "timestamp" in data:
                stamp = data.pop("timestamp")
                data["since_start_ns"] = stamp["sec"] * 10**9 + stamp["nsec"] - start
            found.setdefault(channel.topic, []).append(data)
    return found


def _start_ns(reader: Any) -> int:
    """The run's start (ns of the wall clock) its metadata records."""
    return int(next(m.metadata["start_ns"] for m in reader.iter_metadata() if m.name == "ncs.run"))


@pytest.mark.timeout(300)
def test_up_records_two_loops_as_sim_does(tmp_path: Path) -> None:
    """`ncs up --record` of two congested loops (drops, delays past gamma, WARNINGs on the events
    topics): the file `ncs sim --record` writes, topic by topic and message by message, and its
    analysis gives the digest both printed; the layout is written beside it as by `ncs sim`."""
    by_sim, by_up = tmp_path / "sim.mcap", tmp_path / "up.mcap"
    sim = json.loads(ncs("sim", EIGHT, *CONGESTED, "--json", "--allow-violations", "--record", by_sim).stdout)
    done = ncs("up", EIGHT, *CONGESTED, "--json", "--allow-violations", "--record", by_up, timeout=240)
    up = json.loads(done.stdout)
    assert up["digest"] == sim["digest"] and up["transport"]["recording"] == str(by_up)
    assert f"recorded to {by_up}" in done.stderr and (tmp_path / "up.layout.json").read_text() == \
        (tmp_path / "sim.layout.json").read_text()
    recorded, expected = _messages(by_up), _messages(by_sim)
    assert {"/network/drop", "/loop/0/events", "/loop/1/events"} <= set(expected)  # the case is what it claims
    assert recorded.keys() == expected.keys()
    for topic, messages in expected.items():
        assert recorded[topic] == messages, topic
    a = analyze_loops(by_up)
    assert a.recording.complete and a.summary.digest == sim["digest"]


@pytest.mark.timeout(180)
def test_sigterm_mid_run_of_many_loops_leaves_a_readable_recording(tmp_path: Path) -> None:
    path = tmp_path / "cut.mcap"
    run_id = new_run_id("term-rec-loops")
    with started(up_args(run_id, *TWO, *ENDLESS, "--record", str(path), scenario=EIGHT)) as proc:
        err = Lines(proc.stderr)
        wait_started(err, proc, 150)
        # several chunks (0.5 s of run time each) on disk: the run is well under way
        assert wait_for(lambda: path.exists() and path.stat().st_size > 100_000, 120), err.text()
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=ENDS_WITHIN)
        assert proc.returncode == 143, err.text()
        assert wait_for(lambda: not leftovers(run_id), 5.0), leftovers(run_id)
    a = analyze_loops(path)
    assert not a.recording.cut and a.recording.end is not None and a.recording.end["complete"] == "false"
    assert "SIGTERM" in a.recording.end["reason"], a.recording.end
    assert a.recording.ticks > 100 and all(s.ticks == a.recording.ticks for s in a.summary.loops)


@pytest.mark.timeout(180)
@pytest.mark.parametrize("role", ["sensor.1", "network"])
def test_a_killed_role_of_a_loop_ends_the_run_naming_loop_and_role(role: str) -> None:
    run_id = new_run_id(f"kill-{role.replace('.', '-')}")
    with started(up_args(run_id, *TWO, *ENDLESS, scenario=EIGHT)) as proc:
        err = Lines(proc.stderr)
        wait_started(err, proc, 150)
        pid = role_pid(run_id, role)
        assert pid is not None, leftovers(run_id)
        os.kill(pid, signal.SIGKILL)
        proc.wait(timeout=ENDS_WITHIN)
        assert wait_for(lambda: not leftovers(run_id), 5.0), leftovers(run_id)
        text = err.text()
        named = "role sensor of loop 1" if role == "sensor.1" else "role network"
        assert proc.returncode not in (0, None) and named in text, text
        assert "SIGKILL" in text or "liveliness" in text, text


@pytest.mark.timeout(180)
def test_sigterm_stops_every_process_of_many_loops() -> None:
    run_id = new_run_id("term-loops")
    with started(up_args(run_id, *TWO, *ENDLESS, scenario=EIGHT)) as proc:
        err = Lines(proc.stderr)
        wait_started(err, proc, 150)
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=ENDS_WITHIN)
        assert proc.returncode == 143, err.text()
        assert wait_for(lambda: not leftovers(run_id), 5.0), leftovers(run_id)


@pytest.mark.parametrize(("args", "message"), [
    (("--record", "x.mcap", "--set", "record.every=2"), "record.every = 2: a run of many loops is recorded at every"),
    (("--set", 'clock.mode="realtime"'), "many loops under ncs up run in virtual time only"),
])
def test_what_many_loops_do_not_run_under_up_is_refused_in_one_line(args: tuple[str, ...], message: str) -> None:
    done = ncs("up", EIGHT, *args, check=False)
    assert done.returncode == 2 and message in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1



def test_the_network_promises_only_what_its_queue_has_decided() -> None:
    """Whenever every mode of a loop's sensor has a packet in flight, what `quiet_through` reads from
    that promise holds: the sensor sends nothing through the tick it returns (packets queued for
    several ticks). A reading that let a queued packet's mode be quiet past the
    tick the queue has decided fails here."""
    from ncs import api
    from ncs.network import fixed_point
    from ncs.roles.dataflow import ORDER
    from ncs.roles.network import shared_role
    from ncs.roles.promises import BLOCKED
    from ncs.runtime.local import loops_of
    from ncs.runtime.roster import make_role
    from ncs.transport import memory

    # the eight pendulums at 8 kbit/s: delays of several ticks, mostly within gamma (at 2 kbit/s every
    # packet is late and given up first, which hides a reading that promises too far)
    sets = ["network.capacity=8000"]
    design = api.design(api.load(str(EIGHT), sets))
    run = loops_of(design)
    designs, sc = run.designs, design.scenario
    network = shared_role(sc.network, designs, run.bounds, fixed_point.model(sc.network, len(designs), sc.dt, sc.seed))
    loops = [{name: make_role(name, d) for name in ORDER if name != "channel"} for d in designs]
    promised: list[list[tuple[int, int]]] = [[] for _ in designs]  # (tick, quiet through)
    sent: list[set[int]] = [set() for _ in designs]

    def watch(i: int) -> memory.Observer:
        sensor, modes, most = loops[i]["sensor"], len(designs[i].channel_modes), designs[i].scenario.max_delay_ticks

        def seen(tick: int, frames: dict[str, object]) -> None:
            if frames["sensor"].packets:  # type: ignore[attr-defined]
                sent[i].add(tick)
            if all(sensor.in_flight):  # type: ignore[attr-defined]
                promised[i].append((tick, network.quiet_through(i, (BLOCKED,) * modes, BLOCKED, most)))
        return seen

    memory.run_shared(loops, network, design.scenario.ticks, [watch(i) for i in range(len(designs))])
    ahead = 0
    for i, made in enumerate(promised):
        for tick, through in made:
            assert not [k for k in sent[i] if tick < k <= through], (i, tick, through)
            ahead += through > tick
    # the case is what it claims to be: promises past their tick, with packets queued for more than two ticks
    waited = [f.tick - s for p in network.ports for (_, s), f in p.fates.items() if f.tick is not None]
    assert ahead and max(waited) > 2
