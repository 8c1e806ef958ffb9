"""`ncs up` with its recorder process: the MCAP replays to what the run printed, and survives
the recorder being stopped or killed mid-run; the FMU plant runs distributed too."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pytest

from ncs import scenario
from ncs.errors import INCOMPLETE
from ncs.plants.model import design_for
from ncs.record.analysis import analyze
from ncs.runtime.local import simulate

from support import ENDLESS, ROOT, Lines, leftovers, ncs, new_run_id, role_pid, started, up_args, wait_for


def _up(run_id: str, *sets: str, scenario_file: str | None = None, timeout: float = 90) -> dict:
    args = up_args(run_id, "--json", *[a for s in sets for a in ("--set", s)],
                   **({"scenario": scenario_file} if scenario_file else {}))
    with started(args) as proc:
        out, err = proc.communicate(timeout=timeout)
        assert proc.returncode == 0, err
    assert not leftovers(run_id)
    return json.loads(out)


@pytest.mark.timeout(120)
def test_analyze_of_an_up_recording_gives_what_up_printed(tmp_path: Path) -> None:
    path = tmp_path / "up.mcap"
    printed = _up(new_run_id("rec"), f'record.mcap="{path}"', "duration=10")
    a = analyze(path)
    assert not a.recording.cut
    for key in ("R_s", "packets", "payload_bits", "digest", "checks"):
        assert a.summary.to_dict()[key] == printed[key], key


@pytest.mark.timeout(120)
def test_fmu_pendulum_runs_distributed_with_the_digest_of_sim() -> None:
    path = str(ROOT / "scenarios" / "fmu-pendulum.toml")
    sc, _ = scenario.load(path, ["channel.gamma=0.05"])
    printed = _up(new_run_id("fmu"), "channel.gamma=0.05", scenario_file=path)
    assert printed["digest"] == simulate(design_for(sc)).summary.digest
    assert printed["ok"]


@pytest.mark.timeout(120)
@pytest.mark.parametrize("target,sig", [("recorder", signal.SIGTERM), ("recorder", signal.SIGKILL),
                                        ("launcher", signal.SIGINT)])  # Ctrl-C goes to the launcher
def test_recorder_stopped_mid_run_leaves_a_readable_file(target: str, sig: signal.Signals, tmp_path: Path) -> None:
    path = tmp_path / "cut.mcap"
    run_id = new_run_id(f"rec-{sig.name.lower()}")
    with started(up_args(run_id, "--set", f'record.mcap="{path}"', *ENDLESS)) as proc:
        err = Lines(proc.stderr)
        assert wait_for(lambda: err.has("started") or proc.poll() is not None, 30), err.text()
        # wait until several chunks (0.5 s of run time each) are on disk
        assert wait_for(lambda: path.exists() and path.stat().st_size > 200_000, 30), err.text()
        pid = role_pid(run_id, "recorder") if target == "recorder" else proc.pid
        assert pid is not None
        os.kill(pid, sig)
        proc.wait(timeout=15)
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)
    a = analyze(path)  # reads whatever was written, to the damage if there is one
    assert a.summary.ticks > 100
    assert a.recording.cut == (sig == signal.SIGKILL)  # a stopped recorder finishes its file
    # what a script sees: less than the whole run is never exit 0, and the file's state is typed
    done = ncs("analyze", path, "--json", check=False)
    assert done.returncode == INCOMPLETE and "less than the whole run" in done.stderr, done.stderr
    f = json.loads(done.stdout)["file"]
    assert f["complete"] is False and f["partial"] is False and f["cut"] is (sig == signal.SIGKILL)
    assert f["end"] is None if sig == signal.SIGKILL else f["end"]["complete"] is False


@pytest.mark.timeout(120)
def test_up_records_where_record_says_and_prints_the_path(tmp_path: Path) -> None:
    # `ncs up --record PATH` as `ncs sim --record PATH`: the placeholders filled in, the path printed
    run_id = new_run_id("recopt")
    template = tmp_path / "runs" / "{name}-{seed}.mcap"
    with started(up_args(run_id, "--json", "--set", "duration=2", "--record", str(template))) as proc:
        out, err = proc.communicate(timeout=90)
    assert proc.returncode == 0, err
    path = tmp_path / "runs" / "pendulum-1.mcap"
    assert f"recorded to {path}" in err
    assert analyze(path).summary.digest == json.loads(out)["digest"]
    assert not leftovers(run_id)
