"""Exit codes of the `ncs` command, through `python -m ncs` as a script would see them:
0 done and every guarantee held, 1 the run failed, 2 a usage or scenario error,
3 done but a guarantee broke while every assumption about the channel held (0 with
--allow-violations; 0 too when every violation came after a packet was lost or late), 130 Ctrl-C."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess

import pytest

from support import BROKEN, PENDULUM, ROOT, leftovers, ncs, ncs_command, new_run_id, started, up_args, wait_for

pytestmark = pytest.mark.timeout(120)


def _says_what_broke(stderr: str, code: int) -> None:
    """One line on stderr naming the broken guarantee and the flag that accepts it."""
    (line,) = [x for x in stderr.splitlines() if x.startswith("ncs: ")]
    assert "|z(t_c+)| <= rho0 J (eq. (14))" in line, stderr
    assert ("exit 3 (--allow-violations to accept)" if code == 3 else "accepted (--allow-violations)") in line
    assert "Traceback" not in stderr


def test_the_shipped_pendulum_exits_0():
    done = ncs("sim", str(PENDULUM), "--set", "duration=5", check=False)
    assert done.returncode == 0, done.stderr
    assert "guarantees: all hold" in done.stdout and "ncs: " not in done.stderr


def test_a_broken_design_prints_its_summary_and_exits_3():
    done = ncs("sim", str(PENDULUM), "--json", *BROKEN, check=False)
    assert done.returncode == 3, done.stderr
    summary = json.loads(done.stdout)  # the summary as usual, on stdout
    assert summary["ok"] is False
    _says_what_broke(done.stderr, 3)
    post = next(c for c in summary["checks"] if c["equation"] == "eq. (14)")
    assert f"in {post['violations']} of {post['of']} receptions" in done.stderr  # the summary's own counts


def test_allow_violations_accepts_a_broken_design():
    done = ncs("sim", str(PENDULUM), *BROKEN, "--allow-violations", check=False)
    assert done.returncode == 0, done.stderr
    assert "guarantees VIOLATED" in done.stdout
    _says_what_broke(done.stderr, 0)


AFTER_LOSS = "every violation came after a channel assumption broke (a packet lost or a delay past gamma): exit 0"


@pytest.mark.parametrize("command", ["sim", "sweep"])
def test_a_study_whose_every_violation_came_after_a_loss_exits_0_and_says_so(command):
    """A third of the packets lost: guarantees break, each only after a packet was given up."""
    loss = "channel.loss=0.3" if command == "sim" else "channel.loss=0.3:0.4:2"
    done = ncs(command, "scalar", "--set", loss, "--set", "duration=10", "--json", check=False)
    assert done.returncode == 0, done.stderr
    assert AFTER_LOSS in done.stderr and "Traceback" not in done.stderr
    checks = json.loads(done.stdout)["checks"]
    broken = [c for c in checks if not c["ok"]]
    assert broken and all(c["assumed"] == 0 for c in broken)


def test_a_violation_while_every_assumption_held_exits_3_in_a_lossy_run_too():
    """The broken design breaks |z(t_c+)| <= rho0 J at its first reception, before any packet is
    given up; that it loses packets later does not excuse it."""
    done = ncs("sim", str(PENDULUM), "--json", *BROKEN, "--set", "channel.loss=0.05", check=False)
    assert done.returncode == 3, done.stderr
    summary = json.loads(done.stdout)
    assert summary["assumptions_broken_at"] is not None  # a packet was lost
    post = next(c for c in summary["checks"] if c["equation"] == "eq. (14)")
    assert post["assumed"] > 0 and AFTER_LOSS not in done.stderr
    _says_what_broke(done.stderr, 3)


@pytest.mark.parametrize("args", [
    ("sim", str(PENDULUM), "--set", "no_such_key=1"),
    ("sim", str(PENDULUM), "--no-such-option"),
    ("analyze", str(PENDULUM)),  # not a recording
    ("sweep", str(PENDULUM), "--set", "channel.gamma=0.05:0.1:x"),
])
def test_a_usage_or_scenario_error_exits_2(args):
    done = ncs(*args, check=False)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr


def test_a_run_that_fails_exits_1():
    # a role that never joins: the launcher gives up after --join-timeout
    run_id = new_run_id("exit1")
    secret = {**os.environ, "NCS_RUN_SECRET": os.urandom(32).hex()}  # what a remote role needs
    with started(up_args(run_id, "--remote", "controller", "--join-timeout", "1"), env=secret) as proc:
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    assert "controller" in err and "within 1 s" in err and "Traceback" not in err
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)


def _cpu_seconds(pid: int) -> float:
    fields = open(f"/proc/{pid}/stat").read().rsplit(") ", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def test_ctrl_c_exits_130():
    # a run of days of simulated time, interrupted once it has spent 1.5 s of CPU (well inside the
    # run, past the imports), as a terminal's Ctrl-C would
    proc = subprocess.Popen(ncs_command("sim", PENDULUM, "--set", "duration=1e6"),
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert wait_for(lambda: proc.poll() is not None or _cpu_seconds(proc.pid) > 1.5, 60)
        assert proc.poll() is None, proc.communicate()[1]
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err and out == ""


def test_analyze_of_a_broken_run_exits_3(tmp_path):
    path = tmp_path / "broken.mcap"
    ncs("sim", str(PENDULUM), *BROKEN, "--record", str(path), "--allow-violations")
    done = ncs("analyze", str(path), check=False)
    assert done.returncode == 3, done.stderr
    assert "guarantees (violations / cases):" in done.stdout
    _says_what_broke(done.stderr, 3)
    assert " receptions" in done.stderr  # analyze counts them
    assert ncs("analyze", str(path), "--allow-violations", check=False).returncode == 0


def test_a_sweep_with_a_broken_point_exits_3_and_still_writes_its_table(tmp_path):
    out = tmp_path / "sw"
    done = ncs("sweep", str(PENDULUM), *BROKEN, "--set", "channel.gamma=0.05:0.1:2", "--set", "duration=2",
               "--no-record", "--out", str(out), check=False)
    assert done.returncode == 3, done.stderr
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    assert len(rows) == 2 and all(r["ok"] == "False" and "(eq. (14))" in r["broken"] for r in rows)
    _says_what_broke(done.stderr, 3)
    assert "in 2 of 2 runs" in done.stderr
    # the counts are summed over the runs, in the table as on stderr
    post = next(c for c in json.loads((out / "sweep.json").read_text())["checks"]
                if c["equation"] == "eq. (14)")
    assert post["violations"] > 0 and f"in {post['violations']} of {post['of']} receptions" in done.stderr


def test_up_of_a_broken_design_exits_3_and_leaves_no_process():
    run_id = new_run_id("exit3")
    with started(up_args(run_id, *BROKEN)) as proc:
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 3, err
    assert "guarantees VIOLATED" in out
    _says_what_broke(err, 3)
    assert " receptions" in err  # counted by the recorder's monitor, as by sim's
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)


@pytest.mark.parametrize("command", ["baseline", "design"])
def test_baseline_and_design_run_broken_designs_on_purpose_and_exit_0(command):
    ncs(command, str(PENDULUM), *BROKEN)
