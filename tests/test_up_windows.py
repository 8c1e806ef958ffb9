"""`ncs up` in windows: the promises it rests on hold, its trace is `ncs sim`'s, and a broken one fails loudly."""

from __future__ import annotations

import itertools
import json
import os

import pytest

from ncs import scenario
from ncs.plants.model import design_for
from ncs.roles.dataflow import INPUTS, ORDER
from ncs.roles.frames import SensorFrame
from ncs.roles.promises import BLOCKED, WINDOW_MAX, PromiseBroken, SensorPromises, windows_off_reason
from ncs.roles.sensor import SensorRole
from ncs.runtime.local import simulate
from ncs.runtime.roster import make_role

from support import LINEAR_SCENARIOS, SCENARIOS, leftovers, new_run_id, started, up_args, wait_for

LINEAR = LINEAR_SCENARIOS
DELAYS = ["uniform", "max"]
DISTURBANCES = ["uniform", "worst"]


def _sets(seed: int, delay: str, disturbance: str, duration: float) -> list[str]:
    return [f"duration={duration}", f"seed={seed}", f'channel.delay="{delay}"',
            f'plant.disturbance.kind="{disturbance}"']


def _promising(name: str, sets: list[str]) -> tuple[list[tuple[int, ...]], list[SensorFrame]]:
    """Run the roles in this process as `ncs sim` does, with the sensor's promises made after
    every tick and checked on every later one; each tick's promise and sensor frame."""
    sc, _ = scenario.load(SCENARIOS / name, sets)
    design = design_for(sc)
    roles = {n: make_role(n, design) for n in ORDER}
    sensor = roles["sensor"]
    assert isinstance(sensor, SensorRole)
    promises = SensorPromises(design, sensor)
    last: dict[str, object] = {}
    made, frames = [], []
    for k in range(sc.ticks):
        for n in ORDER:
            last[n] = roles[n].step(k, {src: None if k < lag else last[src] for src, lag in INPUTS[n].items()})
        frame = last["sensor"]
        assert isinstance(frame, SensorFrame)
        promises.check(k, frame)
        made.append(promises.promise(k))
        frames.append(frame)
    return made, frames


def _promised_ticks(name: str, sets: list[str]) -> list[int]:
    """How far ahead each tick's promise reached (its nearest free mode's; 0 when all are blocked)."""
    ahead = []
    for k, promise in enumerate(_promising(name, sets)[0]):
        free = [q for q in promise if q != BLOCKED]
        ahead.append(min(free) - k if free else 0)
    return ahead


@pytest.mark.parametrize("disturbance", [*DISTURBANCES, "adversarial"])  # adversarial: promised from the bound
@pytest.mark.parametrize("delay", DELAYS)
@pytest.mark.parametrize("name", LINEAR)
def test_every_promise_holds_on_every_shipped_scenario(name: str, delay: str, disturbance: str) -> None:
    for seed in (1, 2, 3):
        ahead = _promised_ticks(name, _sets(seed, delay, disturbance, 2.0))
        assert max(ahead) > 2  # the trigger promises more than the 2 ticks of the edges' lookaheads


@pytest.mark.parametrize("name", LINEAR)
def test_a_replayed_disturbance_promises_through_the_tick_before_the_next_packet(name: str) -> None:
    """The open-loop disturbance is replayed (ncs.roles.promises.Replay): a free event-triggered
    mode's promise reaches the tick before its next packet (or WINDOW_MAX, or the run's end) at all
    but the few ticks where |z| comes within the roundoff slack of J without reaching it."""
    sc, _ = scenario.load(SCENARIOS / name, ["duration=10"])
    made, frames = _promising(name, ["duration=10"])
    design = design_for(sc)
    exact_reach = total = 0
    for cm in design.channel_modes:
        if not cm.event_triggered:
            continue
        sent = [k for k, f in enumerate(frames) if any(p.slot == cm.slot for p in f.packets)]
        for k, promise in enumerate(made):
            if promise[cm.slot] == BLOCKED:
                continue
            after = next((t for t in sent if t > k), len(frames))
            assert promise[cm.slot] < after, (cm.slot, k)  # sound: no packet on a promised tick
            exact_reach += promise[cm.slot] == min(after - 1, k + WINDOW_MAX, len(frames) - 1)
            total += 1
    assert total > 0 and exact_reach >= 0.99 * total, (exact_reach, total)


