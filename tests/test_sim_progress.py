"""`ncs sim` shows its progress (ticks, simulated time, ticks/s) on a terminal, and nothing when piped."""

from __future__ import annotations

import fcntl
import os
import pty
import struct
import subprocess
import sys
import termios
import time

import pytest

ARGS = [sys.executable, "-m", "ncs", "sim", "pendulum", "--set", "duration=100"]


def _read_all(fd: int, proc: subprocess.Popen[bytes], deadline: float) -> bytes:
    out = b""
    while time.monotonic() < deadline:
        try:
            chunk = os.read(fd, 4096)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        out += chunk
    return out


@pytest.mark.timeout(120)
def test_progress_on_a_terminal() -> None:
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a terminal has a size
    proc = subprocess.Popen(ARGS, stdin=follower, stdout=follower, stderr=follower, close_fds=True)
    os.close(follower)
    try:
        out = _read_all(leader, proc, time.monotonic() + 100).decode(errors="replace")
        assert proc.wait(timeout=20) == 0
    finally:
        os.close(leader)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert "tick/s" in out and "t = " in out and "/20000" in out, out[-500:]
    assert "digest" in out


@pytest.mark.timeout(120)
def test_no_progress_when_piped() -> None:
    done = subprocess.run(ARGS, check=False, capture_output=True, text=True, timeout=100)
    assert done.returncode == 0
    assert "tick/s" not in done.stderr and "tick/s" not in done.stdout
    assert "digest" in done.stdout
