"""Measure: does a live viewer get every tick of `ncs up --live --wait-viewer`, and which close?

Each of RUNS runs `ncs up SCENARIO --json --live PORT --wait-viewer` (a free port each time, held
to real time) beside one real client (websockets) that connects, subscribes to every channel the
server advertises (which starts the run) and reads until the server closes. Per run: the exit
code, how many of the run's ticks the client got a /plant/state message for, and the close code
the server sent (None: it sent no close frame); then how many runs delivered every tick.

    python tools/live_tail.py [RUNS] [--ncs COMMAND] [--scenario scenarios/pendulum.toml]

`--ncs` runs another installation's `ncs` (e.g. another checkout's venv/bin/ncs) to compare.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import shlex
import socket
import struct
import subprocess
import sys
from pathlib import Path

import websockets

ROOT = Path(__file__).resolve().parent.parent
SUBPROTOCOLS = [websockets.Subprotocol("foxglove.sdk.v1")]
TIMEOUT = 300.0  # s a run may take, start-up and close included, before the tool gives up on it


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


async def viewer(port: int) -> tuple[set[int], int | None]:
    """Connect (retrying while the run starts up), subscribe to everything, read to the close:
    the ticks of the /plant/state messages received, and the close code received."""
    for _ in range(2400):
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, max_size=None)
            break
        except OSError:
            await asyncio.sleep(0.05)
    else:
        raise SystemExit(f"no server on port {port}")
    topics: dict[int, str] = {}
    ticks: set[int] = set()
    try:
        async for frame in ws:
            if isinstance(frame, str):
                op = json.loads(frame)
                if op["op"] == "advertise":
                    topics.update({c["id"]: c["topic"] for c in op["channels"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": c["id"], "channelId": c["id"]} for c in op["channels"]]}))
            elif frame[0] == 0x01 and topics.get(struct.unpack_from("<I", frame, 1)[0]) == "/plant/state":
                ticks.add(json.loads(frame[13:])["tick"])
    except websockets.ConnectionClosed:
        pass
    close = ws.protocol.close_rcvd
    return ticks, None if close is None else close.code


def one_run(ncs: list[str], scenario: str) -> tuple[int, int, int | None, int | None]:
    """(exit code, ticks received, ticks the run had or None if it printed no summary, close code)."""
    port = free_port()
    proc = subprocess.Popen([*ncs, "up", scenario, "--json", "--live", str(port), "--wait-viewer"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        ticks, close = asyncio.run(asyncio.wait_for(viewer(port), TIMEOUT))
        out, _ = proc.communicate(timeout=TIMEOUT)
    finally:
        proc.kill()
        proc.wait()
    planned = json.loads(out)["ticks"] if proc.returncode == 0 else None
    return proc.returncode, len(ticks), planned, close


def main(runs: int, ncs: list[str], scenario: str) -> None:
    whole = 0
    for i in range(runs):
        code, got, planned, close = one_run(ncs, scenario)
        whole += got == planned
        print(f"run {i + 1}: exit {code}, received {got} of {planned} ticks, close code {close}", flush=True)
    print(f"{whole} of {runs} runs delivered every tick")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", type=int, nargs="?", default=10)
    parser.add_argument("--ncs", default=f"{shlex.quote(sys.executable)} -m ncs",
                        help="the ncs command to measure (default: this interpreter's -m ncs)")
    parser.add_argument("--scenario", default="scenarios/pendulum.toml")
    args = parser.parse_args()
    main(args.runs, shlex.split(args.ncs), args.scenario)
