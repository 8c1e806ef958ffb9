"""`ncs sim --live`: a real client speaking foxglove.websocket.v1 gets the run's channels and the
same messages the recording holds for the same ticks."""

from __future__ import annotations

import asyncio
import base64
import json
import os
import socket
import struct
import subprocess
import threading

import pytest
import websockets
from mcap.reader import make_reader

from ncs.record.live import CLOSE_WAIT, DRAIN
from ncs.transport.zenoh import free_port

from support import PENDULUM, ROOT, Lines, kill_group, leftovers, ncs_command, new_run_id, sim, up_args, wait_for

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


async def _listen(port: int, seconds: float, subscribed: tuple[str, ...] = SUBSCRIBED,
                  ) -> tuple[dict, list[dict], dict[str, list[dict]]]:
    """Connect, subscribe to `subscribed`, collect until the server closes at the run's end (at most `seconds`)."""
    ws = await _connect(port)
    info, channels, got = None, [], {t: [] for t in subscribed}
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
                            for i, c in enumerate(c for c in op["channels"] if c["topic"] in subscribed)]
                    by_subscription.update({s["id"]: next(c["topic"] for c in op["channels"] if c["id"] == s["channelId"])
                                            for s in subs})
                    if subs:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif frame[0] == 0x01:  # message data: opcode, subscription id u32, timestamp u64, payload
                (sub,) = struct.unpack_from("<I", frame, 1)
                got[by_subscription[sub]].append(json.loads(frame[13:]))
    return info, channels, got


def _served_as_recorded(args: list[str], port: int, path, state: str = "/plant/state", events: str = "/events",
                        others: tuple[str, ...] = (), quiet: tuple[str, ...] = ()) -> dict[str, list[dict]]:
    """Run `args` (which serve on `port` and record to `path`) beside a client: the client gets
    the recording's channels, and the messages it receives while the run goes on are the
    recording's for the same ticks (`state`: a topic of every tick, `events`: a log topic; `others`:
    subscribed too, each message received as recorded; `quiet`: the channels served that got no
    message in this run, so are not in the file). Returns what the client received."""
    subscribed = (state, events, *others)
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        info, channels, got = asyncio.run(_listen(port, 90, subscribed))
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
        served = {(c["topic"], c["schemaName"], json.loads(c["schema"])["title"]) for c in channels}
        # a channel is in the file once it has a message: `quiet` topics had none in this run
        assert recorded <= served and {c[0] for c in served - recorded} == set(quiet)
        by_tick: dict[str, dict[int, list[dict]]] = {t: {} for t in subscribed}
        for _, channel, message in reader.iter_messages(topics=list(subscribed)):
            data = json.loads(message.data)
            by_tick[channel.topic].setdefault(data["line" if channel.topic == events else "tick"], []).append(data)
    states = got[state]
    assert len(states) > 50, "the client received the run's states while it went on"
    for message in states:
        assert by_tick[state][message["tick"]] == [message]
    # and none is missing: from the first it got (it subscribed once the run had started) to the last
    ticks = [message["tick"] for message in states]
    assert ticks == list(range(ticks[0], max(by_tick[state]) + 1)), "the client missed ticks"
    # the run sends a packet every half second or so: the client saw some, each as recorded
    assert got[events] and all(e in by_tick[events][e["line"]] for e in got[events])  # a log line's tick
    for topic in others:
        assert all(m in by_tick[topic][m["tick"]] for m in got[topic]), topic
    return got


def test_a_live_run_serves_the_recordings_channels_and_messages(tmp_path):
    port, path = free_port(), tmp_path / "live.mcap"
    _served_as_recorded(ncs_command("sim", PENDULUM, "--set", "duration=6", "--record", path,
                                    "--live", str(port), "--pace", "2"), port, path)


def test_a_live_run_of_many_loops_serves_each_loops_channels_and_the_networks(tmp_path):
    """`ncs sim --live` of eight loops on a link: every loop's topics and /network's, as recorded."""
    port, path = free_port(), tmp_path / "loops-live.mcap"
    got = _served_as_recorded(ncs_command("sim", "pendulum-8-link", "--set", "duration=4", "--record", path,
                                          "--live", str(port), "--pace", "2"), port, path,
                              state="/loop/7/plant/state", events="/loop/0/events",
                              others=("/network/queue", "/network/packet", "/loop/3/sensor/error"),
                              quiet=("/network/drop",))  # 250 kbit/s: no packet dropped
    assert len(got["/network/queue"]) > 50 and got["/loop/3/sensor/error"]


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


