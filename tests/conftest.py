"""Shared helpers: load and run shipped scenarios, a recorded pendulum run, `python -m ncs` as a user would."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from ncs import scenario
from ncs.plants.model import design_for
from ncs.runtime.local import simulate

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
PENDULUM = SCENARIOS / "pendulum.toml"
# The pendulum broken by a wide margin: 1 bit per packet where eq. efkfek!!!45hgree asks for 6,
# the disturbance that pushes the unstable mode hardest, every packet delayed by gamma. z runs
# away: in 5 s |z(t_c+)|/(rho0 J) passes 1e10 at every reception, so no last-bit roundoff (another
# BLAS kernel, another machine) can bring a guarantee back; `--set` arguments of the ncs command.
BROKEN = ("--set", "scheme.packet=1", "--set", 'plant.disturbance.kind="worst"', "--set", 'channel.delay="max"')


def load(name: str, *overrides: str) -> scenario.Scenario:
    sc, _ = scenario.load(SCENARIOS / name, list(overrides))
    return sc


def sim(name: str, *overrides: str) -> dict[str, Any]:
    return simulate(design_for(load(name, *overrides))).summary


def ncs(*args: str, timeout: float = 120, check: bool = True) -> subprocess.CompletedProcess[str]:
    """`python -m ncs ARGS` in a child process, bounded by `timeout`."""
    done = subprocess.run(check=False, args=[sys.executable, "-m", "ncs", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)
    if check and done.returncode != 0:
        raise AssertionError(f"ncs {' '.join(args)} exited {done.returncode}:\n{done.stderr}")
    return done


@pytest.fixture
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def pendulum_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], Path]:
    """The pendulum scenario simulated once with a recorder: (summary the run printed, its MCAP)."""
    from ncs.record.mcap import Recorder
    from ncs.scheme import design

    sc, text = scenario.load(PENDULUM, ["duration=10"])
    path = tmp_path_factory.mktemp("rec") / "pendulum.mcap"
    d = design.build(sc)
    with Recorder(path, d, text) as rec:
        result = simulate(d, [rec.observe])
    return result.summary, path
