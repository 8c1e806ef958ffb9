"""What a run does not protect, as docs/distributed.md and `ncs up --help` say, checked against a
running `ncs up --live`: the secret is in each role's environment, readable by its own user and by
no other; the live server listens on 127.0.0.1 alone, where every local user can connect."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
from pathlib import Path

import pytest

from support import ENDLESS, SCENARIOS, Lines, leftovers, ncs, new_run_id, role_pid, started, up_args, wait_for, wait_started

pytestmark = pytest.mark.timeout(120)
AS_NOBODY = ["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups"]


def test_up_help_says_what_is_not_protected() -> None:
    text = " ".join(ncs("up", "--help").stdout.split())
    assert "a process of your own user can read the run's secret (from /proc/<pid>/environ of a role)" in text
    assert "--live is readable by every local user" in text


def _listening(port: int) -> list[str]:
    """The local addresses (hex, as /proc/net/tcp* writes them) of sockets listening on `port`."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            if state == "0A" and int(local.rsplit(":", 1)[1], 16) == port:  # 0A: LISTEN
                found.append(local.rsplit(":", 1)[0])
    return found


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("setpriv") is None, reason="needs root to act as nobody")
def test_the_secret_is_its_users_alone_and_live_is_loopback_for_every_user() -> None:
    run_id = new_run_id("unprot")
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    with started(up_args(run_id, "--live", str(port), *ENDLESS, scenario=SCENARIOS / "scalar.toml")) as proc:
        err = Lines(proc.stderr)
        wait_started(err, proc)
        assert wait_for(lambda: _listening(port), 30), err.text()  # the recorder opens it as the run starts
        assert _listening(port) == ["0100007F"], _listening(port)  # 127.0.0.1, no other address
        pid = role_pid(run_id, "channel")
        assert pid is not None
        # the same user reads the secret; another user is refused it
        assert b"NCS_RUN_SECRET=" in Path(f"/proc/{pid}/environ").read_bytes()
        other = subprocess.run([*AS_NOBODY, "cat", f"/proc/{pid}/environ"], check=False,
                               capture_output=True, timeout=30)
        assert other.returncode != 0 and b"Permission denied" in other.stderr and b"NCS_RUN_SECRET" not in other.stdout
        # ... but that other user reaches the live server: it has no login
        reach = subprocess.run([*AS_NOBODY, "/usr/bin/python3", "-c",
                                f"import socket; socket.create_connection(('127.0.0.1', {port}), timeout=10)"],
                               check=False, capture_output=True, timeout=30)
        assert reach.returncode == 0, reach.stderr
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    assert proc.returncode == 130, err.text()
    assert wait_for(lambda: not leftovers(run_id), 5.0), leftovers(run_id)
