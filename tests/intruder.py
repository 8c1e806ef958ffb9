"""A hostile local user against a running `ncs up`, for tests/test_up_hostile.py.

It holds what any local user can read: the run id and, from the roles' command lines in /proc,
the endpoints of the router and of the roles' own listeners; never the run's secret.

    python tests/intruder.py outsider RUN_ID
        tries to open a session to each of those endpoints, as a passive subscriber to the whole
        run (`ncs/<run>/**`) would; prints {endpoint: "joined" | "refused"}.

    INTRUDER_LOGIN=<router login> python tests/intruder.py insider RUN_ID SECONDS
        with the router's login (say it leaked) but still not the secret: for `seconds`, once the
        run's frames flow, it forges a "done" summary on a made-up role's status key and on the
        recorder's, a STOP with the run's tag on every frame and log key and on the control key,
        frames of a future tick, every message it overhears replayed on its own key, and a role's
        liveliness token come and gone. Prints what it sent as JSON: {attack: count}.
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
from ncs.transport import zenoh as zt

ROLES = ("plant", "sensor", "channel", "controller", "recorder")
FORGED_SUMMARY = {"role": "recorder", "state": "done", "ready": True,
                  "summary": {"digest": "0000000000000000", "verdict": "forged", "checks": []}}


def endpoints_of(run_id: str, timeout: float = 30.0) -> list[str]:
    """The --connect and --listen endpoints on the command lines of the run's roles (world-readable),
    the router's first."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found: dict[str, None] = {}
        for pid in filter(str.isdigit, os.listdir("/proc")):
            try:
                args = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace").split("\0")
            except OSError:
                continue
            if run_id in args and "--connect" in args:
                found[args[args.index("--connect") + 1]] = None
                found.update((args[i + 1], None) for i, a in enumerate(args[:-1]) if a == "--listen")
        if found:
            return list(found)
        time.sleep(0.02)
    raise SystemExit(f"no role of run {run_id} found in /proc")


def join(endpoint: str, login: str | None) -> zenoh.Session:
    conf = zt.config("client", [], [endpoint])
    return zt.open_session(conf, f"intruder at {endpoint}", login)


def outsider(run_id: str) -> dict[str, str]:
    seen = {}
    for endpoint in endpoints_of(run_id):
        try:
            session = join(endpoint, None)
        except zt.TransportError:
            seen[endpoint] = "refused"
            continue
        spy = session.declare_subscriber(f"ncs/{run_id}/**", lambda _: time.sleep(0.01))  # slow on purpose
        time.sleep(0.5)
        spy.undeclare()
        session.close()
        seen[endpoint] = "joined"
    return seen


def insider(run_id: str, seconds: float) -> dict[str, int]:
    session = join(endpoints_of(run_id)[0], os.environ["INTRUDER_LOGIN"])
    heard: dict[str, bytes] = {}
    lock = threading.Lock()

    def overhear(sample: zenoh.Sample) -> None:
        with lock:
            heard[str(sample.key_expr)] = sample.payload.to_bytes()

    # what it overhears, to replay: statuses and one role's log batches. Not `ncs/<run>/**`: with
    # the login, a slow subscriber to every frame can hold the router's queues (see docs/distributed.md)
    spies = [session.declare_subscriber(f"ncs/{run_id}/{topic}", overhear) for topic in ("*/status", "plant/log")]
    tag = codec.run_tag(run_id)  # sha256 of the public run id: anyone can compute it
    future = codec.encode_bundle(tag, codec.PLANT, [(10**6, PlantFrame((0.0, 0.0), (0.0,)), 0.0)])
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
    if sys.argv[1] == "outsider":
        print(json.dumps(outsider(sys.argv[2])))
    else:
        print(json.dumps(insider(sys.argv[2], float(sys.argv[3]))))
