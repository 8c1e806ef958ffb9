"""A realtime `ncs up` run says whether it kept real time: under a CPU hog on every CPU it may use,
a run held to a lateness limit no tick can meet reports the miss in its summary, --json, exit code,
stderr, the recording's /events, and `ncs analyze` of that file agrees, each from the run's own
record of its ticks' wall times. And the host's means to keep real time are refused where they cannot work."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager

import pytest

from ncs.record.mcap import EVENTS, WALL, WARNING
from ncs.verdict.guarantees import REAL_TIME_KEPT

from support import (
    PENDULUM,
    Lines,
    leftovers,
    ncs,
    ncs_command,
    new_run_id,
    role_pid,
    started,
    up_args,
    wait_for,
    wait_started,
)

REALTIME = ("--set", 'clock.mode="realtime"', "--set", "duration=2")
# a tick is published after its due time, its step and a clock read: never within a microsecond
UNREACHABLE = ("--set", "clock.lateness_limit=1e-6")


@contextmanager
def cpu_hogs() -> Iterator[list[int]]:
    """A Python busy loop pinned to each CPU this process (and so the run it starts) may use."""
    hogs = []
    try:
        for cpu in sorted(os.sched_getaffinity(0)):
            hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
            hogs.append(hog)
            os.sched_setaffinity(hog.pid, {cpu})
        yield [h.pid for h in hogs]
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


def _wall_lateness(path: str) -> list[float]:
    """Every role's lateness at every tick, as the recording keeps it (/clock/wall)."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [v for _, _, m in make_reader(f).iter_messages(topics=[WALL]) for v in json.loads(m.data)["lateness"].values()]


def _warnings(path: str) -> list[str]:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [d["message"] for _, _, m in make_reader(f).iter_messages(topics=[EVENTS])
                if (d := json.loads(m.data))["level"] == WARNING]


@pytest.mark.timeout(180)
def test_a_run_that_missed_real_time_says_so_everywhere(tmp_path) -> None:
    run_id = new_run_id("rt-hog")
    path = str(tmp_path / "hogged.mcap")
    with cpu_hogs(), started(up_args(run_id, *REALTIME, *UNREACHABLE, "--record", path, "--json")) as proc:
        out, err = proc.communicate(timeout=150)
    assert wait_for(lambda: not leftovers(run_id), 10.0), leftovers(run_id)
    assert proc.returncode == 3, err  # a guarantee broke: the run did not keep real time
    got = json.loads(out)
    rt = got["realtime"]
    (kept,) = [c for c in rt["checks"] if c["rule"] == REAL_TIME_KEPT.rule]
    # the run's own record: every role's lateness at every tick, in the file
    late = sorted(_wall_lateness(path))
    assert len(late) == 4 * got["ticks"]
    p99 = late[min(len(late) - 1, int(0.99 * len(late)))]
    assert p99 == rt["lateness_p99"] > rt["lateness_limit"] == 1e-6
    assert not kept["ok"] and kept["violations"] == 1 and not got["ok"]
    assert any(w.startswith(f"real time: {REAL_TIME_KEPT.rule} broken") for w in got["warnings"])
    assert "real time broke" in err and REAL_TIME_KEPT.rule in err and "Traceback" not in err
    assert any(f": {REAL_TIME_KEPT.rule} broken" in w for w in _warnings(path))
    # `ncs analyze` replays the file's wall times through the same bookkeeping: the same section, the same exit
    analyzed = ncs("analyze", path, "--json", check=False)
    assert analyzed.returncode == 3, analyzed.stderr
    summary = json.loads(analyzed.stdout)["summary"]
    assert summary["realtime"] == rt and summary["digest"] == got["digest"] and summary["warnings"] == got["warnings"]


def _fifo_permitted() -> bool:
    """Whether this host lets this user run SCHED_FIFO: tried on a thread of its own, which then ends."""
    import threading

    found: list[bool] = []

    def probe() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            found.append(True)
        except PermissionError:
            found.append(False)

    thread = threading.Thread(target=probe)
    thread.start()
    thread.join()
    return found == [True]


def _locked_kb(pid: int) -> int:
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmLck:"))


@pytest.mark.timeout(180)
@pytest.mark.skipif(not hasattr(os, "sched_setscheduler") or not _fifo_permitted(),
                    reason="this host does not permit SCHED_FIFO here")
def test_sched_fifo_and_mlock_hold_in_every_role_of_the_run() -> None:
    run_id = new_run_id("rt-fifo")
    with started(up_args(run_id, *REALTIME[:2], "--set", "duration=4", "--set", "clock.lateness_limit=1",
                         "--sched-fifo", "1", "--mlock")) as proc:
        err = Lines(proc.stderr)
        wait_started(err, proc)
        pids = {role: role_pid(run_id, role) for role in ("plant", "sensor", "channel", "controller", "recorder")}
        assert all(pids.values()), (pids, leftovers(run_id))
        policies = {role: os.sched_getscheduler(pid) for role, pid in pids.items() if pid is not None}
        locked = {role: _locked_kb(pid) for role, pid in pids.items() if pid is not None}
        proc.communicate(timeout=120)
    assert policies == dict.fromkeys(pids, os.SCHED_FIFO) and all(kb > 0 for kb in locked.values()), locked
    assert proc.returncode == 0, err.text()
    assert wait_for(lambda: not leftovers(run_id), 10.0), leftovers(run_id)


def test_sched_fifo_and_mlock_are_for_realtime_runs_only() -> None:
    done = ncs("up", PENDULUM, "--set", "duration=1", "--sched-fifo", "1", check=False)
    assert done.returncode == 2 and 'clock.mode = "realtime" only' in done.stderr and "Traceback" not in done.stderr
    done = ncs("up", PENDULUM, *REALTIME, "--sched-fifo", "100", check=False)
    assert done.returncode == 2 and "--sched-fifo" in done.stderr and "1<=x<=99" in done.stderr


@pytest.mark.skipif(shutil.which("setpriv") is None or os.geteuid() != 0,
                    reason="drops capabilities with setpriv, as root")
def test_a_host_that_does_not_permit_sched_fifo_or_mlock_gets_a_message_saying_what_is_missing() -> None:
    """A role under SCHED_FIFO needs CAP_SYS_NICE (or an rtprio limit), mlockall CAP_IPC_LOCK (or a
    memlock limit): without them `ncs role` stops before joining, with what would permit it."""
    drop = ["setpriv", "--inh-caps=-all", "--bounding-set=-sys_nice,-ipc_lock", "prlimit", "--rtprio=0",
            "--memlock=65536", "--"]
    for option, missing in (("--sched-fifo", "CAP_SYS_NICE"), ("--mlock", "CAP_IPC_LOCK")):
        args = [option, "1"] if option == "--sched-fifo" else [option]
        done = subprocess.run([*drop, *ncs_command("role", "plant", PENDULUM, *REALTIME[:2], "--run-id",
                                                   new_run_id("rt-perm"), *args)],
                              check=False, capture_output=True, text=True, timeout=60,
                              env={**os.environ, "NCS_RUN_SECRET": "00" * 32})
        assert done.returncode != 0 and missing in done.stderr and option in done.stderr, done.stderr
        assert "Traceback" not in done.stderr
