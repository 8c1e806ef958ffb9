"""`ncs up` beside a hostile local user and in a hostile folder: no forged result, no crash, no hang.

The intruder (tests/intruder.py) is a second process that holds only what any local user can
read: the run id, and the router's endpoint from the roles' command lines in /proc; never the
run's secret. Whatever it sends, the run ends as it would have alone: the digest of `ncs sim`,
exit code 0, and what it sent counted as dropped."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from support import PENDULUM, ROOT, Lines, leftovers, new_run_id, sim, started, up_args, wait_for

DURATION = "duration=30"  # 6,000 ticks: seconds of run for the intruder's 1.5 s of attacks
SETS = ("--set", DURATION)


def _digest_of_sim() -> str:
    return str(sim("pendulum.toml", DURATION)["digest"])


@pytest.mark.timeout(180)
def test_an_intruder_without_the_secret_changes_nothing() -> None:
    run_id = new_run_id("hostile")
    with started(up_args(run_id, "--json", *SETS)) as proc:
        err = Lines(proc.stderr)
        intruder = subprocess.run([sys.executable, str(ROOT / "tests" / "intruder.py"), run_id, "1.5"],
                                  capture_output=True, text=True, timeout=60, cwd=ROOT, check=False)
        assert intruder.returncode == 0, intruder.stderr
        assert proc.stdout is not None
        out = proc.stdout.read()
        proc.wait(timeout=90)
        assert proc.returncode == 0, err.text()
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)
    sent = json.loads(intruder.stdout)
    assert all(sent.values()), sent  # every attack was made while the run ran
    summary = json.loads(out)
    assert summary["digest"] == _digest_of_sim()
    assert summary.get("verdict") != "forged"
    drops = summary["transport"]["drops"]
    by_key = summary["transport"]["drops_by_key"]
    assert drops["launcher"]["forged"] > 0  # the forged summaries, the made-up role's included
    assert by_key["launcher"].get(f"ncs/{run_id}/evil/status", {}).get("forged", 0) > 0
    assert by_key["launcher"].get(f"ncs/{run_id}/recorder/status", {}).get("forged", 0) > 0
    for role in ("plant", "sensor", "channel", "controller"):  # STOPs with the run's tag, frames of a future tick
        assert any(keys.get(f"ncs/{run_id}/{role}/frame", {}).get("forged", 0) for keys in by_key.values()), by_key
        assert by_key["recorder"].get(f"ncs/{run_id}/{role}/log", {}).get("forged", 0) > 0, by_key
    assert sum(d["replayed"] for d in drops.values()) > 0  # overheard messages sent again


@pytest.mark.timeout(180)
def test_up_from_a_folder_holding_an_ncs_package_runs_the_installed_one(tmp_path: Path) -> None:
    marker = tmp_path / "planted-code-ran"
    (tmp_path / "ncs").mkdir()
    (tmp_path / "ncs" / "__init__.py").write_text("")
    (tmp_path / "ncs" / "__main__.py").write_text(f"open({str(marker)!r}, 'w').write('ran')\n")
    run_id = new_run_id("cwd")
    console = Path(sys.executable).with_name("ncs")  # `ncs up` as a user types it
    args = [str(console), *up_args(run_id, "--json", *SETS, scenario=PENDULUM)[3:]]
    done = subprocess.run(args, capture_output=True, text=True, timeout=120, cwd=tmp_path, check=False)
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["digest"] == _digest_of_sim()
    assert not marker.exists()
