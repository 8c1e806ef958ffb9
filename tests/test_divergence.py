"""Absurd designs are refused before they run, and a run whose plant runs away is caught: every
scalar of a scenario is bounded like a matrix entry, the plant's size is bounded, and a state
beyond the bound its design implies (or plant.state_bound), or not finite, is divergence: exit 3
with the tick and the state named, alike in `ncs sim`, `ncs up` and `ncs analyze`."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from ncs.numeric import exact
from ncs.roles.frames import ControllerFrame, PlantFrame, SensorFrame
from ncs.scenario import MAX_STATES
from ncs.scheme.no_return import point_of_no_return
from ncs.verdict.monitor import Monitor

from support import BROKEN, PENDULUM, SCENARIOS, SINGLE_LOOP_SCENARIOS, load, ncs, new_run_id, sim, started, up_args

pytestmark = pytest.mark.timeout(180)

SCALAR = SCENARIOS / "scalar.toml"
PLANT_CHECK = "plant: not diverged: no |z| past its point of no return, every state finite and within the state bound"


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
    """The bound is a bound, not just a loose alarm."""
    sc = load(name, 'plant.disturbance.kind="worst"', 'channel.delay="max"')
    from ncs.plants.model import design_for

    monitor = Monitor(design_for(sc))
    summary = sim(name, 'plant.disturbance.kind="worst"', 'channel.delay="max"')
    largest = max(s["max_abs"] for s in summary["states"])
    bound = monitor.state_bound
    assert largest <= bound.at(summary["duration"]), (largest, bound)
    assert _plant_check(summary)["ok"]


def test_a_state_that_is_not_finite_is_divergence_at_its_tick() -> None:
    from ncs.plants.model import design_for

    design = design_for(load("scalar.toml"))
    monitor = Monitor(design)
    quiet = {"sensor": SensorFrame((), (0.0,), ()), "controller": ControllerFrame((0.0,), (), (0.0,))}
    for tick, x in enumerate([0.1, 0.2, math.nan, 0.1]):
        monitor.observe(tick, {"plant": PlantFrame((x,), (0.0,)), **quiet})
    assert monitor.diverged is not None and monitor.diverged.tick == 2 and monitor.diverged_ticks == 1


def _scalar_no_return():  # type: ignore[no-untyped-def]
    """The scalar design with the paper's packet only (no recovery: the point of no return is the rule)."""
    from ncs.plants.model import design_for

    design = design_for(load("scalar.toml", "scheme.recovery=false"))
    cm = design.channel_modes[0]
    found = point_of_no_return(cm, design.dt, design.scenario.scheme.localize)
    assert found is not None
    return design, cm, found


def _observe(monitor: Monitor, tick: int, z: float, z_post: tuple[tuple[int, float], ...] = ()) -> None:
    monitor.observe(tick, {"plant": PlantFrame((0.1,), (0.0,)), "sensor": SensorFrame((), (z,), z_post),
                           "controller": ControllerFrame((0.0,), (), (0.0,))})


@pytest.mark.parametrize(("factor", "diverged"), [(0.97, False), (1.03, True)])
def test_a_reception_is_diverged_exactly_past_the_point_of_no_return(factor: float, diverged: bool) -> None:
    """|z(t_c+)| 3 % inside Z* is not divergence, 3 % outside is, at that reception's tick: the
    rule is Z*, not the state bound (the state stays at 0.1, far inside it)."""
    design, cm, found = _scalar_no_return()
    monitor = Monitor(design)
    _observe(monitor, 0, cm.J)
    _observe(monitor, 1, 0.0, ((0, factor * found.post),))
    _observe(monitor, 2, 0.0)
    assert (monitor.diverged is not None) == diverged
    if diverged:
        assert monitor.diverged is not None and monitor.diverged.tick == 1 and monitor.diverged_ticks == 2
        assert "point of no return" in monitor.diverged.beyond


@pytest.mark.parametrize(("factor", "diverged"), [(0.97, False), (1.03, True)])
def test_a_tick_is_diverged_past_the_point_of_no_return_and_the_largest_jump(factor: float, diverged: bool) -> None:
    design, _, found = _scalar_no_return()
    monitor = Monitor(design)
    _observe(monitor, 0, factor * found.tick)
    assert (monitor.diverged is not None) == diverged


@pytest.mark.parametrize(("factor", "returns"), [(0.97, True), (1.03, False)])
def test_the_point_of_no_return_is_exact_for_the_most_helpful_channel_and_disturbance(factor: float,
                                                                                      returns: bool) -> None:
    """The mode's own dynamics, tick by tick (z_{k+1} = e^{A dt} z_k + w (e^{A dt} - 1)/A), with
    w = -M_i sign z, a reception every second tick (delay of one tick, acknowledged the next) and
    the largest jump such a packet can make: from 3 % below Z* it comes back below J, from 3 %
    above it grows past 10 Z*."""
    design, cm, found = _scalar_no_return()
    e, flow = exact.exp(cm.A * design.dt), exact.expm1(cm.A * design.dt) / cm.A
    jump = cm.largest_jump(2 * design.dt)  # t_c - t_s <= 2 dt: one tick's delay, t_s located a tick early
    z = factor * found.post
    for tick in range(1, 100_000):
        z = e * z - cm.M_true * flow
        if tick % 2 == 0:
            z -= jump
        if z < cm.J or z > 10 * found.post:
            break
    assert (z < cm.J) == returns, z


def test_a_run_whose_every_packet_is_lost_is_diverged_by_its_point_of_no_return() -> None:
    """No reception ever comes: |z| grows as e^{A t} and passes Z* + J_max at a tick, before any
    state can leave the bound that |z| below it implies."""
    summary = sim("scalar.toml", "channel.loss=1", "duration=3", "scheme.recovery=false")
    check = _plant_check(summary)
    assert not check["ok"] and "mode 1 |z| = " in check["detail"], check["detail"]
    assert "beyond its point of no return" in check["detail"]


def test_past_the_point_of_no_return_a_mode_with_recovery_is_not_diverged() -> None:
    """A recovery packet removes any excess (ncs.scheme.recovery): |z(t_c+)| past Z* is a violation
    of eq. (14), not divergence."""
    from ncs.plants.model import design_for

    _, _, found = _scalar_no_return()
    monitor = Monitor(design_for(load("scalar.toml")))
    _observe(monitor, 0, 1.03 * found.tick, ((0, 1.03 * found.post),))
    assert monitor.diverged is None
