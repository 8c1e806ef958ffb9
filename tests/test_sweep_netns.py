"""`ncs sweep --cluster` across two emulated hosts: the scheduler and the sweep in one network
namespace, the only worker in another, linked by a veth pair (the namespaces of
tests/test_zenoh_netns.py; skipped, with the reason, where they cannot be made)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from test_sweep_cluster import in_sessions
from test_zenoh_netns import HOST_A, HOST_B, two_hosts  # noqa: F401  two_hosts is the fixture

from ncs.transport.zenoh import free_port

from support import ROOT, kill_group


@pytest.mark.timeout(240)
def test_a_worker_on_a_second_host(two_hosts: tuple[str, str], tmp_path: Path) -> None:  # noqa: F811
    ns_a, ns_b = two_hosts
    scheduler = f"tcp://{HOST_A}:{free_port()}"
    worker_address = f"tcp://{HOST_B}:{free_port()}"
    dask = [sys.executable, "-m", "dask"]

    def start(ns: str, args: list[str], log: str) -> subprocess.Popen[str]:
        return subprocess.Popen(["ip", "netns", "exec", ns, *args], stdout=subprocess.PIPE,
                                stderr=open(tmp_path / log, "w"), text=True, start_new_session=True, cwd=ROOT)

    procs = [start(ns_a, [*dask, "scheduler", "--host", HOST_A, "--port", scheduler.rsplit(":", 1)[1],
                          "--no-dashboard"], "scheduler.log")]
    try:
        procs.append(start(ns_b, [*dask, "worker", scheduler, "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                                  "--host", HOST_B, "--worker-port", worker_address.rsplit(":", 1)[1],
                                  "--death-timeout", "60"], "worker.log"))
        grid = ["pendulum", "--set", "channel.gamma=0.02:0.1:2", "--set", "duration=2", "--no-record", "--json"]
        local = subprocess.run([sys.executable, "-m", "ncs", "sweep", *grid, "--out", str(tmp_path / "local")],
                               capture_output=True, text=True, timeout=120, cwd=ROOT, check=True)
        # the points wait on the scheduler until the worker has joined
        sweep = start(ns_a, [sys.executable, "-m", "ncs", "sweep", *grid, "--out", str(tmp_path / "remote"),
                             "--cluster", scheduler], "sweep.log")
        procs.append(sweep)
        out, _ = sweep.communicate(timeout=180)
        assert sweep.returncode == 0, (tmp_path / "sweep.log").read_text()
        remote = json.loads(out)
        assert {p["worker"] for p in remote["placement"]} == {worker_address}

        def digests(folder: str) -> list[str]:
            return [r["digest"] for r in json.loads((tmp_path / folder / "sweep.json").read_text())["rows"]]

        assert json.loads(local.stdout)["points"] and digests("remote") == digests("local")
    finally:
        sessions = {p.pid for p in procs}
        for proc in reversed(procs):
            kill_group(proc)  # type: ignore[arg-type]
    assert not in_sessions(sessions)
