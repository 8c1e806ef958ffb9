"""A neighbour cannot stall a run: a local run has no TCP port to hold, and where a run listens on
TCP for roles on other hosts, connections that never finish Zenoh's handshake cannot keep those
roles out, nor turn the end of a run that did its ticks into a failure.

The neighbour (tests/flood.py) runs as a second OS user, `nobody`, as any local user could: it
reads the run's TCP ports from /proc and holds connections to them, half-open (a few bytes,
then silence) and idle (nothing at all), reopening whatever is closed."""

from __future__ import annotations

import json
import os
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from ncs.transport import zenoh as zt
from ncs.transport.zenoh import free_port

from support import (
    PACED,
    PENDULUM,
    ROOT,
    Lines,
    json_summary,
    leftovers,
    listening_tcp,
    ncs_command,
    new_run_id,
    run_pids,
    sim,
    started,
    up_args,
    wait_for,
    wait_started,
)

HALF_OPEN, IDLE = 300, 200  # connections held on every TCP port of the run
DURATION = "duration=60"  # 12,000 ticks: the flood is still held when the run ends and closes


@contextmanager
def flood(ports: list[tuple[str, int]], half_open: int, idle: int) -> Iterator[subprocess.Popen[str]]:
    """tests/flood.py as `nobody`, holding its connections to every one of `ports` from the moment
    it says so until the block ends."""
    if os.geteuid() != 0:
        pytest.skip("the neighbour runs as a second OS user (nobody): that takes root")
    source = (ROOT / "tests" / "flood.py").read_text()  # nobody may not read this tree's files
    targets = [f"{host}:{port}" for host, port in ports]
    proc = subprocess.Popen(["/usr/bin/python3", "-c", source, str(half_open), str(idle), *targets],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            user="nobody", group="nogroup", start_new_session=True, cwd="/")
    try:
        out = Lines(proc.stdout)
        wanted = f"holding {(half_open + idle) * len(ports)}"
        assert wait_for(lambda: out.has(wanted) or proc.poll() is not None, 90), Lines(proc.stderr).text()
        assert proc.poll() is None, Lines(proc.stderr).text()
        yield proc
    finally:
        assert proc.stdin is not None
        proc.stdin.close()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.mark.timeout(240)
def test_a_local_run_opens_no_tcp_port() -> None:
    run_id = new_run_id("notcp")
    with started(up_args(run_id, "--json", *PACED)) as proc:
        err = Lines(proc.stderr)
        wait_started(err, proc)
        pids = run_pids(proc, run_id)
        assert len(pids) == 6, f"the launcher and its five roles while the run goes on: {pids} (make it longer)"
        assert listening_tcp(pids) == []
        summary = json_summary(proc, err, run_id)
    assert summary["digest"] == sim("pendulum.toml", PACED[1])["digest"]
    (router,) = summary["transport"]["router"]
    assert router.startswith("unixsock-stream/")
    assert not _folder_of(router).exists()  # the run's folder went with it


def _folder_of(endpoint: str) -> Path:
    return Path(endpoint.removeprefix("unixsock-stream/")).parent


@pytest.mark.timeout(180)
def test_a_temporary_directory_too_long_for_a_socket_path_falls_back_to_tmp(tmp_path: Path) -> None:
    deep = tmp_path / ("d" * 100)  # a socket path there would pass the 108 bytes of sun_path
    deep.mkdir()
    run_id = new_run_id("longtmp")
    done = subprocess.run(up_args(run_id, "--json", "--set", "duration=2"), capture_output=True, text=True,
                          timeout=150, cwd=ROOT, env=dict(os.environ, TMPDIR=str(deep)), check=False)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    (router,) = summary["transport"]["router"]
    assert _folder_of(router).parent == Path("/tmp"), router
    assert summary["digest"] == sim("pendulum.toml", "duration=2")["digest"]


def test_no_folder_short_enough_for_a_socket_path_is_a_clear_error(tmp_path: Path,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    deep = tmp_path / ("d" * 100)
    deep.mkdir()
    monkeypatch.setattr(zt, "temp_bases", lambda: [str(deep)])  # as if there were no /tmp either
    with pytest.raises(zt.TransportError, match=r"Unix sockets.*under 108 bytes.*set TMPDIR"):
        zt.socket_folder(["controller"])


@pytest.mark.timeout(300)
def test_a_flood_on_every_tcp_port_keeps_no_remote_role_out(tmp_path: Path) -> None:
    run_id, secret = new_run_id("flood"), str(tmp_path / "run.secret")
    sets = ("--set", DURATION, "--join-timeout", "120")  # generous: the machine is loaded, by the flood too
    with started(up_args(run_id, "--json", "--remote", "controller", "--secret-file", secret, *sets)) as up:
        err = Lines(up.stderr)
        assert wait_for(lambda: err.has("waiting for controller") or up.poll() is not None, 90), err.text()
        ports = listening_tcp(run_pids(up, run_id))
        assert len(ports) == 1, ports  # the router's, for the remote role; the local ones use Unix sockets
        with flood(ports, HALF_OPEN, IDLE) as neighbour:
            host, port = ports[0]
            remote = ncs_command("role", "controller", PENDULUM, "--connect", f"tcp/{host}:{port}",
                                 "--run-id", run_id, "--secret-file", secret, *sets)
            with started(remote) as controller:
                controller_err = Lines(controller.stderr)
                assert up.stdout is not None
                out = up.stdout.read()
                up.wait(timeout=120)
                controller.wait(timeout=60)
            assert neighbour.poll() is None  # it held its connections to the end
        assert up.returncode == 0, err.text()
        assert controller.returncode == 0, controller_err.text()
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)
    assert json.loads(out)["digest"] == sim("pendulum.toml", DURATION)["digest"]
    assert "Traceback" not in err.text() + controller_err.text()


@pytest.mark.timeout(240)
def test_connections_held_from_mid_run_on_leave_the_result_whole() -> None:
    # the router's TCP port (--listen) held from mid-run to the end: the run's close then waits
    # for those handshakes, which once outlasted Zenoh's close timeout and lost the summary
    run_id = new_run_id("midflood")
    with started(up_args(run_id, "--json", "--listen", f"tcp/127.0.0.1:{free_port()}", *PACED)) as up:
        err = Lines(up.stderr)
        wait_started(err, up)
        ports = listening_tcp(run_pids(up, run_id))
        assert len(ports) == 1, ports  # the router's --listen
        with flood(ports, 50, 50):
            assert up.poll() is None, "the run ended before the neighbour held its connections: make it longer"
            summary = json_summary(up, err, run_id)
    assert summary["digest"] == sim("pendulum.toml", PACED[1])["digest"]
    assert "Traceback" not in err.text()
