"""`ncs up` of many loops on one shared network (docs/network.md, "Many loops under `ncs up`"): one
process per role per loop and one network process over Zenoh, the summary and digest of `ncs sim`,
a dead role named with its loop, what is not run yet refused in one line."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pytest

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
def test_up_of_the_eight_pendulums_gives_the_digest_of_sim() -> None:
    sim, up = _sim_and_up(timeout=540)
    assert up["digest"] == sim["digest"] and len(up["loops"]) == 8 and up["network"] == sim["network"]
    assert up["ok"] and up["network"]["delay_max"] <= up["network"]["delay_bound"]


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
    (("--record", "x.mcap"), "recording many loops under ncs up: not yet"),
    (("--set", 'record.mcap="x.mcap"'), "recording many loops under ncs up: not yet"),
    (("--pace", "2"), "serving or pacing many loops under ncs up: not yet"),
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
