"""docs/scenario-keys.md is what tools/scenario_keys.py makes of the models in ncs/scenario.py: every
key of every shipped scenario is in it, and its rules are the messages ncs gives."""

from __future__ import annotations

import importlib.util
import re
import tomllib
from typing import Any

import pytest

from ncs.errors import ScenarioError
from ncs.scenario import from_dict

from support import PENDULUM, ROOT, SCENARIOS, load


def _tool() -> Any:
    spec = importlib.util.spec_from_file_location("scenario_keys", ROOT / "tools" / "scenario_keys.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


REFERENCE = (ROOT / "docs" / "scenario-keys.md").read_text()


def _keys(table: dict[str, Any], prefix: str = "") -> set[str]:
    found = set()
    for key, value in table.items():
        found.add(prefix + key)
        if isinstance(value, dict) and key != "start":  # plant.fmu.start's keys are the FMU's own names
            found |= _keys(value, f"{prefix}{key}.")
    return found


def test_the_reference_is_what_the_models_give():
    assert REFERENCE == _tool().reference(), "run python tools/scenario_keys.py and commit docs/scenario-keys.md"


def test_every_key_of_every_shipped_scenario_is_in_the_reference():
    documented = set(re.findall(r"^\| `([\w.]+)` \|", REFERENCE, flags=re.M))
    for path in sorted(SCENARIOS.glob("*.toml")):
        missing = _keys(tomllib.loads(path.read_text())) - documented
        assert not missing, f"{path.name}: {sorted(missing)} not in docs/scenario-keys.md"


def test_the_reference_says_what_a_left_out_disturbance_means():
    """Leaving out [plant.disturbance] gives M = 0; the reference says so, and it is so."""
    assert "no disturbance at all" in REFERENCE and "M = 0" in REFERENCE
    data = tomllib.loads(PENDULUM.read_text())
    assert data["plant"].pop("disturbance")["bound"] > 0
    assert from_dict(data).plant.disturbance.bound == 0


@pytest.mark.parametrize(("assignment", "key"), [
    ("scheme.rho0=1.2", "scheme.rho0"), ("channel.gamma=-1", "channel.gamma"),
    ("plant.disturbance.bound=-1", "plant.disturbance.bound"), ("scheme.packet=0", "scheme.packet"),
])
def test_a_rule_in_the_reference_is_the_message_ncs_gives(assignment, key):
    """A key with several rules lists them joined by '; ': a bad value gives the first it breaks."""
    row = next(line for line in REFERENCE.splitlines() if line.startswith(f"| `{key}` |"))
    rules = row.rstrip(" |").rsplit(" | ", 1)[1].replace("\\|", "|").split("; ")
    with pytest.raises(ScenarioError) as refused:
        load("pendulum.toml", assignment)
    message = str(refused.value)
    assert f"{key} = " in message and message.endswith(rules[0]), (message, rules)
