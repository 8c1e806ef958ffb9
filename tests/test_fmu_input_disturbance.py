"""plant.fmu.w = "input": the disturbance enters through the FMU's control input (u_op + u + w),
its bound on the state derived through B, stated by `ncs theory`, and the guarantees hold under
the worst such disturbance on the nonlinear FMU pendulum (FMI 2.0 and 3.0), in `ncs sim` and in
`ncs up` alike."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ncs import scenario
from ncs.plants.fmu import FmuPlant
from ncs.plants.model import design_for
from ncs.scenario import ScenarioError

from support import SCENARIOS, leftovers, ncs, ncs_json, new_run_id, started, up_args, wait_for

THROUGH_U = ['plant.fmu.w="input"']


WORST = ("--set", 'plant.fmu.w="input"', "--set", "plant.disturbance.kind=worst")


def test_w_is_added_to_the_fmus_control_input() -> None:
    sc, _ = scenario.load(SCENARIOS / "fmu-pendulum.toml", THROUGH_U)
    plain, _ = scenario.load(SCENARIOS / "fmu-pendulum.toml")
    through, direct = FmuPlant.from_scenario(sc.plant, sc.dt), FmuPlant.from_scenario(plain.plant, plain.dt)
    try:
        through.reset(), direct.reset()
        for k in range(50):
            u, w = 0.1 * (k % 5 - 2), 0.15 * (-1) ** k
            assert through.advance((u,), (w,)) == direct.advance((u + w,), (0.0,) * 4)
    finally:
        through.close(), direct.close()


def test_theory_states_the_bound_derived_through_B() -> None:
    t = json.loads(ncs("theory", SCENARIOS / "fmu-pendulum.toml", "--json", "--set", 'plant.fmu.w="input"').stdout)
    design = design_for(scenario.load(SCENARIOS / "fmu-pendulum.toml", THROUGH_U)[0])
    B, M = np.array(design.B), 0.2
    assert t["disturbance_through_u"] == {"M": M, "state_bound": list(M * np.abs(B).sum(axis=1))}
    # each mode sees (P^-1 B w)_i, at most M sum_k |(P^-1 B)_ik|: far less than M sum_j |(P^-1)_ij| on the state
    (mode,) = t["modes"]
    row = np.array(design.channel_modes[0].row).real
    assert mode["M_true"] == pytest.approx(M * np.abs(row @ B).sum(), rel=1e-12)
    assert mode["M_true"] < M * np.abs(row).sum()
    text = ncs("theory", SCENARIOS / "fmu-pendulum.toml", "--set", 'plant.fmu.w="input"').stdout
    assert 'disturbance through u (plant.fmu.w = "input"): |w_k| <= M = 0.2 on each input, so ' \
           "|(B w)_j| <= M sum_k |B_jk| = [0, 0.3636, 0, 0.9091] on the state" in text


@pytest.mark.parametrize("name", ["fmu-pendulum.toml", "fmu3-pendulum.toml"])
def test_the_guarantees_hold_under_the_worst_disturbance_through_u(name: str) -> None:
    s = ncs_json("sim", SCENARIOS / name, *WORST)
    assert s["ok"], [c for c in s["checks"] if not c["ok"]]
    (mode,) = s["modes"]
    # the worst input corner drives |z| close to Lemma lem:uperboundz's bound, never past it: a
    # bound derived too loosely (or a disturbance that never reached the plant) would leave a gap
    assert 0.9 * mode["z_bound"] < mode["max_abs_z"] <= mode["z_bound"]
    states = {x["name"]: x for x in s["states"]}
    assert states["phi"]["max_abs"] < 0.05  # rad: upright


@pytest.mark.timeout(300)
def test_a_distributed_run_with_w_through_u_prints_the_digest_of_sim() -> None:
    args = ("--json", *WORST, "--set", "duration=3")
    sim = ncs_json("sim", SCENARIOS / "fmu3-pendulum.toml", *args[1:])
    run_id = new_run_id("w-input")
    with started(up_args(run_id, *args, scenario=SCENARIOS / "fmu3-pendulum.toml")) as up:
        out, err = up.communicate(timeout=240)
    assert up.returncode == 0, err
    assert wait_for(lambda: not leftovers(run_id), 5.0), leftovers(run_id)
    assert json.loads(out)["digest"] == sim["digest"] and sim["ok"]


def test_the_disturbance_keys_are_checked_against_the_inputs() -> None:
    four = r"plant.disturbance.value = \[0.1, 0.1, 0.1, 0.1\]: must have m = 1 elements, one per input"
    with pytest.raises(ScenarioError, match=four):
        scenario.load(SCENARIOS / "fmu-pendulum.toml", [*THROUGH_U, "plant.disturbance.kind=constant",
                                                        "plant.disturbance.value=[0.1, 0.1, 0.1, 0.1]"])
    with pytest.raises(ScenarioError, match=r'kind = "adversarial" pushes on the state; with plant.fmu.w = "input"'):
        scenario.load(SCENARIOS / "fmu-pendulum.toml", [*THROUGH_U, "plant.disturbance.kind=adversarial"])
    s = ncs_json("sim", SCENARIOS / "fmu-pendulum.toml", "--set", 'plant.fmu.w="input"', "--set",
                 "plant.disturbance.kind=constant", "--set", "plant.disturbance.value=[-0.2]")
    assert s["ok"]
