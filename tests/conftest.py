"""The fixtures the tests share; the helpers they import are in support.py."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from ncs import plugins, scenario
from ncs.record.mcap import Recorder
from ncs.runtime.local import simulate
from ncs.scheme import design

from support import PENDULUM


@pytest.fixture(autouse=True)
def _no_plugin_allowed(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every test starts with no plug-in allowed, and what one allows (ncs.load(..., plugins=),
    --allow-plugin in this process) ends with it: the allowance lives in the environment."""
    monkeypatch.delenv(plugins.ENV, raising=False)


@pytest.fixture(scope="session")
def pendulum_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], Path]:
    """The pendulum scenario simulated once with a recorder: (summary the run printed, its MCAP)."""
    sc, text = scenario.load(PENDULUM, ["duration=10"])
    path = tmp_path_factory.mktemp("rec") / "pendulum.mcap"
    d = design.build(sc)
    with Recorder(path, d, text) as rec:
        result = simulate(d, [rec.observe], rec.violation)
    return result.summary.to_dict(), path
