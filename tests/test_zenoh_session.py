"""`ncs.transport.zenoh.run_session`, the one way ncs opens a Zenoh session: whatever ends the block,
everything declared on the session is undeclared, newest first, and the session closed
(eclipse-zenoh 1.10: a process whose callback subscriber is still declared at exit hangs)."""

from __future__ import annotations

import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import zenoh

from ncs.transport import zenoh as zt

from support import ROOT, wait_for


class _Entity:
    def __init__(self, log: list[str], name: str, fails: bool = False) -> None:
        self.log, self.name, self.fails = log, name, fails

    def undeclare(self) -> None:
        self.log.append(self.name)
        if self.fails:
            raise zenoh.ZError("the session is gone")


class _Session:
    def __init__(self, log: list[str]) -> None:
        self.log = log

    def close(self) -> None:
        self.log.append("close")


def test_close_undeclares_newest_first_and_closes_even_when_an_undeclare_fails() -> None:
    log: list[str] = []
    link = zt.RunSession(_Session(log))  # a stand-in that logs the calls
    for name, fails in (("a", False), ("b", True), ("c", False)):
        link.declare(_Entity(log, name, fails))
    link.close()
    assert log == ["c", "b", "a", "close"]


def test_the_session_closes_when_the_block_raises(monkeypatch: pytest.MonkeyPatch) -> None:
    log: list[str] = []
    monkeypatch.setattr(zt, "open_session", lambda conf, what, login=None: _Session(log))
    with pytest.raises(RuntimeError, match="the loop failed"), zt.run_session(None, "test") as link:
        link.declare(_Entity(log, "subscriber"))
        raise RuntimeError("the loop failed")
    assert log == ["subscriber", "close"]


CHILD = textwrap.dedent("""
    import sys
    from ncs.transport import zenoh as zt

    with zt.run_session(zt.config("peer", [sys.argv[1]], []), "test") as link:
        link.declare(link.session.declare_subscriber("ncs/test-session/cb", lambda sample: None))
        link.token("ncs/test-session/alive")
        raise SystemExit(7)
""")


@pytest.mark.timeout(60)
def test_a_process_with_a_callback_subscriber_exits_when_its_block_ends() -> None:
    proc = subprocess.Popen([sys.executable, "-c", CHILD, f"tcp/127.0.0.1:{zt.free_port()}"], cwd=ROOT,
                            stderr=subprocess.PIPE, text=True)
    try:
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:  # hung at exit: the trap this context manager is there for
            proc.kill()
            proc.wait()
    assert proc.returncode == 7, err



def _accept_queue(port: int) -> int:
    """Connections to the TCP listener on `port` not yet accepted by its process (/proc/net/tcp
    gives a listener's accept queue as its rx_queue)."""
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        fields = line.split()
        if fields[3] == "0A" and int(fields[1].split(":")[1], 16) == port:
            return int(fields[4].split(":")[1], 16)
    raise AssertionError(f"nothing listens on port {port}")


@pytest.mark.timeout(60)
@pytest.mark.parametrize("accept_timeout_ms", [None, 60000])
def test_a_close_waits_for_handshakes_and_a_timeout_is_kept_not_raised(accept_timeout_ms: int | None) -> None:
    # a connection to a router that never says a word: the router's close waits for its
    # handshake to end. Within ncs's accept_timeout it ends before Zenoh's own close timeout
    # (10 s); with a longer one (Zenoh's default was 10 s) the close gives up, and says so
    port = zt.free_port()
    conf = zt.config("router", [f"tcp/127.0.0.1:{port}"], [])
    if accept_timeout_ms is not None:
        conf.insert_json5("transport/unicast/accept_timeout", str(accept_timeout_ms))
    link = zt.RunSession(zt.open_session(conf, "test router"))
    with socket.create_connection(("127.0.0.1", port)):
        link.declare(link.session.declare_subscriber("ncs/test-close/cb", lambda sample: None))
        assert wait_for(lambda: _accept_queue(port) == 0, 20)  # Zenoh took it: its handshake began
        link.close()
    if accept_timeout_ms is None:
        assert link.close_error is None
    else:
        assert link.close_error is not None and "timed out" in link.close_error