def test_a_replay_that_differs_from_the_plants_stream_fails_naming_the_tick() -> None:
    """The promises' replay of w is checked against the plant's own w every tick: a sensor whose
    replay is seeded apart from the plant (a stand-in for any divergence) stops at tick 0."""
    sc, _ = scenario.load(SCENARIOS / "pendulum.toml")
    design, other = design_for(sc), design_for(scenario.load(SCENARIOS / "pendulum.toml", ["seed=2"])[0])
    roles = {n: make_role(n, design) for n in ORDER}
    sensor = roles["sensor"]
    assert isinstance(sensor, SensorRole)
    promises = SensorPromises(other, sensor)
    last: dict[str, object] = {}
    for n in ORDER:
        last[n] = roles[n].step(0, {src: None if lag else last[src] for src, lag in INPUTS[n].items()})
    with pytest.raises(PromiseBroken, match="plant's w of tick 0"):
        promises.check(0, last["sensor"])  # type: ignore[arg-type]  # the sensor's frame


def test_a_constant_disturbance_promises_from_its_own_vector() -> None:
    sets = ["duration=2", 'plant.disturbance.kind="constant"']
    from_bound = _promised_ticks("pendulum.toml", sets)
    from_vector = _promised_ticks("pendulum.toml", [*sets, "plant.disturbance.value=[0, 0, 0, 0.01]"])
    assert sum(from_vector) > sum(from_bound)


def test_fmu_plants_run_without_windows_unless_a_bound_is_declared() -> None:
    fmu, _ = scenario.load(SCENARIOS / "fmu-pendulum.toml")
    assert "model_error_bound" in (windows_off_reason(design_for(fmu)) or "")
    declared, _ = scenario.load(SCENARIOS / "fmu-pendulum.toml", ["plant.fmu.model_error_bound=1e-3"])
    assert windows_off_reason(design_for(declared)) is None


def _up(name: str, sets: list[str], timeout: float = 90) -> tuple[int, str, str]:
    run_id = new_run_id("win")
    args = up_args(run_id, "--json", *[a for s in sets for a in ("--set", s)], scenario=SCENARIOS / name)
    with started(args) as proc:
        out, err = proc.communicate(timeout=timeout)
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)
    return proc.returncode, out, err


def _assert_up_equals_sim(name: str, sets: list[str]) -> None:
    sc, _ = scenario.load(SCENARIOS / name, sets)
    expected = simulate(design_for(sc)).summary.to_dict()
    code, out, err = _up(name, sets)
    assert code in (0, 3), err  # 3: a guarantee broke, in both runs alike (compared below)
    got = json.loads(out)
    assert (got["digest"], got["packets"], got["checks"]) == (expected["digest"], expected["packets"], expected["checks"])


# CI-sized: one seed and one combination of delay and disturbance per scenario, turn about;
# NCS_FULL=1: every scenario x 3 seeds x both delay laws x both disturbances (72 runs of ncs up)
SAMPLE = [(name, 1 + i % 3, DELAYS[i % 2], DISTURBANCES[(i // 2) % 2]) for i, name in enumerate(LINEAR)]
EVERY = list(itertools.product(LINEAR, (1, 2, 3), DELAYS, DISTURBANCES))


@pytest.mark.timeout(120)
@pytest.mark.parametrize(("name", "seed", "delay", "disturbance"), EVERY if os.environ.get("NCS_FULL") else SAMPLE)
def test_up_in_windows_prints_the_digest_of_sim(name: str, seed: int, delay: str, disturbance: str) -> None:
    _assert_up_equals_sim(name, _sets(seed, delay, disturbance, 3.0))


@pytest.mark.timeout(120)
def test_the_fmu_pendulum_without_windows_prints_the_digest_of_sim() -> None:
    _assert_up_equals_sim("fmu-pendulum.toml", ["duration=3"])


@pytest.mark.timeout(120)
def test_an_fmu_beyond_its_declared_bound_fails_the_run_naming_the_promise_and_tick() -> None:
    # no disturbance: each tick's move of z beyond e^(lambda dt) z is the nonlinear model's alone,
    # far above 1e-12 (the linearization alone differs from the FMU in the fourth digit)
    code, _, err = _up("fmu-pendulum.toml", ["duration=3", "plant.fmu.model_error_bound=1e-12",
                                             'plant.disturbance.kind="none"'])
    assert code == 1, err
    assert "promises on channel mode 0" in err and "broken at tick" in err, err
    assert "plant.fmu.model_error_bound" in err, err

