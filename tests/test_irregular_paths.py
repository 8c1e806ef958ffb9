"""A FIFO, a device or a socket given where ncs reads a scenario, a recording or a secret, or writes a recording:
refused at once with one line naming the path and its kind (exit 2), never a hang in `open()`
(a FIFO with no one at the other end blocks it forever; the commands' timeouts bound the wait)."""

from __future__ import annotations

import os
import socket
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from support import PENDULUM, leftovers, ncs, new_run_id, up_args

pytestmark = pytest.mark.timeout(120)

KINDS = {"fifo": "a FIFO (named pipe)", "socket": "a socket", "device": "a character device"}


@pytest.fixture(params=sorted(KINDS))
def irregular(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[tuple[Path, str]]:
    """A path of each kind, and the words the error must use for it."""
    kind = request.param
    if kind == "device":
        yield Path("/dev/null"), KINDS[kind]
        return
    path = tmp_path / kind
    if kind == "fifo":
        os.mkfifo(path)
        yield path, KINDS[kind]
        return
    with socket.socket(socket.AF_UNIX) as listener:
        listener.bind(str(path))
        yield path, KINDS[kind]


def _refused(done: subprocess.CompletedProcess[str], path: Path, kind: str) -> None:
    stderr = done.stderr
    assert done.returncode == 2, stderr
    assert f"{path}" in stderr and f"it is {kind}, not a regular file" in stderr, stderr
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1, stderr


def test_a_scenario_that_is_no_regular_file_is_refused(irregular: tuple[Path, str]) -> None:
    path, kind = irregular
    _refused(ncs("sim", path, check=False, timeout=30), path, kind)


def test_a_recording_to_read_that_is_no_regular_file_is_refused(irregular: tuple[Path, str]) -> None:
    path, kind = irregular
    _refused(ncs("analyze", path, check=False, timeout=30), path, kind)


def test_sim_refuses_to_record_to_no_regular_file(irregular: tuple[Path, str]) -> None:
    path, kind = irregular
    _refused(ncs("sim", PENDULUM, "--set", "duration=0.1", "--record", path, check=False, timeout=30), path, kind)


def test_up_refuses_to_record_to_no_regular_file_before_any_role_starts(irregular: tuple[Path, str]) -> None:
    path, kind = irregular
    run_id = new_run_id("fifo")
    _refused(ncs(*up_args(run_id, "--set", "duration=0.1", "--record", str(path))[3:], check=False, timeout=60),
             path, kind)
    assert not leftovers(run_id)


def test_a_secret_file_that_is_no_regular_file_is_refused(irregular: tuple[Path, str]) -> None:
    path, kind = irregular
    run_id = new_run_id("fifo-secret")
    _refused(ncs(*up_args(run_id, "--secret-file", str(path))[3:], check=False, timeout=60), path, kind)
    assert not leftovers(run_id)
