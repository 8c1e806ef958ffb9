"""`ncs sweep --cluster`: a real Dask scheduler and two workers, each its own OS process on its own
free ports; every digest equals a run on this machine, and a worker killed mid-sweep costs no row.

Each process starts in a session of its own and its whole group is killed at teardown (a worker's
nanny, its worker process and any `ncs up` it started); none may be left."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from ncs.transport.zenoh import free_port

from support import ROOT, kill_group, wait_for

GRID = ("--set", "channel.gamma=0.02:0.1:2", "--seeds", "2")


def in_sessions(sessions: set[int]) -> list[str]:
    """Live processes in any of these sessions (all of a test's processes start one of their own)."""
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(") ", 1)[1].split()
        except (OSError, IndexError):
            continue
        if fields[0] != "Z" and int(fields[3]) in sessions:
            found.append(pid)
    return found


@dataclass
class Dask:
    address: str
    workers: dict[str, subprocess.Popen[str]]  # worker address -> its `dask worker` process


def _start(args: list[str], log: Path, procs: list[subprocess.Popen[str]]) -> subprocess.Popen[str]:
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=open(log, "w"), text=True,
                            start_new_session=True, cwd=ROOT)
    procs.append(proc)
    return proc


def start_dask(tmp: Path, procs: list[subprocess.Popen[str]], workers: int = 2, host: str = "127.0.0.1",
               worker_prefix: tuple[str, ...] = ()) -> Dask:
    """`dask scheduler` and `workers` x `dask worker --nworkers 1 --nthreads 1`, no dashboard, once
    every worker has joined; `worker_prefix` runs a worker elsewhere (e.g. `ip netns exec NS`)."""
    from distributed import Client

    address = f"tcp://{host}:{free_port()}"
    port = address.rsplit(":", 1)[1]
    dask = [sys.executable, "-m", "dask"]
    _start([*dask, "scheduler", "--host", host, "--port", port, "--no-dashboard"], tmp / "scheduler.log", procs)
    started: dict[str, subprocess.Popen[str]] = {}
    for i in range(workers):
        worker_host = host if not worker_prefix else worker_prefix[-1]
        worker_port = free_port()
        args = [*dask, "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                "--host", worker_host, "--worker-port", str(worker_port), "--resources", "cores=1",
                "--name", f"w{i}", "--death-timeout", "60"]
        started[f"tcp://{worker_host}:{worker_port}"] = _start([*worker_prefix[:-1], *args], tmp / f"worker{i}.log",
                                                              procs)
    with Client(address, timeout=30) as client:
        client.wait_for_workers(workers, timeout=60)
    return Dask(address, started)


@pytest.fixture
def procs() -> Iterator[list[subprocess.Popen[str]]]:
    """The test's processes, each in its own session: killed as groups, and checked gone."""
    started: list[subprocess.Popen[str]] = []
    try:
        yield started
    finally:
        sessions = {p.pid for p in started}
        for proc in reversed(started):
            kill_group(proc)  # type: ignore[arg-type]
        assert wait_for(lambda: not in_sessions(sessions), 10), in_sessions(sessions)


def sweep_cmd(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "ncs", "sweep", "pendulum", *GRID, "--out", str(out), "--json", *extra]


def run_sweep(out: Path, procs: list[subprocess.Popen[str]], *extra: str, timeout: float = 240) -> dict:
    proc = subprocess.Popen(sweep_cmd(out, *extra), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, cwd=ROOT)
    procs.append(proc)
    stdout, stderr = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, stderr
    return {**json.loads(stdout), "table": json.loads((out / "sweep.json").read_text())}


def digests(result: dict) -> dict[tuple[float, int], str]:
    return {(r["channel.gamma"], r["seed"]): r["digest"] for r in result["table"]["rows"]}


@pytest.mark.timeout(300)
@pytest.mark.parametrize("runner", ["sim", "up"])
def test_a_sweep_on_two_workers_gives_the_local_digests(tmp_path: Path, procs, runner: str) -> None:
    dask = start_dask(tmp_path, procs)
    local = run_sweep(tmp_path / "local", procs, "--set", "duration=2", "--no-record")
    remote = run_sweep(tmp_path / "shared", procs, "--set", "duration=2", "--cluster", dask.address,
                       "--runner", runner)
    assert len(digests(local)) == 4
    assert digests(remote) == digests(local)
    rows = remote["table"]["rows"]
    assert [(r["channel.gamma"], r["seed"]) for r in rows] == sorted(digests(local))  # grid order
    assert {p["worker"] for p in remote["placement"]} <= set(dask.workers)
    assert all(p["retries"] == 0 for p in remote["placement"])
    # every recording the workers wrote to the shared folder replays to its row
    from ncs.record.analysis import analyze

    for row in rows:
        assert analyze(row["mcap"]).summary.digest == row["digest"]


def busy_worker(client, timeout: float) -> str:  # type: ignore[no-untyped-def]
    """The first worker the scheduler has a point of the sweep running on."""
    found: list[str] = []

    def running() -> bool:
        found.extend(w for w, keys in client.processing().items() if any(str(k).startswith("ncs-sweep-") for k in keys))
        return bool(found)

    assert wait_for(running, timeout, step=0.1), "no point started"
    return found[0]


@pytest.mark.timeout(300)
def test_a_worker_killed_mid_sweep_costs_no_row(tmp_path: Path, procs) -> None:
    dask = start_dask(tmp_path, procs)
    long = ("--set", "duration=400", "--no-record")  # 80,000 ticks: a point runs for seconds
    local = run_sweep(tmp_path / "local", procs, *long, "-j", "2")
    proc = subprocess.Popen(sweep_cmd(tmp_path / "cluster", *long, "--cluster", dask.address),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, cwd=ROOT)
    procs.append(proc)
    from distributed import Client

    with Client(dask.address, timeout=10) as client:
        victim = busy_worker(client, 60)
        os.killpg(dask.workers[victim].pid, signal.SIGKILL)  # the whole host: nanny, worker, what it started
    stdout, stderr = proc.communicate(timeout=240)
    assert proc.returncode == 0, stderr
    result = json.loads(stdout)
    table = json.loads((tmp_path / "cluster" / "sweep.json").read_text())
    assert not table["partial"] and len(table["rows"]) == 4 and not any(r["error"] for r in table["rows"])
    assert {(r["channel.gamma"], r["seed"]): r["digest"] for r in table["rows"]} == digests(local)
    retried = [p for p in result["placement"] if p["retries"]]
    assert retried and result["retries"] == sum(p["retries"] for p in retried)
    survivor = next(w for w in dask.workers if w != victim)
    assert all(p["worker"] == survivor for p in retried)
