"""Shared helpers: load a shipped scenario with overrides, run it in one process."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from ncs import scenario
from ncs.run import simulate

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


def load(name: str, *overrides: str) -> scenario.Scenario:
    sc, _ = scenario.load(SCENARIOS / name, list(overrides))
    return sc


def sim(name: str, *overrides: str) -> dict[str, Any]:
    return simulate(load(name, *overrides)).summary


@pytest.fixture
def root() -> Path:
    return ROOT
