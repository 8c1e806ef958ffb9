"""`ncs.simulate`, the one way into a run in this process, on the run's clock (ncs.runtime.clock):
a realtime scenario takes real time and says what the wall clock saw, `pace` holds virtual time to
a multiple of real time, `live` serves a real WebSocket client, each with the digest of the
virtual-time run; and `ncs sim` builds the run's design once.

No timing bets: a run is held to a lower bound on its wall time only (a clock waits, it never
runs ahead), never to an upper one."""

from __future__ import annotations

import asyncio
import signal
import threading
import time
from typing import Any

import pytest
from click.testing import CliRunner
from test_live import _listen
from test_realtime_kept import _warnings

import ncs
from ncs.record import mcap
from ncs.scheme import design as design_module
from ncs.transport.zenoh import free_port

from support import PENDULUM, Lines, ncs_command, started, wait_for

SECONDS = 1.0  # of simulated time: 200 ticks of the pendulum's 5 ms
SLACK = 0.05  # the share of SECONDS a clock's rounding (the last tick is due at SECONDS - dt) may take off


def _pendulum(**sets: Any) -> ncs.Scenario:
    return ncs.load(PENDULUM, {"duration": SECONDS, **sets})


def _timed(sc: ncs.Scenario, **kw: Any) -> tuple[ncs.Run, float]:
    start = time.monotonic()
    run = ncs.simulate(sc, **kw)
    return run, time.monotonic() - start


def test_a_realtime_scenario_takes_real_time_and_reports_its_wall_clock() -> None:
    virtual = ncs.simulate(_pendulum())
    # a lateness limit no loaded machine reaches: what is tested is that the run took its time
    run, wall = _timed(_pendulum(**{"clock.mode": "realtime", "clock.lateness_limit": 1.0}))
    assert wall >= SECONDS * (1 - SLACK), f"{SECONDS} s of realtime run in {wall:.3f} s of wall time"
    assert run.summary.digest == virtual.summary.digest
    assert virtual.summary.realtime is None
    rt = run.summary.realtime
    assert rt is not None and rt.packets == run.summary.delivered  # what the wall clock saw, as `ncs up` says it
    assert len(rt.checks) == 2  # real time kept, wall-clock delay within gamma
    assert 0 <= rt.lateness_p50 <= rt.lateness_p99 <= rt.lateness_max


def test_a_realtime_run_that_misses_real_time_says_so_and_its_recording_too(tmp_path) -> None:
    # a tick is published after its due time, its step and a clock read: never within a nanosecond
    path = tmp_path / "late.mcap"
    run = ncs.simulate(_pendulum(**{"clock.mode": "realtime", "clock.lateness_limit": 1e-9}), record=path)
    rt = run.summary.realtime
    assert rt is not None and not rt.checks[0].held
    missed = [w for w in run.summary.warnings if "real time kept" in w and "broken" in w]
    assert missed, run.summary.warnings
    assert not run.ok  # as `ncs up` exits 3 on it
    # the recording says it as `ncs up`'s does: a WARNING on /events, and `ncs analyze` the same section
    assert any(missed[0] in w for w in _warnings(str(path)))
    again = ncs.open_recording(path).summary.realtime
    assert again is not None and again.lateness_p99 == rt.lateness_p99 and not again.checks[0].held


def test_pace_holds_a_virtual_run_to_a_multiple_of_real_time() -> None:
    pace = 4.0
    virtual = ncs.simulate(_pendulum())
    run, wall = _timed(_pendulum(), pace=pace)
    assert wall >= SECONDS / pace * (1 - SLACK), f"{SECONDS} s at pace {pace} in {wall:.3f} s"
    assert run.summary.digest == virtual.summary.digest and run.summary.realtime is None


def test_pace_must_be_positive() -> None:
    with pytest.raises(ValueError, match="pace"):
        ncs.simulate(_pendulum(), pace=0)


