"""`ncs up` beside a hostile local user and in a hostile folder: no forged result, no crash, no hang.

The intruder (tests/intruder.py) is a second process that holds what any local user can read: the
run id, and the endpoints of the router and the roles' listeners from their command lines in
/proc; never the run's secret. Without the router's login it cannot even join; given the login
(as if it leaked), whatever it sends, the run ends as it would have alone: the digest of
`ncs sim`, exit code 0, and what it sent counted as dropped."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from support import (
    PENDULUM,
    ROOT,
    Lines,
    json_summary,
    leftovers,
    new_run_id,
    secret_and_login,
    sim,
    started,
    up_args,
    wait_for,
    wait_started,
)

# 80,000 ticks: seconds of run even at 15,000 ticks/s, beyond the intruder's start and attacks
DURATION = "duration=400"
SETS = ("--set", DURATION)


def _digest_of_sim(duration: str = DURATION) -> str:
    return str(sim("pendulum.toml", duration)["digest"])


def _intruder(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(ROOT / "tests" / "intruder.py"), *args], env=env,
                          capture_output=True, text=True, timeout=90, cwd=ROOT, check=False)


def _up_beside(intruder_args: tuple[str, ...], *up_extra: str,
               env: dict[str, str] | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """The summary of a run that had the intruder beside it, and what the intruder printed."""
    run_id = intruder_args[1]
    with started(up_args(run_id, "--json", *up_extra, *SETS)) as proc:
        err = Lines(proc.stderr)
        wait_started(err, proc)
        intruder = _intruder(*intruder_args, env=env)
        assert intruder.returncode == 0, intruder.stderr
        assert proc.poll() is None, "the run ended before the intruder was done: make it longer"
        summary = json_summary(proc, err, run_id, timeout=90)
    assert summary["digest"] == _digest_of_sim()
    assert summary.get("verdict") != "forged"
    return summary, json.loads(intruder.stdout)


@pytest.mark.timeout(180)
def test_an_intruder_without_the_login_cannot_join() -> None:
    summary, seen = _up_beside(("outsider", new_run_id("outsider")))
    assert len(seen) >= 2, seen  # the router and at least one role's listener
    assert set(seen.values()) == {"refused"}, seen
    drops = summary["transport"]["drops"]
    assert sum(sum(d.values()) for d in drops.values()) == 0  # nothing of it even reached a role


@pytest.mark.timeout(180)
def test_an_intruder_with_the_login_but_not_the_secret_changes_nothing(tmp_path: Path) -> None:
    run_id = new_run_id("insider")
    secret, login = secret_and_login(tmp_path, run_id)
    summary, sent = _up_beside(("insider", run_id, "1.0"), "--secret-file", str(secret),
                               env=dict(os.environ, INTRUDER_LOGIN=login))
    assert all(sent.values()), sent  # every attack was made while the run ran
    transport = summary["transport"]
    drops, by_key = transport["drops"], transport["drops_by_key"]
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
    args = [str(console), *up_args(run_id, "--json", "--set", "duration=30", scenario=PENDULUM)[3:]]
    done = subprocess.run(args, capture_output=True, text=True, timeout=120, cwd=tmp_path, check=False)
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["digest"] == _digest_of_sim("duration=30")
    assert not marker.exists()
