"""`ncs up` when things go wrong: a role killed or failing, a stall, Ctrl-C, an unreachable router,
foreign and malformed messages. Every case ends, says what happened and leaves no process behind;
how soon is bounded by the waits' timeouts, never asserted on a clock."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from ncs import scenario
from ncs.plants.model import design_for
from ncs.runtime.local import simulate
from ncs.transport import codec
from ncs.transport import zenoh as zt
from ncs.transport.zenoh import free_port

from support import (
    ENDLESS,
    PENDULUM,
    ROOT,
    SCENARIOS,
    Lines,
    leftovers,
    ncs_command,
    new_run_id,
    role_pid,
    secret_and_login,
    started,
    up_args,
    wait_for,
    wait_started,
)

# a fault ends the run in seconds; the exit code and the message prove it was seen, and this
# generous bound on the wait (a loaded machine) only keeps a launcher that missed it from hanging
ENDS_WITHIN = 30


def _ended(proc: subprocess.Popen[str], run_id: str) -> None:
    """The launcher exits (within ENDS_WITHIN s, or the test fails) and every node is gone too."""
    proc.wait(timeout=ENDS_WITHIN)
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)


@pytest.mark.timeout(90)
@pytest.mark.parametrize("role", ["plant", "sensor", "channel", "controller", "recorder"])
def test_a_killed_role_ends_the_run_and_is_named(role: str) -> None:
    run_id = new_run_id(f"kill-{role}")
    with started(up_args(run_id, *ENDLESS)) as proc:
        err = Lines(proc.stderr)
        wait_started(err, proc, 30)
        pid = role_pid(run_id, role)
        assert pid is not None, leftovers(run_id)
        os.kill(pid, signal.SIGKILL)
        _ended(proc, run_id)
        assert proc.returncode not in (0, None)
        text = err.text()
        assert f"role {role}" in text and ("SIGKILL" in text or "liveliness" in text), text


@pytest.mark.timeout(90)
def test_an_exception_in_a_role_is_reported_with_its_stderr(tmp_path: Path) -> None:
    # a test-only failure, injected from outside: the channel raises at tick 300
    (tmp_path / "sitecustomize.py").write_text(
        "from ncs.roles.channel import ChannelRole\n"
        "_step = ChannelRole.step\n"
        "def step(self, tick, inputs):\n"
        "    if tick == 300:\n"
        "        raise ZeroDivisionError('injected failure at tick 300')\n"
        "    return _step(self, tick, inputs)\n"
        "ChannelRole.step = step\n")
    env = dict(os.environ, PYTHONPATH=f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    run_id = new_run_id("raise")
    with started(up_args(run_id, *ENDLESS), env=env) as proc:
        err = Lines(proc.stderr)
        proc.wait(timeout=60)
        assert wait_for(lambda: not leftovers(run_id), 1.0), leftovers(run_id)
        text = err.text()
        assert proc.returncode == 1, text
        assert "role channel failed" in text and "injected failure at tick 300" in text, text
        assert "stderr of channel" in text and "raise ZeroDivisionError" in text  # the tail of its stderr


@pytest.mark.timeout(90)
def test_a_stall_names_who_waits_for_what() -> None:
    run_id = new_run_id("stall")
    with started(up_args(run_id, *ENDLESS, "--stall-timeout", "1")) as proc:
        err = Lines(proc.stderr)
        wait_started(err, proc, 30)
        pid = role_pid(run_id, "controller")
        assert pid is not None
        os.kill(pid, signal.SIGSTOP)  # alive but silent: only the stall detector can see it
        _ended(proc, run_id)
        text = err.text()
        assert proc.returncode == 1, text
        assert "stalled" in text
        assert "plant" in text and "waits for the controller's frame of tick" in text, text
        assert "controller" in text and "no heartbeat" in text, text


@pytest.mark.timeout(90)
def test_ctrl_c_stops_every_role_and_exits_130() -> None:
    run_id = new_run_id("sigint")
    with started(up_args(run_id, *ENDLESS)) as proc:
        err = Lines(proc.stderr)
        wait_started(err, proc, 30)
        os.kill(proc.pid, signal.SIGINT)  # the launcher alone, as a terminal's Ctrl-C reaches it first
        _ended(proc, run_id)
        assert proc.returncode == 130, err.text()
        assert "interrupted" in err.text()


@pytest.mark.timeout(30)
def test_a_role_that_cannot_reach_the_router_fails_fast() -> None:
    # fast: on the failed connection, well before its join timeout (the subprocess timeout bounds it)
    args = ncs_command("role", "controller", PENDULUM, "--connect", f"tcp/127.0.0.1:{free_port()}",
                       "--run-id", new_run_id("alone"), "--join-timeout", "600")
    env = dict(os.environ, **{zt.SECRET_ENV: zt.new_secret().hex()})
    done = subprocess.run(check=False, args=args, capture_output=True, text=True, timeout=20, env=env)
    assert done.returncode == 1, done.stderr
    assert "cannot reach the run's router at tcp/127.0.0.1" in done.stderr


@pytest.mark.timeout(120)
def test_unsealed_messages_are_counted_and_ignored(tmp_path: Path) -> None:
    """Behind the router's login, the seals: a client that has the login (say it leaked) but not
    the secret gets nothing decoded."""
    run_id, port = new_run_id("foreign"), free_port()
    sets = ["duration=20"]
    sc, _ = scenario.load(PENDULUM, sets)
    expected = simulate(design_for(sc)).summary.digest
    secret, login = secret_and_login(tmp_path, run_id)
    # paced to at least 4 s of wall time: the intruder's messages come while the run goes on,
    # however fast the run (unpaced, 4,000 ticks can be over before the intruder's session opens)
    args = ncs_command("up", PENDULUM, "--json", "--run-id", run_id, "--listen", f"tcp/127.0.0.1:{port}",
                       "--secret-file", str(secret), "--set", sets[0], "--pace", "5")
    with started(args) as proc:
        err = Lines(proc.stderr)
        wait_started(err, proc, 30)
        session = zt.open_session(zt.config("client", [], [f"tcp/127.0.0.1:{port}"]), "test intruder", login)
        try:
            other = codec.run_tag("another-run")
            for k in range(50):
                for role in ("plant", "channel", "controller"):
                    key = zt.key(run_id, role, "frame")
                    session.put(key, codec.encode_stop(other, k))  # another run's tag: must not stop us
                    session.put(key, b"\x4e\x01garbage")  # no valid frame
                session.put(zt.key(run_id, "sensor", "log"), b"not a log")
                session.put(zt.key("another-run", "plant", "frame"), codec.encode_stop(other))
                time.sleep(0.005)
        finally:
            session.close()
        out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0, err.text()
    summary = json.loads(out)
    assert summary["digest"] == expected
    drops = summary["transport"]["drops"]  # without the run's seal, nothing is even decoded
    assert sum(d["forged"] for d in drops.values()) > 0
    assert drops["recorder"]["forged"] > 0


@pytest.mark.timeout(120)
def test_a_role_that_holds_up_the_start_is_named_with_where_it_is(tmp_path: Path) -> None:
    """A role stuck before it joins (here: a scheme module whose import never ends in the channel's
    process, a stand-in for any hang at start) is named, and the report quotes its stack."""
    source = (ROOT / "examples" / "own_scheme.py").read_text()
    stuck = "\nimport sys\n\nif sys.argv[1:3] == ['role', 'channel']:\n    import threading\n\n    threading.Event().wait()\n"
    (tmp_path / "tmp_stuck_scheme.py").write_text(source + stuck)
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "NCS_ALLOW_PLUGINS": "tmp_stuck_scheme"}
    run_id = new_run_id("stuck")
    sets = ['scheme.kind="tmp_stuck_scheme:SignOnly"', "duration=1", "channel.gamma=0.01"]  # the sign bit's gamma
    args = up_args(run_id, *[a for s in sets for a in ("--set", s)], "--join-timeout", "15",
                   scenario=SCENARIOS / "scalar.toml")
    with started(args, env=env) as proc:
        _, err = proc.communicate(timeout=ENDS_WITHIN + 60)
    assert proc.returncode == 1, err
    assert "channel never joined" in err, err
    assert "Current thread" in err and "tmp_stuck_scheme.py" in err, err  # where it hangs: the module's import
    assert wait_for(lambda: not leftovers(run_id), 5.0), leftovers(run_id)
