"""Absurd designs are refused before they run, and a run whose plant runs away is caught: every
scalar of a scenario is bounded like a matrix entry, the plant's size is bounded, and a state
beyond the bound its design implies (or plant.state_bound), or not finite, is divergence: exit 3
with the tick and the state named, alike in `ncs sim`, `ncs up` and `ncs analyze`."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from ncs.roles.frames import ControllerFrame, PlantFrame, SensorFrame
from ncs.roles.monitor import Monitor
from ncs.scenario import MAX_STATES
from ncs.scheme import state_bound

from support import BROKEN, PENDULUM, SCENARIOS, SINGLE_LOOP_SCENARIOS, load, ncs, new_run_id, sim, started, up_args

pytestmark = pytest.mark.timeout(180)

SCALAR = SCENARIOS / "scalar.toml"
PLANT_CHECK = "plant: every state finite and within the state bound (not diverged)"


def _plant_check(summary: dict) -> dict:
    return next(c for c in summary["checks"] if c["name"] == PLANT_CHECK)


BEYOND = "must satisfy |value| <= 1e+12"


@pytest.mark.parametrize(("key", "value", "rule"), [
    ("scheme.J", "1e300", BEYOND), ("scheme.J_margin", "1e13", BEYOND), ("scheme.b", "1e300", BEYOND),
    ("plant.disturbance.bound", "1e13", BEYOND), ("plant.disturbance.frequency", "1e300", BEYOND),
    ("dt", "1e13", BEYOND), ("plant.state_bound", "0", "must be a finite number > 0"),
    ("max_ticks", str(10**13), "less than or equal to 1000000000000"),
])
def test_an_absurd_scalar_is_refused_naming_its_key_and_rule(key: str, value: str, rule: str) -> None:
    done = ncs("sim", SCALAR, "--set", f"{key}={value}", timeout=60, check=False)
    assert done.returncode == 2, done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert f"{key} = " in line and rule in line, line


def _plant_of(n: int) -> str:
    """A scenario of n states: one unstable mode, n - 1 stable ones, one input that K places at -1."""
    A = [[(1.0 if i == 0 else -1.0 - 0.1 * i) if i == j else (0.01 if j > i else 0.0) for j in range(n)]
         for i in range(n)]
    B = [[1.0] if i == 0 else [0.0] for i in range(n)]
    K = [[A[0][j] + (1.0 if j == 0 else 0.0) for j in range(n)]]
    return (f'name = "n{n}"\nduration = 0.5\n[plant]\nA = {A}\nB = {B}\nx0 = {[0.0] * n}\n'
            f'disturbance = {{ kind = "uniform", bound = 0.01 }}\n[controller]\nK = {K}\n[channel]\ngamma = 0.05\n')


def test_a_plant_beyond_the_size_limit_is_refused_at_once_and_one_at_it_runs(tmp_path: Path) -> None:
    big, limit = tmp_path / "big.toml", tmp_path / "limit.toml"
    big.write_text(_plant_of(4 * MAX_STATES))
    limit.write_text(_plant_of(MAX_STATES))
    done = ncs("sim", big, timeout=30, check=False)  # 96 states: refused before any design work
    assert done.returncode == 2, done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert "plant.A = " in line and f"at most {MAX_STATES} states (got {4 * MAX_STATES})" in line
    assert len(line) < 400  # the matrix is not quoted whole
    ran = json.loads(ncs("sim", limit, "--json", timeout=150).stdout)
    assert len(ran["states"]) == MAX_STATES and _plant_check(ran)["ok"]


def test_a_runaway_plant_is_diverged_with_its_tick_and_state_in_sim_and_analyze(tmp_path: Path) -> None:
    path = tmp_path / "broken.mcap"
    done = ncs("sim", PENDULUM, *BROKEN, "--json", "--record", path, check=False)
    assert done.returncode == 3, done.stderr
    check = _plant_check(json.loads(done.stdout))
    assert not check["ok"] and check["detail"].startswith("diverged at tick ")
    assert check["detail"] in done.stderr and "exit 3" in done.stderr  # the tick and the state, on stderr
    analyzed = ncs("analyze", path, "--json", check=False)
    assert analyzed.returncode == 3
    assert _plant_check(json.loads(analyzed.stdout)["summary"]) == check


def test_a_declared_state_bound_is_held_alike_by_sim_and_up() -> None:
    args = ("--set", "plant.state_bound=0.2", "--set", "duration=5", "--json")
    done = ncs("sim", SCALAR, *args, check=False)
    assert done.returncode == 3, done.stderr
    check = _plant_check(json.loads(done.stdout))
    assert "x1 = " in check["detail"] and "beyond |x| <= 0.2 (plant.state_bound)" in check["detail"]
    with started(up_args(new_run_id("diverged"), *args, scenario=SCALAR)) as proc:
        out, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    assert _plant_check(json.loads(out)) == check and check["detail"] in err


@pytest.mark.parametrize("name", SINGLE_LOOP_SCENARIOS)
def test_every_shipped_scenario_stays_within_its_design_bound_under_the_worst_disturbance(name: str) -> None:
    """Without the margin: the bound is a bound, not just a loose alarm."""
    sc = load(name, 'plant.disturbance.kind="worst"', 'channel.delay="max"')
    from ncs.plants.model import design_for

    monitor = Monitor(design_for(sc))
    summary = sim(name, 'plant.disturbance.kind="worst"', 'channel.delay="max"')
    largest = max(s["max_abs"] for s in summary["states"])
    bound = monitor.state_bound
    assert largest <= bound.at(summary["duration"]) / state_bound.MARGIN, (largest, bound)
    assert _plant_check(summary)["ok"]


def test_a_state_that_is_not_finite_is_divergence_at_its_tick() -> None:
    from ncs.plants.model import design_for

    design = design_for(load("scalar.toml"))
    monitor = Monitor(design)
    quiet = {"sensor": SensorFrame((), (0.0,), ()), "controller": ControllerFrame((0.0,), (), (0.0,))}
    for tick, x in enumerate([0.1, 0.2, math.nan, 0.1]):
        monitor.observe(tick, {"plant": PlantFrame((x,), (0.0,)), **quiet})
    assert monitor.diverged is not None and monitor.diverged.tick == 2 and monitor.diverged_ticks == 1
