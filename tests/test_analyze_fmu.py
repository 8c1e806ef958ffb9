"""`ncs analyze` needs nothing but the file: an FMU run's recording is analyzed with an empty FMU
cache, and no FMU is built or loaded (the recording carries the model its design was made for)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from support import ROOT, SCENARIOS, ncs

PROBE = """
import json, sys
from ncs.record.analysis import analyze
a = analyze(sys.argv[1])
print(json.dumps({"digest": a.summary.digest, "fmpy": "fmpy" in sys.modules,
                  "fmu": "ncs.plants.fmu" in sys.modules}))
"""


@pytest.mark.timeout(300)
def test_an_fmu_recording_is_analyzed_without_building_or_loading_the_fmu(tmp_path: Path) -> None:
    path = tmp_path / "fmu.mcap"
    run = ncs("sim", SCENARIOS / "fmu-pendulum.toml", "--json", "--set", "duration=1", "--record", path)
    empty = tmp_path / "empty-cache"
    empty.mkdir()
    env = {**os.environ, "NCS_FMU_CACHE": str(empty)}
    done = subprocess.run([sys.executable, "-c", PROBE, str(path)], capture_output=True, text=True, timeout=120,
                          cwd=ROOT, env=env, check=False)
    assert done.returncode == 0, done.stderr
    found = json.loads(done.stdout)
    assert found == {"digest": json.loads(run.stdout)["digest"], "fmpy": False, "fmu": False}
    assert list(empty.iterdir()) == [], "nothing was built"
