"""Shared helpers: scenario paths, a recorded pendulum run, running `python -m ncs` as a user would."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PENDULUM = ROOT / "scenarios" / "pendulum.toml"


def ncs(*args: str, timeout: float = 120, check: bool = True) -> subprocess.CompletedProcess[str]:
    """`python -m ncs ARGS` in a child process, bounded by `timeout`."""
    done = subprocess.run([sys.executable, "-m", "ncs", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)
    if check and done.returncode != 0:
        raise AssertionError(f"ncs {' '.join(args)} exited {done.returncode}:\n{done.stderr}")
    return done


@pytest.fixture(scope="session")
def pendulum_run(tmp_path_factory: pytest.TempPathFactory):
    """The pendulum scenario simulated once with a recorder: (summary the run printed, its MCAP)."""
    from ncs import design, scenario
    from ncs.record import Recorder
    from ncs.run import simulate

    sc, text = scenario.load(PENDULUM, ["duration=10"])
    path = tmp_path_factory.mktemp("rec") / "pendulum.mcap"
    with Recorder(path, design.build(sc), text) as rec:
        result = simulate(sc, [rec.observe])
    return result.summary, path