async def _every_state(port: int) -> tuple[list[dict], int | None]:
    """Connect, subscribe to every channel (as the Foxglove app does for a layout), read until the
    server closes: the /plant/state messages, and the close code the server sent (None: none)."""
    ws = await _connect(port)
    states, state_channel = [], None
    try:
        async for frame in ws:
            if isinstance(frame, str):
                op = json.loads(frame)
                if op["op"] == "advertise":
                    state_channel = next(c["id"] for c in op["channels"] if c["topic"] == "/plant/state")
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": c["id"], "channelId": c["id"]} for c in op["channels"]]}))
            elif frame[0] == 0x01 and struct.unpack_from("<I", frame, 1)[0] == state_channel:
                states.append(json.loads(frame[13:]))
    except websockets.ConnectionClosed:
        pass
    close = ws.protocol.close_rcvd
    return states, None if close is None else close.code


@pytest.mark.parametrize("command", ["sim", "up"])
def test_a_viewer_that_waits_for_the_run_gets_every_tick_and_a_normal_close(command):
    """--wait-viewer: the run starts on the viewer's subscription, so the first message a client gets
    is tick 0 however late it connects (without it a client connecting as the server came up
    missed the first ticks); it gets every tick up to the last (the server hands each viewer what
    its queue holds before it stops; it used to drop the queue's tail) and a normal close, code
    1000 (it used to close with no status, 1005); the run's digest is that of `ncs sim`."""
    port = free_port()
    live = ("--live", str(port), "--wait-viewer", "--pace", "4", "--set", "duration=2", "--json")
    args = ncs_command("sim", PENDULUM, *live) if command == "sim" else up_args(new_run_id("viewer"), *live)
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        assert proc.stderr is not None
        said = [proc.stderr.readline() for _ in range(2 if command == "sim" else 1)]
        assert "wait" in said[-1] and "viewer" in said[-1], said  # it says it waits before the client comes
        states, close = asyncio.run(asyncio.wait_for(_every_state(port), 90))
        out, err = proc.communicate(timeout=90)
    finally:
        kill_group(proc)
    assert proc.returncode == 0, err
    summary = json.loads(out)
    assert [s["tick"] for s in states] == list(range(summary["ticks"]))
    assert close == 1000
    assert summary["digest"] == sim("pendulum.toml", "duration=2")["digest"]


# ---- viewers that misbehave, over a bare socket: what websockets' client would not do -------------

def _raw(port: int, small_window: bool = False) -> socket.socket:
    """A TCP connection to the live server (retried while the run starts up); `small_window`: a
    receive buffer of a few kB, so a client that stops reading soon stops the server's sends."""
    for _ in range(600):
        sock = socket.socket()
        if small_window:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        try:
            sock.connect(("127.0.0.1", port))
            return sock
        except OSError:
            sock.close()
            threading.Event().wait(0.05)
    raise AssertionError(f"no server on port {port}")


def _frame(sock: socket.socket) -> tuple[int, bytes]:
    """One frame from the server (unmasked): its opcode and payload."""
    def exactly(n: int) -> bytes:
        data = b""
        while len(data) < n:
            chunk = sock.recv(n - len(data))
            assert chunk, "the server closed the connection"
            data += chunk
        return data

    head = exactly(2)
    n = head[1] & 0x7F
    n = struct.unpack(">H", exactly(2))[0] if n == 126 else struct.unpack(">Q", exactly(8))[0] if n == 127 else n
    return head[0] & 0x0F, exactly(n)


