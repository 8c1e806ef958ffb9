"""A real `ncs sim --record` process stopped mid-run by SIGTERM, SIGINT or SIGKILL; `ncs analyze` reads each file."""

from __future__ import annotations

import json
import signal
import subprocess
from pathlib import Path

import pytest

from ncs.errors import INCOMPLETE
from ncs.record import mcap as record

from support import PENDULUM, ROOT, ncs, ncs_command, wait_for

pytestmark = pytest.mark.timeout(120)


def _start_long_recording(path: Path) -> subprocess.Popen[str]:
    # 2000 s of run time: minutes of wall time, far longer than the test waits
    return subprocess.Popen(ncs_command("sim", PENDULUM, "--set", "duration=2000", "--record", path), cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_chunks(proc: subprocess.Popen[str], path: Path, size: int = 200_000) -> None:
    """Until the file holds a few chunks (so the kill lands mid-run); the recording must go on meanwhile."""
    grown = wait_for(lambda: proc.poll() is not None or (path.exists() and path.stat().st_size > size), 60)
    assert proc.poll() is None, f"the recording process ended early: {proc.communicate()[1]}"
    assert grown, "the recording did not grow"


def _whole_ticks(path: Path, copy: Path) -> int:
    """The whole ticks a reader gets from the file as it is now (read from a copy: it may be growing)."""
    copy.write_bytes(path.read_bytes())
    rec, ticks = record.read(copy)
    for _ in ticks:
        pass
    return rec.ticks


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
    done = ncs("analyze", path, "--json", check=False)
    assert done.returncode == INCOMPLETE and "less than the whole run" in done.stderr, done.stderr
    result = json.loads(done.stdout)
    f = result["file"]
    assert f["cut"] is False and f["partial"] is False and f["complete"] is False and f["end"]["complete"] is False
    assert f["end"]["reason"] == f"stopped by {sig.name} at tick {f['ticks']}"
    assert "run stopped early" in f["note"]
    assert result["summary"]["ticks"] == f["ticks"] > 0


def test_a_killed_run_is_read_up_to_the_damage_and_called_cut(tmp_path):
    path = tmp_path / "run.mcap"
    proc = _start_long_recording(path)
    try:
        _wait_for_chunks(proc, path)
        # the file grows chunk by chunk while the run goes on (a chunk closes every 0.5 s of run
        # time, test_record), not only at its end: a later look reads more whole ticks
        first = _whole_ticks(path, tmp_path / "first.mcap")
        on_disk = first

        def grew() -> bool:
            nonlocal on_disk
            on_disk = _whole_ticks(path, tmp_path / "later.mcap")
            return on_disk > first or proc.poll() is not None

        grown = wait_for(grew, 60)
        assert proc.poll() is None, f"the recording process ended early: {proc.communicate()[1]}"
        assert grown, "no more whole ticks were written while the run went on"
        proc.kill()
        proc.wait(timeout=30)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    done = ncs("analyze", path, "--json", check=False)
    assert done.returncode == INCOMPLETE, done.stderr
    f = json.loads(done.stdout)["file"]
    assert f["cut"] is True and f["complete"] is False and f["end"] is None
    assert f["note"].startswith("file cut")
    assert f["ticks"] >= on_disk > first > 0, "the kill loses nothing the run had written through"
    assert "file cut" in ncs("analyze", path, check=False).stdout
