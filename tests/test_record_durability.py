"""A real `ncs sim --record` process stopped mid-run by SIGTERM, SIGINT or SIGKILL; `ncs analyze` reads each file."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest

from conftest import PENDULUM, ROOT, ncs

pytestmark = pytest.mark.timeout(120)


def _start_long_recording(path) -> subprocess.Popen[str]:
    # 2000 s of run time: minutes of wall time, far longer than the test waits
    return subprocess.Popen([sys.executable, "-m", "ncs", "sim", str(PENDULUM), "--set", "duration=2000",
                             "--record", str(path)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _wait_for_chunks(proc: subprocess.Popen[str], path, size: int = 200_000, limit: float = 60.0) -> None:
    """Until the file holds a few chunks (so the kill lands mid-run), bounded by `limit` seconds."""
    deadline = time.monotonic() + limit
    while not (path.exists() and path.stat().st_size > size):
        assert proc.poll() is None, f"the recording process ended early: {proc.communicate()[1]}"
        assert time.monotonic() < deadline, "the recording did not grow"
        time.sleep(0.05)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_terminated_run_finishes_its_file(tmp_path, sig):
    path = tmp_path / "run.mcap"
    proc = _start_long_recording(path)
    try:
        _wait_for_chunks(proc, path)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 128 + sig, err
    assert f"{sig.name}: stopped at tick" in err and "recording finished" in err
    result = json.loads(ncs("analyze", str(path), "--json").stdout)
    f = result["file"]
    assert f["cut"] is False and f["end"]["complete"] == "false"
    assert f["end"]["reason"] == f"stopped by {sig.name} at tick {f['ticks']}"
    assert "run stopped early" in f["note"]
    assert result["summary"]["ticks"] == f["ticks"] > 0


def test_a_killed_run_is_read_up_to_the_damage_and_called_cut(tmp_path):
    path = tmp_path / "run.mcap"
    proc = _start_long_recording(path)
    try:
        _wait_for_chunks(proc, path)
        time.sleep(0.5)
        killed_at = time.monotonic()
        proc.kill()
        proc.wait(timeout=30)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    done = ncs("analyze", str(path), "--json")
    f = json.loads(done.stdout)["file"]
    assert f["cut"] is True and f["end"] is None
    assert f["ticks"] > 0 and f["note"].startswith("file cut")
    assert "file cut" in ncs("analyze", str(path)).stdout
    # the last write before the kill was at most ~0.5 s earlier (chunks close every 0.5 s of run
    # and of wall time), so the kill lost under a second: the file's mtime says when that was
    age_at_kill = (time.time() - path.stat().st_mtime) - (time.monotonic() - killed_at)
    assert age_at_kill < 1.0
