"""`ncs sweep` when points fail or the sweep is stopped: a failed point is a row with its error,
and Ctrl-C leaves a partial table, finished recordings and exit 130 (inline, with a pool, on a LocalCluster);
Ctrl-C in `ncs.sweep` or `ncs.compare` returns the partial result with the rows already done."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from support import ENDLESS, ROOT, kill_group, ncs, wait_for


@pytest.mark.timeout(120)
def test_a_point_that_fails_is_a_row_with_its_error(tmp_path: Path) -> None:
    # gamma = 10 passes validation, but no packet size meets eq. efkfek!!!45hgree there
    done = ncs("sweep", "pendulum", "--set", "channel.gamma=0.05:10:2", "--set", "duration=1", "--out",
               str(tmp_path), "--json", check=False)
    assert done.returncode == 1, done.stderr
    assert "1 of 2 runs failed" in done.stderr
    rows = json.loads((tmp_path / "sweep.json").read_text())["rows"]
    assert [r["channel.gamma"] for r in rows] == [0.05, 10.0]
    assert rows[0]["digest"] and not rows[0]["error"]
    assert "no finite packet size" in rows[1]["error"]
    assert "no finite packet size" in (tmp_path / "sweep.csv").read_text()


@pytest.mark.timeout(180)
@pytest.mark.parametrize("where", [("-j", "1"), ("-j", "2"), ("--cluster", "local:2")])
def test_ctrl_c_writes_a_partial_table_and_finishes_the_recordings(tmp_path: Path, where: tuple[str, str]) -> None:
    command = [sys.executable, "-m", "ncs", "sweep", "pendulum", "--set", "channel.gamma=0.02:0.1:2", "--seeds", "2",
               *ENDLESS, "--out", str(tmp_path), *where]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, cwd=ROOT)
    try:
        runs = tmp_path / "runs"
        assert wait_for(lambda: runs.exists() and len(list(runs.iterdir())) >= (1 if where[1] == "1" else 2), 90, step=0.1)
        os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole group
        _, stderr = proc.communicate(timeout=90)
    finally:
        kill_group(proc)  # type: ignore[arg-type]
    assert proc.returncode == 130, stderr
    assert "partial" in stderr
    table = json.loads((tmp_path / "sweep.json").read_text())
    assert table["partial"] and len(table["rows"]) + table["not_run"] == 4
    assert table["rows"] and all("stopped" in r["error"] for r in table["rows"])
    for mcap in runs.iterdir():
        with open(mcap, "rb") as f:
            reader = make_reader(f)
            assert reader.get_summary() is not None  # a footer and summary: the file was finished
            assert sum(1 for _ in reader.iter_messages()) > 0


ENDLESS_DURATION = float(ENDLESS[1].partition("=")[2])
# a child Python running one sweep of two points, the first done in 0.1 s, the second endless (or a
# comparison of endless runs), that prints what it returned
INTERRUPTED_STUDY = """
import json, sys
import ncs
sc, endless = ncs.load("pendulum"), float(sys.argv[3])
if sys.argv[1] == "sweep":
    r = ncs.sweep(sc, {"duration": [0.1, endless]}, record=sys.argv[2])
    print(json.dumps({"partial": r.partial, "not_run": r.not_run, "rows": r.rows}, default=str))
else:
    r = ncs.compare(sc, {"duration": [endless]}, record=sys.argv[2])
    print(json.dumps({"partial": r.partial, "rows": r.runs}, default=str))
"""


@pytest.mark.timeout(180)
@pytest.mark.parametrize("study", ["sweep", "compare"])
def test_ctrl_c_in_python_returns_the_rows_already_done(tmp_path: Path, study: str) -> None:
    command = [sys.executable, "-c", INTERRUPTED_STUDY, study, str(tmp_path), str(ENDLESS_DURATION)]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            cwd=ROOT)
    try:
        # the endless run has started once its recording exists (the sweep's first, finished, is the other file)
        started = (lambda: any("duration4e+06" in p.name for p in tmp_path.iterdir())) if study == "sweep" \
            else (lambda: any(tmp_path.iterdir()))
        assert wait_for(started, 90, step=0.1)
        os.kill(proc.pid, signal.SIGINT)  # a notebook's interrupt: the kernel's process alone
        stdout, stderr = proc.communicate(timeout=90)
    finally:
        kill_group(proc)  # type: ignore[arg-type]
    assert proc.returncode == 0, stderr
    result = json.loads(stdout)
    assert result["partial"], result
    rows = result["rows"]
    if study == "sweep":
        done, cut = rows
        assert result["not_run"] == 0 and done["duration"] == 0.1 and done["digest"] and not done["error"]
        assert "stopped" in cut["error"]
    else:
        assert rows and "stopped" in rows[0]["error"]
    for mcap in tmp_path.iterdir():
        with open(mcap, "rb") as f:
            assert make_reader(f).get_summary() is not None  # finished, the run cut short too
