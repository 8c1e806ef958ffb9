"""Every rule a scenario can break gets one line naming the key and the rule; no traceback."""

from __future__ import annotations

import copy
import tomllib
from typing import Any

import pytest

from ncs import scenario
from ncs.errors import ScenarioError
from ncs.scheme import design

from support import SCENARIOS, ncs

BASE = tomllib.loads((SCENARIOS / "pendulum.toml").read_text())
COMPLEX = tomllib.loads((SCENARIOS / "complex.toml").read_text())


def edited(base: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    data = copy.deepcopy(base)
    *parents, last = path.split(".")
    target = data
    for p in parents:
        target = target.setdefault(p, {})
    target[last] = value
    return data


CASES = [  # (base, key, value, what the one-line error must contain)
    (BASE, "scheme.rho0", 1.2, "scheme.rho0 = 1.2: must satisfy 0 < rho0 < 1"),
    (BASE, "scheme.rho0", 0.0, "scheme.rho0 = 0.0: must satisfy 0 < rho0 < 1"),
    (BASE, "scheme.b", 1.0, "scheme.b = 1.0: must satisfy b > 1"),
    (BASE, "scheme.J", 0.01, "scheme.J = 0.01: must exceed M (e^(A gamma) - 1)/(A rho0)"),
    (BASE, "scheme.J", "big", "scheme.J = 'big': must be \"auto\""),
    (BASE, "channel.gamma", 0.001, "channel.gamma = 0.001: must satisfy gamma >= dt"),
    (BASE, "channel.gamma", 0.006, "channel.gamma = 0.006: with scheme.localize = true must satisfy gamma >= 2 dt"),
    (BASE, "scheme.rh0", 0.5, "scheme.rh0: unknown key (did you mean 'scheme.rho0'?)"),
    (BASE, "chanel", {"gamma": 0.1}, "chanel: unknown key (did you mean 'channel'?)"),
    (BASE, "plant.x0", [0, 0, 0], "plant.x0 = [0, 0, 0]: must have n = 4 elements"),
    (BASE, "plant.A", [[0, 1, 0], [0, 0, 1]], "plant.A = [[0, 1, 0], [0, 0, 1]]: must be a square n x n matrix"),
    (BASE, "controller.K", [[1, 2, 3]], "controller.K = [[1, 2, 3]]: must be m x n = 1 x 4"),
    (BASE, "controller.K", [[1, 2, 3, 4]], "controller.K: A - BK has an eigenvalue"),
    (BASE, "plant.disturbance.kind", "gaussian", 'plant.disturbance.kind = \'gaussian\': must be one of "none", "uniform"'),
    (BASE, "plant.disturbance.bound", -1, "plant.disturbance.bound = -1: must be a finite number >= 0"),
    (BASE, "scheme.packet", 0, "scheme.packet = 0: must be \"paper\""),
    (BASE, "dt", 0, "dt = 0: must be a finite number > 0"),
    (BASE, "channel.delay", "fixed", "channel.fixed = (not set): delay = \"fixed\" needs fixed"),
    (BASE, "record.mcap", "runs/{nme}.mcap", "record.mcap = 'runs/{nme}.mcap': unknown or malformed placeholder"),
    (BASE, "plant.xhat0", [0, 0, 0, 0.5], "plant.xhat0: the initial estimation error of mode 1 is |z(0)|"),
    ({"plant": {"A": [[1.0, 1.0], [0.0, 1.0]], "B": [[0.0], [1.0]], "x0": [0.0, 0.0]},
      "controller": {"K": [[6.0, 5.0]]}}, "name", "jordan", "plant.A: is not diagonalizable"),
    (COMPLEX, "scheme.phase_bits", 2, "scheme.phase_bits = 2: no packet size meets eq. (40)"),
]


def error_for(data: dict[str, Any]) -> str:
    with pytest.raises(ScenarioError) as info:
        design.build(scenario.from_dict(data, "test.toml"))
    return str(info.value)


@pytest.mark.parametrize("base,key,value,expected", CASES, ids=[f"{c[1]}={c[2]}" for c in CASES])
def test_bad_scenario_names_key_and_rule(base: dict[str, Any], key: str, value: Any, expected: str) -> None:
    message = error_for(edited(base, key, value))
    assert "Traceback" not in message and "\n" not in message
    assert expected in message, message


def test_cli_prints_one_line_and_exits_2() -> None:
    result = ncs("sim", SCENARIOS / "pendulum.toml", "--set", "scheme.rho0=1.5", check=False)
    assert result.returncode == 2
    assert result.stdout == ""
    assert result.stderr.strip().splitlines() == [
        f"error: {SCENARIOS / 'pendulum.toml'}: scheme.rho0 = 1.5: must satisfy 0 < rho0 < 1 "
        "(paper, eq. (14))"]


def test_cli_names_file_for_rules_checked_after_loading() -> None:
    result = ncs("theory", SCENARIOS / "pendulum.toml", "--set", "scheme.J=0.01", check=False)
    assert result.returncode == 2
    assert result.stderr.startswith(f"error: {SCENARIOS / 'pendulum.toml'}: scheme.J = 0.01: must exceed")


def test_missing_file_and_bad_toml(tmp_path: Any) -> None:
    with pytest.raises(ScenarioError, match="cannot read the scenario"):
        scenario.load(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        scenario.load(bad)


def test_bad_override_syntax() -> None:
    with pytest.raises(ScenarioError, match="expected KEY=VALUE"):
        scenario.load(SCENARIOS / "pendulum.toml", ["channel.gamma"])


def test_up_and_role_report_a_bad_scenario_like_sim() -> None:
    """One line naming the file and the key, exit 2: a user's mistake, not a failed run."""
    for command in (["up"], ["role", "plant", "--run-id", "t-bad"]):
        result = ncs(*command, SCENARIOS / "pendulum.toml", "--set", "scheme.J=0.01", check=False)
        assert result.returncode == 2, result.stderr
        assert result.stderr.startswith(f"error: {SCENARIOS / 'pendulum.toml'}: scheme.J = 0.01: must exceed")