def test_live_serves_a_websocket_client_that_gets_the_ticks() -> None:
    port = free_port()
    done: list[ncs.Run] = []
    told: list[str] = []
    # the run waits for the client's subscription, so the client gets every tick from 0 on
    runner = threading.Thread(target=lambda: done.append(ncs.simulate(
        _pendulum(), live=("127.0.0.1", port), wait_viewer=True, notify=told.append)), daemon=True)
    runner.start()
    info, channels, got = asyncio.run(_listen(port, 60))
    runner.join(timeout=60)
    assert done, "the run ended once the client was served"
    assert info is not None and info["name"] == "ncs"
    assert {"/plant/state", "/events"} <= {c["topic"] for c in channels}
    ticks = [m["tick"] for m in got["/plant/state"]]
    assert ticks == list(range(done[0].summary.ticks)), "the client got every tick, in order"
    assert done[0].summary.digest == ncs.simulate(_pendulum()).summary.digest
    assert told[0] == f"serving the run live on ws://127.0.0.1:{port} (Foxglove: Open connection)"


def test_wait_viewer_needs_a_live_server() -> None:
    with pytest.raises(ncs.ScenarioError, match="wait_viewer"):
        ncs.simulate(_pendulum(), wait_viewer=True)


def test_ncs_sim_builds_the_design_once(monkeypatch: pytest.MonkeyPatch) -> None:
    from ncs.cli.main import main

    built = []
    build = design_module.build

    def counted(*args: Any, **kwargs: Any) -> Any:
        built.append(1)
        return build(*args, **kwargs)

    monkeypatch.setattr(design_module, "build", counted)
    result = CliRunner().invoke(main, ["sim", str(PENDULUM), "--set", "duration=0.1", "--json"])
    assert result.exit_code == 0, result.output
    assert len(built) == 1


def test_a_signal_while_ncs_sim_waits_for_a_viewer_ends_it_with_the_file_finished(tmp_path) -> None:
    path = tmp_path / "waited.mcap"
    with started(ncs_command("sim", PENDULUM, "--live", str(free_port()), "--wait-viewer", "--record", path)) as proc:
        err = Lines(proc.stderr)
        assert wait_for(lambda: err.has("waiting for a viewer to subscribe"), 60), err.text()
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
    assert proc.returncode == 128 + signal.SIGTERM, err.text()
    assert "SIGTERM: stopped at tick 0; recording finished" in err.text()
    recording, ticks = mcap.read(path)
    assert list(ticks) == [] and recording.end is not None
    assert recording.end["reason"] == "stopped by SIGTERM at tick 0"


def test_many_loops_in_realtime_are_refused_not_run_in_virtual_time() -> None:
    with pytest.raises(ncs.ScenarioError, match=r'clock\.mode = "realtime"'):
        ncs.simulate_network(ncs.load("pendulum-8-link", {"clock.mode": "realtime", "duration": 0.1}))


@pytest.mark.parametrize("kind", ["link", "ideal"])
def test_pace_holds_a_run_of_many_loops_too(kind: str) -> None:
    """The clock drives many loops as it does one: on a shared network (memory.run_shared) and each
    on its own channel (memory.run_each), with the virtual-time run's digest."""
    pace = 4.0
    sc = ncs.load("pendulum-8-link", {"network.loops": 2, "network.kind": kind, "duration": SECONDS})
    virtual = ncs.simulate_network(sc)
    start = time.monotonic()
    run = ncs.simulate_network(sc, pace=pace)
    wall = time.monotonic() - start
    assert wall >= SECONDS / pace * (1 - SLACK), f"{SECONDS} s of {kind} loops at pace {pace} in {wall:.3f} s"
    assert run.summary.digest == virtual.summary.digest


def test_a_path_that_cannot_be_recorded_to_is_one_message_for_one_loop_and_many(tmp_path) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    target = blocker / "out.mcap"
    messages = []
    for run in (lambda: ncs.simulate(_pendulum(), record=target),
                lambda: ncs.simulate_network(ncs.load("pendulum-8-link", {"network.loops": 2, "duration": 0.1}),
                                             record=target)):
        with pytest.raises(ncs.ScenarioError) as caught:
            run()
        messages.append(str(caught.value))
    prefix = f"record: cannot record to {str(target)!r}: "
    assert all(m.startswith(prefix) for m in messages), messages
    assert len({m.removeprefix(prefix) for m in messages}) == 1, messages  # the same reason, said the same way
