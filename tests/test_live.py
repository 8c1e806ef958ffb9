"""`ncs sim --live`: a real client speaking foxglove.websocket.v1 gets the run's channels and the
same messages the recording holds for the same ticks."""

from __future__ import annotations

import asyncio
import json
import struct
import subprocess

import pytest
import websockets
from mcap.reader import make_reader

from ncs.transport.zenoh import free_port

from support import PENDULUM, ROOT, kill_group, leftovers, ncs_command, new_run_id, sim, up_args, wait_for

pytestmark = pytest.mark.timeout(120)
SUBSCRIBED = ("/plant/state", "/events")
# foxglove-sdk 0.30 names the protocol foxglove.sdk.v1 (the successor of foxglove.websocket.v1,
# whose messages it keeps) and refuses a handshake offering only the old name
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


async def _connect(port: int) -> websockets.ClientConnection:
    """Connect, retrying while the run starts up."""
    for _ in range(600):
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS,
                                          max_size=None)
            return ws
        except OSError:
            await asyncio.sleep(0.05)
    raise AssertionError(f"no server on port {port}")


async def _listen(port: int, seconds: float) -> tuple[dict, list[dict], dict[str, list[dict]]]:
    """Connect, subscribe, collect until the server closes at the run's end (at most `seconds`)."""
    ws = await _connect(port)
    info, channels, got = None, [], {t: [] for t in SUBSCRIBED}
    by_subscription: dict[int, str] = {}
    loop = asyncio.get_running_loop()
    end = loop.time() + seconds
    async with ws:
        while loop.time() < end:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=max(0.01, end - loop.time()))
            except (TimeoutError, websockets.ConnectionClosed):
                break
            if isinstance(frame, str):
                op = json.loads(frame)
                if op["op"] == "serverInfo":
                    info = op
                elif op["op"] == "advertise":
                    channels += op["channels"]
                    subs = [{"id": len(by_subscription) + i + 1, "channelId": c["id"]}
                            for i, c in enumerate(c for c in op["channels"] if c["topic"] in SUBSCRIBED)]
                    by_subscription.update({s["id"]: next(c["topic"] for c in op["channels"] if c["id"] == s["channelId"])
                                            for s in subs})
                    if subs:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif frame[0] == 0x01:  # message data: opcode, subscription id u32, timestamp u64, payload
                (sub,) = struct.unpack_from("<I", frame, 1)
                got[by_subscription[sub]].append(json.loads(frame[13:]))
    return info, channels, got


def _served_as_recorded(args: list[str], port: int, path) -> None:
    """Run `args` (which serve on `port` and record to `path`) beside a client: the client gets
    the recording's channels, and the messages it receives while the run goes on are the
    recording's for the same ticks."""
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        info, channels, got = asyncio.run(_listen(port, 90))
        _, err = proc.communicate(timeout=60)
    finally:
        kill_group(proc)
    assert proc.returncode == 0, err
    assert info is not None and info["name"] == "ncs"
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        recorded = {(c.topic, summary.schemas[c.schema_id].name, json.loads(summary.schemas[c.schema_id].data)["title"])
                    for c in summary.channels.values()}
        assert {(c["topic"], c["schemaName"], json.loads(c["schema"])["title"]) for c in channels} == recorded
        by_tick: dict[str, dict[int, list[dict]]] = {t: {} for t in SUBSCRIBED}
        for _, channel, message in reader.iter_messages(topics=list(SUBSCRIBED)):
            data = json.loads(message.data)
            by_tick[channel.topic].setdefault(data["tick"], []).append(data)
    states = got["/plant/state"]
    assert len(states) > 50, "the client received the run's states while it went on"
    for state in states:
        assert by_tick["/plant/state"][state["tick"]] == [state]
    # the run sends a packet every half second or so: the client saw some, each as recorded
    assert got["/events"] and all(e in by_tick["/events"][e["tick"]] for e in got["/events"])


def test_a_live_run_serves_the_recordings_channels_and_messages(tmp_path):
    port, path = free_port(), tmp_path / "live.mcap"
    _served_as_recorded(ncs_command("sim", PENDULUM, "--set", "duration=6", "--record", path,
                                    "--live", str(port), "--pace", "2"), port, path)


def test_a_live_distributed_run_serves_what_its_recorder_records(tmp_path):
    """`ncs up --live`: the recorder process serves the run; the plant paces it."""
    port, path = free_port(), tmp_path / "up-live.mcap"
    _served_as_recorded(up_args(new_run_id("live"), "--record", str(path), "--live", str(port), "--pace", "2",
                                "--set", "duration=6"), port, path)


