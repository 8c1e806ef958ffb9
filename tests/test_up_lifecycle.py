"""`ncs up` starting and ending badly: a role that never gets ready is named, the roles of a
launcher killed with SIGKILL end by themselves, and no exit path leaves the run's temporary
folder behind. Bounds are the waits' own timeouts, never a clock assertion."""

from __future__ import annotations

import ctypes
import json
import os
import random
import signal
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from ncs.files import TEMP_PREFIX
from ncs.record.mcap import RecordingError
from ncs.record.mcap import read as read_recording
from ncs.transport import zenoh as zt

from support import ENDLESS, ENDLESS_TICKS, Lines, leftovers, ncs, new_run_id, role_pid, started, up_args, wait_for, wait_started

PR_SET_CHILD_SUBREAPER = 36  # prctl(2)
ORPHANS_END = 10  # s for the roles of a killed launcher to notice and end (they check every heartbeat)


class _reaped:
    """A child of this process (an orphan it adopted as subreaper): whether it ended, and how
    (the exit code, or minus the signal that killed it)."""

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self.status: int | None = None

    def ended(self) -> bool:
        if self.status is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:  # not adopted: it ended before the launcher did, reaped by it
                self.status = 0
                return True
            if pid:
                self.status = os.waitstatus_to_exitcode(status)
        return self.status is not None


@contextmanager
def _subreaper() -> Iterator[None]:
    """The roles a killed launcher leaves are adopted by this process, as by a desktop's `systemd
    --user` (PR_SET_CHILD_SUBREAPER), rather than by the machine's init, which here may end
    orphans by itself and so hide whether they end on their own."""
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(PR_SET_CHILD_SUBREAPER, 1)
    try:
        yield
    finally:
        libc.prctl(PR_SET_CHILD_SUBREAPER, 0)


def _folders(pid: int) -> list[Path]:
    """The temporary folders of the launcher with this pid, wherever it may make them."""
    return [f for base in zt.temp_bases() for f in Path(base).glob(f"{TEMP_PREFIX}{pid}-*")]


def _holds_a_tick(path: Path) -> bool:
    """Whether the recording being written at `path` holds a whole tick yet (read up to its cut)."""
    try:
        _, ticks = read_recording(path)
        return next(ticks, None) is not None
    except (OSError, RecordingError):  # not there yet, or its metadata not all written
        return False


def _has_folder(proc: subprocess.Popen[str], err: Lines) -> str:
    """'' while the running launcher `proc` has its folder; else what it said and how it ended."""
    if _folders(proc.pid):
        return ""
    try:
        proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        return f"no folder of the running launcher in {zt.temp_bases()}\n{err.text()}"
    return f"the launcher ended ({proc.returncode}) before it was killed\n{err.text()}"


@pytest.mark.timeout(90)
def test_a_role_suspended_at_start_up_is_named_before_those_waiting_for_it() -> None:
    run_id = new_run_id("sigstop")
    with started(up_args(run_id, "--join-timeout", "20")) as proc:
        err = Lines(proc.stderr)
        assert wait_for(lambda: role_pid(run_id, "controller") is not None or err.has("started"), 30), err.text()
        pid = role_pid(run_id, "controller")
        assert pid is not None and not err.has("started"), err.text()
        os.kill(pid, signal.SIGSTOP)
        proc.wait(timeout=60)
        text = err.text()
        assert proc.returncode not in (0, None), text
        # the first part names who held the start up: the controller alone; the others wait for it
        # (channel and recorder link to it directly, so they cannot join either), named as waiting
        blamed = text.split("ncs up:", 1)[-1].split("\n")[0].split(";")[0]
        assert "controller" in blamed, text
        assert not any(other in blamed for other in ("plant", "sensor", "channel", "recorder")), text
        assert f"controller (pid {pid}, still running), its stderr:" in text  # what it said, below


