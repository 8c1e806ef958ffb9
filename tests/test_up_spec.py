"""`ncs up` validates the scenario once and hands it to each role it starts (a 0600 run spec in the
run's 0700 folder): a scenario file changed or moved while the roles start changes nothing, no
local role reads the file, and a remote role that loads another scenario is refused by name."""

from __future__ import annotations

import json
import shutil
import stat
import subprocess
from pathlib import Path

import pytest

from ncs.runtime.spec import FILE
from ncs.transport.zenoh import free_port

from support import (
    PENDULUM,
    SCENARIOS,
    Lines,
    leftovers,
    ncs_command,
    new_run_id,
    role_pid,
    secret_and_login,
    sim,
    started,
    up_args,
    wait_for,
)

pytestmark = pytest.mark.timeout(120)


@pytest.mark.parametrize("change", ["edited", "moved"])
def test_a_scenario_file_changed_as_the_roles_start_changes_nothing(tmp_path: Path, change: str) -> None:
    path = tmp_path / "mine.toml"
    shutil.copy(PENDULUM, path)
    expected = sim("pendulum.toml", "duration=3")["digest"]
    run_id = new_run_id(f"spec-{change}")
    with started(up_args(run_id, "--json", "--set", "duration=3", scenario=path)) as proc:
        err = Lines(proc.stderr)
        # the first role is spawned once the launcher has validated the file; the others start after
        assert wait_for(lambda: role_pid(run_id, "plant") is not None or proc.poll() is not None, 60), err.text()
        if change == "edited":
            shutil.copy(SCENARIOS / "scalar.toml", path)  # another plant, another digest
        else:
            path.rename(tmp_path / "elsewhere.toml")
        roles = [line for line in leftovers(run_id) if " role " in line]
        assert roles and " --spec " in roles[0], roles
        spec = Path(roles[0].split(" --spec ")[1].split()[0])  # private to this user, in a private folder
        assert spec.name == FILE and stat.S_IMODE(spec.stat().st_mode) == 0o600, spec
        assert stat.S_IMODE(spec.parent.stat().st_mode) == 0o700, spec.parent
        out, _ = proc.communicate(timeout=90)
        assert proc.returncode == 0, err.text()
    assert json.loads(out)["digest"] == expected
    assert all(" --spec " in r and str(path) not in r for r in roles), roles  # no role was given the file


def test_a_remote_role_with_another_scenario_is_refused(tmp_path: Path) -> None:
    run_id = new_run_id("spec-remote")
    secret, _ = secret_and_login(tmp_path, run_id)
    router = f"tcp/127.0.0.1:{free_port()}"
    args = up_args(run_id, "--remote", "controller", "--secret-file", str(secret), "--listen", router)
    with started(args) as proc:
        err = Lines(proc.stderr)
        assert wait_for(lambda: err.has("waiting for controller") or proc.poll() is not None, 60), err.text()
        remote = ncs_command("role", "controller", PENDULUM, "--set", "seed=9", "--connect", router,
                             "--run-id", run_id, "--secret-file", str(secret))
        with started(remote) as controller:
            proc.wait(timeout=90)
            controller.wait(timeout=60)
        text = err.text()
        assert proc.returncode == 1, text
        assert "role controller runs another scenario (hash " in text, text
        assert "give every host the same file and --set options" in text and "Traceback" not in text, text
    assert wait_for(lambda: not leftovers(run_id), 5.0), leftovers(run_id)


def test_a_role_given_no_scenario_says_what_it_needs() -> None:
    done = subprocess.run(ncs_command("role", "plant", "--run-id", "r", "--connect", "tcp/127.0.0.1:1"),
                          capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 2 and "give the run's scenario file" in done.stderr, done.stderr