def test_a_paced_distributed_run_takes_its_time_and_keeps_its_digest():
    """--pace 4 over 4 s of virtual time: about a second of wall time, the digest of `ncs sim`;
    served live (on a port of its choice) without a recording, it writes no file."""
    run_id = new_run_id("paced")
    done = subprocess.run(up_args(run_id, "--json", "--live", "0", "--pace", "4", "--set", "duration=4"), cwd=ROOT,
                          capture_output=True, text=True, timeout=90, check=False)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["transport"]["wall_s"] >= 1.0  # the plant held tick k until (k + 1) dt / pace
    assert summary["digest"] == sim("pendulum.toml", "duration=4")["digest"]
    assert summary["transport"]["recording"] is None and "recorded to" not in done.stderr  # served, not written
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)


async def _stall(port: int) -> None:
    """One client subscribes to everything and never reads again; another disconnects at once."""
    gone = await _connect(port)
    await gone.close()
    ws = await _connect(port)
    while True:
        op = json.loads(await ws.recv())
        if op["op"] == "advertise":
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": i + 1, "channelId": c["id"]} for i, c in enumerate(op["channels"])]}))
            break
    ws.transport.pause_reading()  # a subscriber that has stopped reading
    while True:
        await asyncio.sleep(0.1)


def test_a_stalled_or_vanished_subscriber_does_not_change_or_stop_the_run():
    port = free_port()
    args = ("sim", PENDULUM, "--set", "duration=20", "--json")
    proc = subprocess.Popen(ncs_command(*args, "--live", str(port), "--pace", "40"),
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    async def stall_until_done() -> None:
        task = asyncio.create_task(_stall(port))
        while proc.poll() is None:
            await asyncio.sleep(0.1)
        task.cancel()

    try:
        asyncio.run(asyncio.wait_for(stall_until_done(), 90))
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 0, err
    alone = subprocess.run(ncs_command(*args), cwd=ROOT, capture_output=True, text=True, timeout=60, check=True)
    assert json.loads(out)["digest"] == json.loads(alone.stdout)["digest"]


async def _first_state(port: int) -> dict:
    """Connect, subscribe to /plant/state alone, and return the first message it brings."""
    ws = await _connect(port)
    async with ws:
        while True:
            frame = await ws.recv()
            if isinstance(frame, str):
                op = json.loads(frame)
                state = [c for c in op.get("channels", []) if c["topic"] == "/plant/state"] if op["op"] == "advertise" else []
                if state:
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": state[0]["id"]}]}))
            elif frame[0] == 0x01:
                return json.loads(frame[13:])


@pytest.mark.parametrize("command", ["sim", "up"])
def test_a_run_that_waits_for_its_viewer_shows_it_tick_0(command):
    """--wait-viewer: the run starts on the viewer's subscription, so the first message a client gets
    is tick 0 however late it connects (without it a client connecting as the server came up
    missed the first ticks); the run's digest is that of `ncs sim`."""
    port = free_port()
    live = ("--live", str(port), "--wait-viewer", "--pace", "4", "--set", "duration=2", "--json")
    args = ncs_command("sim", PENDULUM, *live) if command == "sim" else up_args(new_run_id("viewer"), *live)
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        assert proc.stderr is not None
        said = [proc.stderr.readline() for _ in range(2 if command == "sim" else 1)]
        assert "wait" in said[-1] and "viewer" in said[-1], said  # it says it waits before the client comes
        first = asyncio.run(asyncio.wait_for(_first_state(port), 90))
        out, err = proc.communicate(timeout=90)
    finally:
        kill_group(proc)
    assert proc.returncode == 0, err
    assert first["tick"] == 0
    assert json.loads(out)["digest"] == sim("pendulum.toml", "duration=2")["digest"]


def test_waiting_for_a_viewer_needs_a_live_server_in_virtual_time():
    alone = subprocess.run(ncs_command("sim", PENDULUM, "--wait-viewer"), cwd=ROOT, capture_output=True, text=True,
                           timeout=60, check=False)
    realtime = subprocess.run(up_args(new_run_id("rt"), "--live", "0", "--wait-viewer", "--set", 'clock.mode="realtime"'),
                              cwd=ROOT, capture_output=True, text=True, timeout=60, check=False)
    assert alone.returncode == 2 and "--wait-viewer" in alone.stderr and "--live" in alone.stderr
    assert realtime.returncode == 2 and 'clock.mode = "realtime"' in realtime.stderr and "Traceback" not in realtime.stderr


def test_a_port_in_use_is_a_clear_error():
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        done = subprocess.run(ncs_command("sim", PENDULUM, "--set", "duration=1", "--live", str(taken.getsockname()[1])),
                              cwd=ROOT, capture_output=True, text=True, timeout=60, check=False)
        up = subprocess.run(up_args(new_run_id("taken"), "--live", str(taken.getsockname()[1])),
                            cwd=ROOT, capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 2 and "--live: cannot serve on 127.0.0.1:" in done.stderr and "Traceback" not in done.stderr
    assert up.returncode == 2 and "--live: cannot serve on 127.0.0.1:" in up.stderr and "Traceback" not in up.stderr
