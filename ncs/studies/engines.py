"""Where a sweep's points run: in this process, in a local pool of processes, or on a Dask cluster.

Pool processes are started with "spawn" (never fork: a forked child would inherit whatever
sessions or threads the parent holds) and ignore Ctrl-C themselves: the sweep asks them to stop
through a shared event, so a point stops between ticks and its recording is finished.

On a cluster every point is one Dask task. A worker needs only `pip install ncs`: a task carries
the scenario's data and text, a shipped FMU (`fmus/<name>`) is built on the worker from the
package's own sources, and a user's .fmu and the recordings are paths every worker must see at
the same place (shared storage). A worker lost mid-task is the scheduler's to handle: it starts
the task again elsewhere (up to `distributed.scheduler.allowed-failures` times) and counts it;
the sweep reports that count per row. Realtime points take one `cores` resource each, so a worker
runs at most as many as it has cores (`dask worker --resources cores=N`), and their timing holds.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import socket
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from ncs.errors import RunError
from ncs.studies.points import run_point
from ncs.studies.sweep import Outcome, Task, failed_row, scenario_of

CORES = "cores"  # the Dask worker resource a realtime point takes one of


def make(runner: str, jobs: int, cluster: str | None, stopped: Any) -> Inline | Pool | Cluster:
    """The engine of a sweep: a Dask `cluster` if given, else `jobs` local processes, else this one."""
    import secrets

    if cluster is not None:
        return Cluster(cluster, runner, secrets.token_hex(4))
    if jobs > 1:
        return Pool(runner, jobs)
    return Inline(runner, stopped)


def _here() -> tuple[str, str]:
    return f"process {os.getpid()}", socket.gethostname()


class Inline:
    """Each point in this process, one per `collect`; `stopped` is the sweep's own flag."""

    def __init__(self, runner: str, stopped: Any) -> None:
        self.runner, self.stopped = runner, stopped
        self.queue: list[Task] = []

    def submit(self, tasks: list[Task]) -> None:
        self.queue = list(tasks)

    def collect(self, timeout: float) -> list[Outcome]:
        if not self.queue:
            return []
        task = self.queue.pop(0)
        return [Outcome(task.index, run_point(task, self.runner, self.stopped), *_here())]

    def running(self) -> int:
        return 0

    def stop(self) -> None:
        pass  # `stopped` is already true: the next point sees it

    def close(self) -> None:
        pass


# ---- a local pool -------------------------------------------------------------------------------

_pool_stop: Any = None  # the pool's shared event, in each pool process
_pool_signalled = False  # a Ctrl-C reached this pool process (a terminal signals the whole group)


def _pool_start(event: Any) -> None:
    global _pool_stop
    _pool_stop = event
    signal.signal(signal.SIGINT, _pool_note)  # a KeyboardInterrupt here would break the pool mid-tick


def _pool_note(signum: int, frame: object) -> None:
    global _pool_signalled
    _pool_signalled = True


def _pool_stopped() -> bool:
    return _pool_signalled or bool(_pool_stop is not None and _pool_stop.is_set())


def _pool_point(task: Task, runner: str) -> tuple[dict[str, Any], str, str]:
    return (run_point(task, runner, _pool_stopped), *_here())


def _pool_hint(exc: Exception) -> str:
    """What to do about a pool broken at its start: each spawned process imports the calling
    script again, which without a main guard calls the sweep again."""
    if not isinstance(exc, BrokenProcessPool):
        return ""
    return (" (a script that sweeps with jobs > 1 must call ncs.sweep under `if __name__ == \"__main__\":`, "
            "since each process it spawns imports the script again)")


class Pool:
    """A pool of `jobs` spawned processes on this machine (`ncs sweep -j N`)."""

    def __init__(self, runner: str, jobs: int) -> None:
        context = multiprocessing.get_context("spawn")
        self.runner, self.jobs = runner, jobs
        self.event = context.Event()
        self.executor = ProcessPoolExecutor(jobs, mp_context=context, initializer=_pool_start, initargs=(self.event,))
        self.pending: dict[Future[Any], Task] = {}

    def submit(self, tasks: list[Task]) -> None:
        self.pending = {self.executor.submit(_pool_point, t, self.runner): t for t in tasks}

    def collect(self, timeout: float) -> list[Outcome]:
        done, _ = wait(self.pending, timeout, return_when=FIRST_COMPLETED)
        out = []
        for future in done:
            task = self.pending.pop(future)
            try:
                row, worker, host = future.result()
            except Exception as exc:  # noqa: BLE001  a pool process that died: that point's failed row
                row, (worker, host) = failed_row(task, f"{type(exc).__name__}: {exc}{_pool_hint(exc)}"), _here()
            out.append(Outcome(task.index, row, worker, host))
        return out

    def running(self) -> int:
        return min(self.jobs, len(self.pending))

    def stop(self) -> None:
        self.event.set()

    def close(self) -> None:
        self.executor.shutdown(wait=True, cancel_futures=True)


# ---- a Dask cluster -----------------------------------------------------------------------------

