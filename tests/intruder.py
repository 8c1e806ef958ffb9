"""A hostile local user against a running `ncs up`, for tests/test_up_hostile.py.

It holds only what any local user can read: the run id and, from the roles' command lines in
/proc, the router's endpoint; never the run's secret. For `seconds` it forges, as the issue found
them, once the run's frames flow: a "done" summary on a made-up role's status key and on the recorder's, a STOP with the
run's tag on every frame and log key and on the control key, frames of a future tick, every
message it overhears replayed on its own key, and a role's liveliness token come and gone.
Prints what it sent as JSON: {attack: count}.

    python tests/intruder.py RUN_ID SECONDS
"""

from __future__ import annotations

import json
import os
import sys
import threading
import time
from pathlib import Path

import zenoh

from ncs.roles.frames import PlantFrame
from ncs.transport import codec

ROLES = ("plant", "sensor", "channel", "controller", "recorder")
FORGED_SUMMARY = {"role": "recorder", "state": "done", "ready": True,
                  "summary": {"digest": "0000000000000000", "verdict": "forged", "checks": []}}


def router_of(run_id: str, timeout: float = 30.0) -> str:
    """The --connect endpoint on the command line of one of the run's roles (world-readable)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for pid in filter(str.isdigit, os.listdir("/proc")):
            try:
                args = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace").split("\0")
            except OSError:
                continue
            if run_id in args and "--connect" in args:
                return args[args.index("--connect") + 1]
        time.sleep(0.02)
    raise SystemExit(f"no role of run {run_id} found in /proc")


def attack(run_id: str, seconds: float) -> dict[str, int]:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([router_of(run_id)]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(conf)
    heard: dict[str, bytes] = {}
    lock = threading.Lock()

    def overhear(sample: zenoh.Sample) -> None:
        with lock:
            heard[str(sample.key_expr)] = sample.payload.to_bytes()

    # what it overhears, to replay: statuses and one role's log batches. Not `ncs/<run>/**`: a
    # subscriber to every frame deadlocks the run (left for its own fix; see docs/distributed.md)
    spies = [session.declare_subscriber(f"ncs/{run_id}/{topic}", overhear) for topic in ("*/status", "plant/log")]
    tag = codec.run_tag(run_id)  # sha256 of the public run id: anyone can compute it
    future = codec.encode_bundle(tag, [(codec.encode(PlantFrame((0.0, 0.0), (0.0,)), tag, 10**6), 0.0)])
    sent = dict.fromkeys(("forged_summary", "stop", "future_tick", "replayed", "liveliness"), 0)
    started = time.monotonic() + 60
    while not any(k.endswith("/log") for k in list(heard)):  # the run is under way
        if time.monotonic() > started:
            raise SystemExit(f"run {run_id} never sent a frame")
        time.sleep(0.01)
    deadline = time.monotonic() + seconds
    try:
        while time.monotonic() < deadline:
            for key in (f"ncs/{run_id}/evil/status", f"ncs/{run_id}/recorder/status"):
                session.put(key, json.dumps(FORGED_SUMMARY).encode())
                sent["forged_summary"] += 1
            session.put(f"ncs/{run_id}/launcher/ctl", json.dumps({"run": run_id, "cmd": "stop"}).encode())
            for role in ROLES:
                for topic in ("frame", "log"):
                    session.put(f"ncs/{run_id}/{role}/{topic}", codec.encode_stop(tag))
                    sent["stop"] += 1
                session.put(f"ncs/{run_id}/{role}/frame", future)
                sent["future_tick"] += 1
            with lock:
                overheard = list(heard.items())
            for key, payload in overheard:  # sealed by the rightful sender, but already seen
                session.put(key, payload)
                sent["replayed"] += 1
            token = session.liveliness().declare_token(f"ncs/{run_id}/plant/alive")
            token.undeclare()
            sent["liveliness"] += 1
            time.sleep(0.05)
    finally:
        for spy in spies:
            spy.undeclare()
        session.close()
    return sent


if __name__ == "__main__":
    print(json.dumps(attack(sys.argv[1], float(sys.argv[2]))))