@pytest.mark.timeout(120)
@pytest.mark.parametrize("when", ["importing", "start-up", "mid-run"])
def test_the_roles_of_a_killed_launcher_end_and_the_next_run_removes_its_folder(when: str) -> None:
    """A launcher ended by SIGKILL at any moment: as its first role is spawned (which is still
    starting its interpreter), at a random moment of the start, or of the run."""
    run_id = new_run_id(f"orphan-{when}")
    with _subreaper(), started(up_args(run_id, *ENDLESS)) as proc:
        err = Lines(proc.stderr)
        if when == "mid-run":
            wait_started(err, proc)
        else:
            first = "plant" if when == "importing" else "recorder"
            assert wait_for(lambda: role_pid(run_id, first) is not None, 30, step=0.001), err.text()
        if when != "importing":
            time.sleep(random.uniform(0, 2))  # not to wait for anything: the moment of the kill, at random
        missing = _has_folder(proc, err)
        assert not missing, missing
        roles = [int(line.split(":")[0]) for line in leftovers(run_id) if " role " in line]
        proc.send_signal(signal.SIGKILL)  # the launcher only: its roles are in the same group
        proc.wait()  # reaped: its pid runs no more
        ends = {pid: _reaped(pid) for pid in roles}
        assert wait_for(lambda: all(e.ended() for e in ends.values()), ORPHANS_END), leftovers(run_id)
        # and a role the launcher was forking as it died, still under the launcher's command line
        # (between fork and exec): it finds its parent gone there and exits (node.dies_with_launcher)
        assert wait_for(lambda: not leftovers(run_id), ORPHANS_END), leftovers(run_id)
        if when == "importing":  # the kernel's doing: none of them lived to see the launcher gone
            assert all(e.status == -signal.SIGKILL for e in ends.values()), {p: e.status for p, e in ends.items()}
        dead = proc.pid
    ncs(*up_args(new_run_id("after"), "--set", "duration=1")[3:], timeout=120)
    assert not _folders(dead)


@pytest.mark.timeout(120)
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_end_a_run_as_ctrl_c_does(sig: signal.Signals, tmp_path: Path) -> None:
    """What `timeout`, systemd and CI cancellations send (and a closed terminal): every role
    stopped, the recording finished and marked incomplete, the folder removed, exit 128 + sig."""
    run_id, path = new_run_id(f"sig{sig.value}"), tmp_path / "run.mcap"
    with started(up_args(run_id, *ENDLESS, "--record", str(path))) as proc:
        err = Lines(proc.stderr)
        wait_started(err, proc)
        # until the file holds a whole tick (its header alone is written before the first tick)
        assert wait_for(lambda: _holds_a_tick(path) or proc.poll() is not None, 60), err.text()
        assert _folders(proc.pid), err.text()
        proc.send_signal(sig)  # the launcher alone
        proc.wait(timeout=60)
        assert wait_for(lambda: not leftovers(run_id), 5.0), leftovers(run_id)
        text = err.text()
        assert proc.returncode == 128 + sig.value, text
        assert f"interrupted by {sig.name}: every role stopped" in text and "Traceback" not in text, text
        assert not _folders(proc.pid), text
    analyzed = ncs("analyze", path, "--json", check=False)
    assert analyzed.returncode == 4, analyzed.stderr  # a recording of less than the whole run
    f = json.loads(analyzed.stdout)["file"]
    assert f["cut"] is False and f["end"]["complete"] is False, f
    assert f["end"]["reason"] == f"stopped by {sig.name} at tick {f['ticks']}", f  # which signal, as ncs sim says
    assert 0 < f["ticks"] < ENDLESS_TICKS, f


@pytest.mark.timeout(120)
def test_ctrl_c_and_a_normal_end_leave_no_folder() -> None:
    run_id = new_run_id("ctrl-c")
    with started(up_args(run_id, *ENDLESS)) as proc:
        err = Lines(proc.stderr)
        wait_started(err, proc)
        assert _folders(proc.pid)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        assert not _folders(proc.pid), err.text()
        assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)
    run_id = new_run_id("normal")
    with started(up_args(run_id, "--set", "duration=1")) as proc:
        err = Lines(proc.stderr)
        proc.wait(timeout=90)
        assert proc.returncode == 0, err.text()
        assert not _folders(proc.pid), err.text()
