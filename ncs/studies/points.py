"""One point of a sweep, run where it is sent (inline, a pool process, a Dask worker): its table row.

`--runner sim` runs the point in this process (`ncs.runtime.local.simulate`, what `ncs.simulate` runs); `--runner up` runs
it as `ncs up` does on one machine, every role its own process over Zenoh, through a child
`python -P -m ncs up … --json` (its own run id; the launcher picks its own free ports). Both
give the same digest for the same point. A point that fails becomes a failed row with its
error, never an exception out of here: the sweep goes on. A stop request (Ctrl-C of the sweep)
is seen between ticks, so a recording in flight is finished, with the reason in its end record.
"""

from __future__ import annotations

import json
import secrets
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ncs.errors import RunError
from ncs.scenario import Scenario
from ncs.studies.sweep import NOT_RUN, Task, failed_row, loops_row, row_of, scenario_of
from ncs.verdict.summary import LoopsSummary, RunSummary

if TYPE_CHECKING:
    from ncs.scheme.design import Design

RUNNERS = ("sim", "up")
STOP_EVERY = 256  # ticks between two looks at the stop flag: a few µs a look, against ~20 µs a tick
UP_GRACE = 10.0  # s `ncs up` has after SIGINT to stop its roles and finish its recording


class PointStopped(Exception):
    """The sweep was stopped while this point ran."""


def run_point(task: Task, runner: str, stopped: Callable[[], bool]) -> dict[str, Any]:
    """The point's row: a run's row, or a failed row saying why (a stopped point says where it stopped)."""
    if stopped():
        return failed_row(task, NOT_RUN)
    try:
        return run_sim(task, stopped) if runner == "sim" else run_up(task, stopped)
    except PointStopped as exc:
        return failed_row(task, str(exc))
    except Exception as exc:  # noqa: BLE001  any failure of one point is that point's row, not the sweep's end
        return failed_row(task, f"{type(exc).__name__}: {exc}")


def run_sim(task: Task, stopped: Callable[[], bool]) -> dict[str, Any]:
    """The point in this process, recorded to its MCAP when it has one."""
    from ncs.plants.model import design_for
    from ncs.runtime.local import simulate

    def check(tick: int, frames: dict[str, object]) -> None:
        # after the recorder: a stop ends the run between two whole ticks
        if tick % STOP_EVERY == 0 and stopped():
            raise PointStopped(f"stopped with the sweep at tick {tick}")

    sc = scenario_of(task)
    cpu = time.process_time()
    design = design_for(sc)
    if sc.network.shared or sc.loop:  # many loops, or one on a shared network
        return {**loops_row(task, run_loops(design, stopped)), "cpu_seconds": time.process_time() - cpu}
    result = simulate(design, [check], record=task.record, text=task.text)  # a file finished however it ends
    # CPU time beside the sweep's wall time says what a shared machine's load did to it
    return {**row_of(task, result.summary), "cpu_seconds": time.process_time() - cpu}


def run_loops(design: Design, stopped: Callable[[], bool]) -> LoopsSummary:
    """A point of many loops on one network (ncs.runtime.local.simulate_network), unrecorded (the
    sweep refuses to record one: ncs.studies.sweep.check_recordings); a stop is seen before it
    starts (it runs to its end: no tick hook)."""
    from ncs.runtime.local import simulate_network

    if stopped():
        raise PointStopped("stopped with the sweep before it started")
    return simulate_network(design).summary


def up_timeout(sc: Scenario) -> float:
    """Seconds an `ncs up` of this point may take: two minutes to start and stop, and the run at a
    tenth of the speed measured on a 2-core machine (3,500 ticks/s), or twice its real time."""
    run = 2 * sc.duration if sc.clock.mode == "realtime" else sc.ticks / 350
    return 120.0 + run


def run_up(task: Task, stopped: Callable[[], bool]) -> dict[str, Any]:
    """The point through `ncs up` in a child process: every role its own process, as on one machine."""
    sc = scenario_of(task)
    run_id = f"sweep-{task.index}-{secrets.token_hex(4)}"
    with tempfile.TemporaryDirectory(prefix="ncs-point-") as tmp:
        file = Path(tmp) / "scenario.json"
        file.write_text(task.scenario)  # the point's validated scenario, its JSON (ncs.scenario.read_file)
        # -P: the worker's working directory is not on the path, only the installed ncs is
        command = [sys.executable, "-P", "-m", "ncs", "up", str(file), "--json", "--run-id", run_id,
                   # points run side by side: each loop on the same one CPU would pile up there
                   "--allow-violations", "--placement", "off",
                   # "" records nothing; a JSON string is a TOML string
                   "--set", f"record.mcap={json.dumps(task.record or '')}"]
        # in the caller's process group: whatever ends the worker's group ends this run too
        proc = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, cwd=tmp)
        out, err = _wait(proc, up_timeout(sc), stopped)
    if proc.returncode != 0:
        tail = "\n".join(err.strip().splitlines()[-6:])
        if proc.returncode == 130:
            raise PointStopped(f"stopped with the sweep (ncs up, run {run_id}): {tail}")
        raise RunError(f"ncs up (run {run_id}) exited {proc.returncode}:\n{tail}")
    summary = RunSummary.from_dict(json.loads(out))  # `ncs up --json`, read back
    assert summary.transport is not None  # `ncs up` always says how it ran
    return {**row_of(task, summary), "cpu_seconds": sum(summary.transport.cpu_s.values())}


def _wait(proc: subprocess.Popen[str], timeout: float, stopped: Callable[[], bool]) -> tuple[str, str]:
    """Its output once it exits; a stop or the timeout sends SIGINT (the launcher then stops every
    role and finishes the recording), and SIGKILL after UP_GRACE."""
    deadline = time.monotonic() + timeout
    interrupted_at: float | None = None
    now = time.monotonic()
    while True:
        try:
            out, err = proc.communicate(timeout=0.5)
            break
        except subprocess.TimeoutExpired:
            pass
        now = time.monotonic()
        if interrupted_at is None and (stopped() or now > deadline):
            proc.send_signal(signal.SIGINT)
            interrupted_at = now
        elif interrupted_at is not None and now - interrupted_at > UP_GRACE:
            proc.kill()
            out, err = proc.communicate()
            break
    if now > deadline and not stopped():
        raise RunError(f"ncs up did not finish within {timeout:.0f} s (stopped); stderr:\n{err[-2000:]}")
    return out, err
