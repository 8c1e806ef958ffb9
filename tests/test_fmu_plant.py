"""The nonlinear cart-pendulum FMU against the paper's linear model, and closed loop over the channel."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ncs import scenario
from ncs.plants.fmu import FmuCallError, FmuPlant
from ncs.plants.linear import LinearPlant
from ncs.plants.model import linear_model
from ncs.scheme import design

from support import SCENARIOS, ncs, ncs_json

# Appendix A, sysconpendulum, as printed
PAPER_A = [[0, 1, 0, 0], [0, -0.1818, 2.6730, 0], [0, 0, 0, 1], [0, -0.4545, 31.18, 0]]
PAPER_B = [[0], [1.818], [0], [4.545]]


def _agree_to_3_significant_digits(values: list[list[float]], printed: list[list[float]]) -> bool:
    """|v - p| within half a unit of p's third significant digit, element by element (0 must be 0)."""
    def close(v: float, p: float) -> bool:
        return v == p if p == 0 else abs(v - p) <= 0.5 * 10 ** (math.floor(math.log10(abs(p))) - 2)

    return all(close(v, p) for row, prow in zip(values, printed) for v, p in zip(row, prow))


def test_linearization_reproduces_the_papers_A_and_B() -> None:
    sc, _ = scenario.load(SCENARIOS / "fmu-pendulum.toml")  # no A, B given: linearized from the FMU
    A, B = linear_model(sc)
    assert _agree_to_3_significant_digits(A, PAPER_A), A
    assert _agree_to_3_significant_digits(B, PAPER_B), B
    # and the exact Jacobian of the printed equations (p = I (m1 + m2) + m1 m2 l^2 = 0.0132):
    p = 0.006 * 0.7 + 0.2 * 0.5 * 0.09
    exact_A = [[0, 1, 0, 0], [0, -0.024 * 0.1 / p, 0.04 * 9.8 * 0.09 / p, 0],
               [0, 0, 0, 1], [0, -0.06 * 0.1 / p, 0.06 * 9.8 * 0.7 / p, 0]]
    np.testing.assert_allclose(A, exact_A, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(B, [[0], [0.024 / p], [0], [0.06 / p]], rtol=1e-7, atol=1e-9)


def _open_loop(phi0: float, ticks: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """States over `ticks` ticks (0.5 s) from angle phi0 with u = 0, w = 0: (FMU, native linear plant)."""
    start = [f"plant.x0=[0, 0, {phi0}, 0]", f"plant.xhat0=[0, 0, {phi0}, 0]"]
    fmu_sc, _ = scenario.load(SCENARIOS / "fmu-pendulum.toml", start)
    lin_sc, _ = scenario.load(SCENARIOS / "pendulum.toml", start)  # the paper's printed A, B
    fmu = FmuPlant.from_scenario(fmu_sc.plant, fmu_sc.dt)
    native = LinearPlant(design.build(lin_sc).model, lin_sc.plant.x0)
    u, w = (0.0,), (0.0,) * 4
    try:
        xs_fmu = [fmu.reset()] + [fmu.advance(u, w) for _ in range(ticks)]
    finally:
        fmu.close()
    xs_lin = [native.reset()] + [native.advance(u, w) for _ in range(ticks)]
    return np.array(xs_fmu), np.array(xs_lin)


def test_open_loop_small_angle_tracks_the_linear_plant() -> None:
    fmu, lin = _open_loop(phi0=0.001)
    # tolerance: every state within 0.1 % of its largest value over the 0.5 s (measured ~1e-4,
    # mostly the printed A's rounding); phi grows eightfold meanwhile, so this is not trivial
    assert abs(lin[-1, 2]) > 8 * 0.001
    error = np.max(np.abs(fmu - lin), axis=0) / np.max(np.abs(lin), axis=0)
    assert np.all(error < 1e-3), error


def test_open_loop_large_angle_departs_as_a_pendulum_should() -> None:
    fmu, lin = _open_loop(phi0=0.3)
    phi_fmu, phi_lin = fmu[-1, 2], lin[-1, 2]
    # sin(phi) < phi: the real pendulum falls more slowly than its linearization says
    assert 0 < phi_fmu < 0.9 * phi_lin


@pytest.mark.parametrize("gamma", [0.01, 0.05])
def test_nonlinear_pendulum_stays_upright_over_the_channel(gamma: float) -> None:
    s = ncs_json("sim", SCENARIOS / "fmu-pendulum.toml", "--set", f"channel.gamma={gamma}")
    states = {x["name"]: x for x in s["states"]}
    assert states["phi"]["max_abs"] < 0.05 and abs(states["phi"]["final"]) < 0.02  # rad: upright
    assert s["ok"], [c for c in s["checks"] if not c["ok"]]
    assert s["packets"] > 0 and s["R_s"] > 0


def test_sim_prints_R_s_for_the_fmu_plant() -> None:
    result = ncs("sim", SCENARIOS / "fmu-pendulum.toml")
    assert "R_s" in result.stdout and "guarantees: all hold" in result.stdout


def test_second_fmu_runs_with_only_the_scenario_changed() -> None:
    s = ncs_json("sim", SCENARIOS / "fmu-maglev.toml")
    states = {x["name"]: x for x in s["states"]}
    assert set(states) == {"gap", "speed"}
    assert states["gap"]["max_abs"] < 0.003 and abs(states["gap"]["final"]) < 0.001  # m from 5 cm: levitating
    assert s["ok"] and s["packets"] > 0


def test_a_failing_step_reports_the_fmus_own_message() -> None:
    # 5 cm up from the operating point puts the ball at the magnet: the FMU's doStep refuses
    sc, _ = scenario.load(SCENARIOS / "fmu-maglev.toml", ["plant.x0=[-0.0495, 0]", "plant.xhat0=[-0.0495, 0]"])
    plant = FmuPlant.from_scenario(sc.plant, sc.dt)
    try:
        plant.reset()
        with pytest.raises(FmuCallError, match=r"fmus/maglev: fmi2DoStep returned error; the FMU logged: .*"
                                               r"the ball reached the magnet"):
            for _ in range(100):
                plant.advance((0.0,), (0.0, 0.0))
    finally:
        plant.close()
