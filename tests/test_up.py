"""`ncs up`: one OS process per role over Zenoh, the same trace as `ncs sim`, and real time."""

from __future__ import annotations

import json

import pytest

from ncs import scenario
from ncs.plants.model import design_for
from ncs.runtime.local import simulate

from support import PENDULUM, Lines, leftovers, new_run_id, started, up_args, wait_for


def _up_json(run_id: str, *sets: str, timeout: float = 60) -> dict:
    args = up_args(run_id, "--json", *[a for s in sets for a in ("--set", s)])
    with started(args) as proc:
        out, err = proc.communicate(timeout=timeout)
        assert proc.returncode == 0, err
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)
    return json.loads(out)


@pytest.mark.timeout(120)
@pytest.mark.parametrize("delay", ["uniform", "max"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_up_prints_the_digest_of_sim(seed: int, delay: str) -> None:
    sets = [f"seed={seed}", f'channel.delay="{delay}"']
    sc, _ = scenario.load(PENDULUM, sets)
    expected = simulate(design_for(sc)).summary.to_dict()
    got = _up_json(new_run_id("digest"), *sets)
    assert got["digest"] == expected["digest"]
    assert got["packets"] == expected["packets"] and got["ticks"] == expected["ticks"]
    assert got["checks"] == expected["checks"]


@pytest.mark.timeout(120)
def test_one_process_per_role() -> None:
    run_id = new_run_id("procs")
    with started(up_args(run_id, "--set", "duration=30")) as proc:
        err = Lines(proc.stderr)
        assert wait_for(lambda: err.has("started"), 30), err.text()
        roles = sorted(line.split(" role ")[1].split()[0] for line in leftovers(run_id) if " role " in line)
        assert roles == ["channel", "controller", "plant", "recorder", "sensor"]
        proc.communicate(timeout=60)
        assert proc.returncode == 0


@pytest.mark.timeout(120)
def test_realtime_run_meets_the_delay_bound() -> None:
    # a lateness limit no loaded machine reaches: what is tested is the delay bound and the section's shape
    # (a run that misses real time: tests/test_realtime_kept.py)
    got = _up_json(new_run_id("rt"), 'clock.mode="realtime"', "clock.lateness_limit=1")
    rt = got["realtime"]
    assert rt["packets"] > 0 and rt["packets"] == got["delivered"]
    assert rt["delay_over_gamma"] == 0, rt
    assert rt["delay_max"] <= got["gamma"]
    assert 0 <= rt["lateness_p50"] <= rt["lateness_p99"] <= rt["lateness_max"]
    assert got["transport"]["wall_s"] >= got["duration"]  # paced: 5 s of simulated time took 5 s
    assert all(c["ok"] for c in got["checks"]), [c for c in got["checks"] if not c["ok"]]
    # the wall-clock check has the checks' shape but stays beside them: the run's own are sim's
    sc, _ = scenario.load(PENDULUM, ['clock.mode="realtime"'])
    assert got["checks"] == simulate(design_for(sc)).summary.to_dict()["checks"]
    kept, wall = rt["checks"]
    assert all(set(c) == set(got["checks"][0]) and c["ok"] for c in rt["checks"]) and wall["of"] == rt["packets"]
    assert kept["of"] == 1 and rt["lateness_limit"] == 1 and rt["lateness_p99"] <= 1
