"""A real `ncs sim --record` process stopped mid-run by SIGTERM, SIGINT, SIGHUP or SIGKILL, and `ncs sim` and
`ncs up` recording onto a disk that fills; `ncs analyze` reads each file."""

from __future__ import annotations

import json
import os
import signal
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from ncs.errors import INCOMPLETE
from ncs.record import mcap as record

from support import ENDLESS, PENDULUM, ROOT, leftovers, ncs, ncs_command, new_run_id, wait_for

pytestmark = pytest.mark.timeout(120)


def _start_long_recording(path: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(ncs_command("sim", PENDULUM, *ENDLESS, "--record", path), cwd=ROOT,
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


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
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


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 300 kB file system of its own (tmpfs), which a recording of a few seconds fills; unmounted after."""
    disk = tmp_path / "disk"
    disk.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k,mode=0700", "tmpfs", str(disk)],
                          capture_output=True, text=True, check=False)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here (needs root): {done.stderr.strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", str(disk)], check=True)


@pytest.mark.parametrize("command", ["sim", "up"])
def test_a_full_disk_is_one_line_naming_the_file_and_the_partial_file_reads(small_disk: Path, command: str) -> None:
    path = small_disk / "run.mcap"
    own_run = ("--run-id", new_run_id("full")) if command == "up" else ()
    done = ncs(command, PENDULUM, "--set", "duration=60", "--record", path, *own_run, check=False, timeout=90)
    assert done.returncode == 1, done.stderr
    (line,) = [x for x in done.stderr.splitlines() if x.startswith("error:")]
    assert f"{path}: cannot write the recording at tick " in line and "(No space left on device)" in line, done.stderr
    assert "Traceback" not in done.stderr and "FoxgloveError" not in done.stderr, done.stderr
    if own_run:
        assert not leftovers(own_run[1]), leftovers(own_run[1])
    analyzed = ncs("analyze", path, "--json", check=False)
    assert analyzed.returncode == INCOMPLETE, analyzed.stderr  # less than the whole run
    f = json.loads(analyzed.stdout)["file"]
    assert f["cut"] is True and f["ticks"] > 0, f


@pytest.mark.parametrize("command", ["sim", "up"])
def test_a_disk_full_before_the_first_byte_is_one_line_and_leaves_no_file(small_disk: Path, command: str) -> None:
    fd = os.open(small_disk / "filler", os.O_WRONLY | os.O_CREAT)  # unbuffered: no write is left for close
    try:
        while os.write(fd, b"\0" * 4096):  # the disk full before the run: not even the recording's header fits
            pass
    except OSError:
        pass
    finally:
        os.close(fd)
    path = small_disk / "run.mcap"
    own_run = ("--run-id", new_run_id("full0")) if command == "up" else ()
    done = ncs(command, PENDULUM, "--set", "duration=1", "--record", path, *own_run, check=False, timeout=90)
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr and "FoxgloveError" not in done.stderr, done.stderr
    (line,) = [x for x in done.stderr.splitlines() if x.startswith("error:")]
    assert f"{path}: cannot write the recording at tick 0 (No space left on device)" in line, done.stderr
    assert not path.exists()  # it held not even a tick: gone, so the next run may take the path
    if own_run:
        assert not leftovers(own_run[1]), leftovers(own_run[1])
