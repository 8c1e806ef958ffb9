"""Helpers of the multi-process tests: every run in its own process group, its own port and run id,
and nothing left behind, pass or fail."""

from __future__ import annotations

import os
import secrets
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ncs.transport.zenoh import free_port

ROOT = Path(__file__).resolve().parent.parent
PENDULUM = str(ROOT / "scenarios" / "pendulum.toml")


def new_run_id(label: str) -> str:
    return f"t-{label}-{secrets.token_hex(4)}"


def ncs_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "ncs", *args]


def leftovers(run_id: str) -> list[str]:
    """Processes whose command line names this run id (there must be none once a run ended)."""
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            state = Path(f"/proc/{pid}/stat").read_text().split(") ")[-1][:1]
        except OSError:
            continue
        if run_id in cmdline and state != "Z":
            found.append(f"{pid}: {cmdline.strip()}")
    return found


def kill_group(proc: subprocess.Popen[str]) -> None:
    try:
        os.killpg(proc.pid, signal.SIGCONT)
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


@contextmanager
def started(args: list[str], env: dict[str, str] | None = None) -> Iterator[subprocess.Popen[str]]:
    """A process (and whatever it spawns) in a new process group, killed as a group on the way out."""
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, cwd=ROOT, env=env)
    try:
        yield proc
    finally:
        kill_group(proc)


def up_args(run_id: str, *extra: str, scenario: str = PENDULUM) -> list[str]:
    return ncs_command("up", scenario, "--run-id", run_id, "--listen", f"tcp/127.0.0.1:{free_port()}", *extra)


def wait_for(predicate, timeout: float, step: float = 0.02) -> bool:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step)
    return predicate()


class Lines:
    """The lines a process writes to one stream, collected by a thread (so a test never blocks on a pipe)."""

    def __init__(self, stream) -> None:  # type: ignore[no-untyped-def]
        import threading

        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:  # type: ignore[no-untyped-def]
        for line in stream:
            self.lines.append(line)

    def has(self, text: str) -> bool:
        return any(text in line for line in self.lines)

    def text(self) -> str:
        self._thread.join(timeout=2)
        return "".join(self.lines)


def role_pid(run_id: str, role: str) -> int | None:
    for entry in leftovers(run_id):
        pid, _, cmdline = entry.partition(": ")
        if f" role {role} " in cmdline:
            return int(pid)
    return None