_stopped_sweeps: set[str] = set()  # in a worker: the sweeps whose client asked their points to stop


def _note_stop(sweep_id: str) -> None:
    _stopped_sweeps.add(sweep_id)


def _ignore_ctrl_c() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # run on a worker's main thread (its event loop)


def _cluster_point(task: Task, runner: str, sweep_id: str) -> tuple[dict[str, Any], str, str]:
    from distributed import get_worker

    row = run_point(task, runner, lambda: sweep_id in _stopped_sweeps)
    return row, get_worker().address, socket.gethostname()


def parse_cluster(address: str) -> int | None:
    """`local` or `local:N` -> N worker processes (None: one per core); a scheduler address -> None too,
    told apart by `is_local`."""
    _, _, n = address.partition(":")
    if not n:
        return None
    if not n.isdigit() or int(n) < 1:
        raise RunError(f"--cluster {address!r}: local:N takes a whole number of workers N >= 1, e.g. local:2")
    return int(n)


def is_local(address: str) -> bool:
    return address == "local" or address.startswith("local:")


def _retries_on_scheduler() -> Any:
    """How often each task was running on a worker that died: its retries. Made here, not at module
    level, so that cloudpickle sends it by value: the scheduler need not have ncs installed."""

    def retries(keys: list[str], dask_scheduler: Any = None) -> dict[str, int]:
        tasks = dask_scheduler.tasks
        return {k: tasks[k].suspicious for k in keys if k in tasks}

    return retries


_retries = _retries_on_scheduler()


class Cluster:
    """Every point a task on a Dask scheduler: `address` (tcp://host:port), or `local[:N]` for a
    LocalCluster of N single-threaded worker processes on this machine."""

    def __init__(self, address: str, runner: str, sweep_id: str) -> None:
        from distributed import Client, LocalCluster

        self.runner, self.sweep_id = runner, sweep_id
        self.local: Any = None
        try:
            if is_local(address):
                n = parse_cluster(address) or os.cpu_count() or 1
                self.local = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                          dashboard_address=None, resources={CORES: 1})
                self.client = Client(self.local)
                # its workers are in this terminal's process group: a Ctrl-C would end them mid-point
                # (recordings unfinished); the sweep stops their points itself
                self.client.run(_ignore_ctrl_c)
            else:
                self.client = Client(address, timeout=30)
        except OSError as exc:
            self.close()
            raise RunError(f"--cluster {address}: cannot reach the Dask scheduler ({exc}); is `dask scheduler` "
                           "running there, and the address its tcp://HOST:PORT?") from None
        self.address = address
        self.futures: dict[Any, Task] = {}
        self._running = 0
        self._running_at = 0.0

    def submit(self, tasks: list[Task]) -> None:
        from distributed import as_completed

        realtime = {t.index for t in tasks if scenario_of(t).clock.mode == "realtime"}
        if realtime:
            self._check_cores()
        for task in tasks:
            resources = {CORES: 1} if task.index in realtime else None
            future = self.client.submit(_cluster_point, task, self.runner, self.sweep_id, resources=resources,
                                        key=f"ncs-sweep-{self.sweep_id}-{task.index}")
            self.futures[future] = task
        self.completed = as_completed(list(self.futures))

    def _check_cores(self) -> None:
        workers = self.client.scheduler_info()["workers"]
        if not any(w.get("resources", {}).get(CORES) for w in workers.values()):
            raise RunError(f"--cluster {self.address}: realtime points run one per core, and no worker declares "
                           f"cores; start the workers with `dask worker … --resources {CORES}=N` (N its cores)")

    def collect(self, timeout: float) -> list[Outcome]:
        deadline = time.monotonic() + timeout
        while not self.completed.has_ready() and time.monotonic() < deadline and not self.completed.is_empty():
            time.sleep(0.02)
        batch = self.completed.next_batch(block=False) if self.completed.has_ready() else []
        if not batch:
            return []
        retries = self.client.run_on_scheduler(_retries, [f.key for f in batch])
        out = []
        for future in batch:
            task = self.futures[future]
            if future.status == "finished":
                row, worker, host = future.result()
            else:  # lost with too many workers (KilledWorker), or cancelled
                row, worker, host = failed_row(task, f"{type(future.exception()).__name__}: {future.exception()}"), "", ""
            out.append(Outcome(task.index, row, worker, host, retries.get(future.key, 0)))
            future.release()
        return out

    def running(self) -> int:
        """Points being run by a worker now (asked of the scheduler at most once a second)."""
        now = time.monotonic()
        if now - self._running_at > 1.0:
            prefix = f"ncs-sweep-{self.sweep_id}-"
            processing = self.client.processing()
            self._running = sum(str(k).startswith(prefix) for keys in processing.values() for k in keys)
            self._running_at = now
        return self._running

    def stop(self) -> None:
        self.client.run(_note_stop, self.sweep_id)

    def close(self) -> None:
        client = getattr(self, "client", None)
        if client is not None:
            client.cancel(list(getattr(self, "futures", ())))
            client.close()
        if self.local is not None:
            self.local.close()