def _subscribe_all(sock: socket.socket) -> None:
    """The opening handshake (offering foxglove.sdk.v1), then a subscription to every channel the
    server advertises, as a masked text frame."""
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall(f"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                 f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                 f"Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n".encode())
    response = b""
    while b"\r\n\r\n" not in response:
        response += sock.recv(1)
    assert response.startswith(b"HTTP/1.1 101"), response
    while True:
        opcode, payload = _frame(sock)
        op = json.loads(payload) if opcode == 1 else {}
        if op.get("op") == "advertise":
            break
    text = json.dumps({"op": "subscribe", "subscriptions": [{"id": c["id"], "channelId": c["id"]}
                                                           for c in op["channels"]]}).encode()
    mask = os.urandom(4)
    sock.sendall(bytes([0x81, 0x80 | 126]) + struct.pack(">H", len(text)) + mask
                 + bytes(b ^ mask[i % 4] for i, b in enumerate(text)))


async def _subscribe_and_leave(port: int) -> None:
    """A real client that subscribes (which starts a run that waits for a viewer) and leaves."""
    ws = await _connect(port)
    async with ws:
        while (op := json.loads(await ws.recv()))["op"] != "advertise":
            pass
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": op["channels"][0]["id"]}]}))


def _misbehave(kind: str, port: int) -> socket.socket:
    """A viewer in place before the run starts: `idle` connects and never says a word (then a real
    client subscribes and leaves, which starts the run), `slow` subscribes to every channel and
    never reads, `deaf` subscribes, reads everything and never answers the close nor closes. The
    socket, for the test to close once the run is over."""
    sock = _raw(port, small_window=kind == "slow")
    if kind == "idle":
        asyncio.run(asyncio.wait_for(_subscribe_and_leave(port), 90))
        return sock
    _subscribe_all(sock)
    if kind == "deaf":
        threading.Thread(target=lambda: all(iter(lambda: sock.recv(1 << 16), b"")), daemon=True).start()
    return sock


# 12,000 ticks as fast as the run goes (a pace it never reaches): several MB of messages, more than
# the kernel's socket buffers hold for a viewer that stops reading
FLOOD = ("--set", "duration=60", "--pace", "1000000", "--json")


def _beside(command: str, kind: str, path, *extra: str) -> dict:
    """`ncs COMMAND` of FLOOD served live and recorded to `path`, waiting for a viewer, beside a
    viewer of `kind` (`_misbehave`): the summary it printed, once it exited 0 (`ncs sim` within
    10 s of finishing its recording, which marks the end of its run)."""
    port = free_port()
    live = ("--live", str(port), "--wait-viewer", "--record", str(path), *FLOOD, *extra)
    run_id = new_run_id("misbehave")
    args = ncs_command("sim", PENDULUM, *live) if command == "sim" else up_args(run_id, *live)
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    sock = None
    try:
        err = Lines(proc.stderr)
        sock = _misbehave(kind, port)
        if command == "sim":
            assert wait_for(lambda: err.has("recorded") or proc.poll() is not None, 90), err.text()
            proc.wait(timeout=10)  # the run is over: the server may hold the process a few seconds, no more
        assert proc.stdout is not None
        out = proc.stdout.read()
        proc.wait(timeout=90)
    finally:
        if sock is not None:
            sock.close()
        kill_group(proc)
    assert proc.returncode == 0, err.text()
    if command == "up":
        assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)
    return dict(json.loads(out))


@pytest.mark.parametrize("kind", ["idle", "slow", "deaf"])
@pytest.mark.parametrize("command", ["sim", "up"])
def test_a_viewer_that_idles_stops_reading_or_ignores_the_close_changes_nothing_of_the_run(command, kind, tmp_path):
    """The run exits 0 with its summary and the digest of `ncs sim` whatever the viewer does: a
    connection that never finishes its handshake is cut, a viewer that stops reading loses its
    oldest messages and is cut after a bounded wait at the end, one that ignores the close is cut
    after a bounded wait for its answer (the first two used to keep `ncs sim --live` alive and make
    `ncs up` report a stall, exit 1, no summary); `ncs sim` exits within 10 s of its run's end."""
    summary = _beside(command, kind, tmp_path / "run.mcap")
    assert summary["ticks"] == 12_000
    assert summary["digest"] == sim("pendulum.toml", "duration=60")["digest"]


def test_the_recorder_may_finish_its_viewers_past_the_stall_timeout(tmp_path):
    """Every tick done, the recorder of `ncs up --live` hands a viewer that stopped reading its
    last messages for DRAIN, then waits CLOSE_WAIT for its close: 3 s with no tick completed, more
    than --stall-timeout 2.5; the launcher allows a live run's recorder FINISH past it, and the
    run is not called stalled."""
    stall = 2.5
    assert DRAIN + CLOSE_WAIT > stall  # what the test is about: the recorder's last wait outlasts the stall timeout
    summary = _beside("up", "slow", tmp_path / "run.mcap", "--stall-timeout", str(stall))
    assert summary["ticks"] == 12_000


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
