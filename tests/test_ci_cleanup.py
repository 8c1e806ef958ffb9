""".ci/run ends only its own leftovers, and fails when there are any.

.ci/leftovers is run here on processes made for the purpose: detached (a session of their own,
their parent gone, as the launcher's roles are once `ncs up` is killed), with or without a run's
token. The whole suite is never run from here: the end-to-end cases run a copy of .ci/run whose
test command is replaced by a short one. Every process a test starts carries a mark of that
test, and whatever still carries it is killed on the way out, pass or fail."""

from __future__ import annotations

import os
import re
import secrets
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from support import ROOT, wait_for

RUN, CHECK = ROOT / ".ci" / "run", ROOT / ".ci" / "leftovers"
MARK = "NCS_TEST_MARK"


def _environ(pid: int) -> list[bytes]:
    try:
        return Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    except OSError:
        return []


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


def _marked(mark: str) -> list[int]:
    entry = f"{MARK}={mark}".encode()
    return [int(p) for p in os.listdir("/proc") if p.isdigit() and entry in _environ(int(p))]


@pytest.fixture
def mark() -> Iterator[str]:
    """A mark for the processes of one test; any of them still alive at its end is killed."""
    value = secrets.token_hex(6)
    yield value
    for pid in _marked(value):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert wait_for(lambda: not any(_alive(p) for p in _marked(value)), 5.0)


def _token() -> str:
    return f"test-{secrets.token_hex(6)}"


def _env(mark: str, token: str | None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NCS_CI_RUN"}
    env[MARK] = mark
    if token is not None:
        env["NCS_CI_RUN"] = token
    return env


def _detached(command: str, mark: str, token: str | None) -> int:
    """Starts `command` in a session of its own and leaves it running, its parent gone; its pid."""
    done = subprocess.run(check=False, args=["setsid", "sh", "-c", f"{command} </dev/null >/dev/null 2>&1 & echo $!"],
                          env=_env(mark, token), capture_output=True, text=True, timeout=10)
    pid = int(done.stdout)
    assert wait_for(lambda: _alive(pid) and f"{MARK}={mark}".encode() in _environ(pid), 5.0)
    return pid


def _check(token: str, *options: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(check=False, args=[sys.executable, str(CHECK), token, *options], capture_output=True, text=True,
                          timeout=30, env=env)


@pytest.mark.timeout(60)
def test_nothing_left_behind_passes() -> None:
    done = _check(_token())
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""


@pytest.mark.timeout(60)
def test_a_leaked_process_fails_the_check_is_named_and_ended(mark: str) -> None:
    token = _token()
    pid = _detached("sleep 60", mark, token)
    done = _check(token)
    assert done.returncode == 1, done.stderr
    assert f"pid {pid}: sleep 60" in done.stderr
    assert re.search(rf"left behind, pids {pid}\b", done.stderr), done.stderr
    assert not _alive(pid)


@pytest.mark.timeout(60)
def test_one_that_ignores_sigterm_is_killed(mark: str) -> None:
    token = _token()
    pid = _detached("(trap '' TERM; exec sleep 60)", mark, token)
    done = _check(token, "--grace", "0.5")
    assert done.returncode == 1, done.stderr
    assert f"pid {pid} ignored SIGTERM" in done.stderr, done.stderr
    assert not _alive(pid)


LOOKS_LIKE_A_ROLE = "python -m ncs role plant scenarios/pendulum.toml"


@pytest.mark.timeout(60)
def test_other_runs_are_left_alone(mark: str) -> None:
    """Another CI's run (another token) and a process without any, named like an ncs role, both survive."""
    token = _token()
    ours = _detached("sleep 60", mark, token)
    other_ci = _detached("sleep 60", mark, _token())
    by_name = _detached(f"bash -c \"exec -a '{LOOKS_LIKE_A_ROLE}' sleep 60\"", mark, None)
    cmdline = Path(f"/proc/{by_name}/cmdline")
    # named like a role by now: what a match by name would take
    assert wait_for(lambda: cmdline.read_bytes().startswith(LOOKS_LIKE_A_ROLE.encode() + b"\0"), 5.0)
    done = _check(token)
    assert done.returncode == 1, done.stderr
    named = {int(p) for p in re.findall(r"pid (\d+)", done.stderr)}
    assert named == {ours}, done.stderr
    assert not _alive(ours)
    assert _alive(other_ci) and _alive(by_name)


@pytest.mark.timeout(60)
def test_the_check_skips_itself_and_the_shell_that_runs_it(mark: str) -> None:
    """The checker and its parent carry the token too, as .ci/run and the checker it starts do."""
    token = _token()
    leaked = _detached("sleep 60", mark, token)
    script = f'echo "shell $$" >&2; {sys.executable} {CHECK} "$NCS_CI_RUN"; exit $?'
    done = subprocess.run(check=False, args=["bash", "-c", script],
                          env=_env(mark, token), capture_output=True, text=True, timeout=30)
    shell = int(re.search(r"shell (\d+)", done.stderr).group(1))  # type: ignore[union-attr]
    named = {int(p) for p in re.findall(r"pid (\d+)", done.stderr)}
    assert done.returncode == 1, done.stderr
    assert named == {leaked}, done.stderr
    assert shell != leaked


# ---- .ci/run itself, its test command replaced ---------------------------------------------------

TEST_COMMAND = re.compile(r'bash -c "(python3 -m venv [^"]*)"')


def test_ci_runs_the_readme_command_and_kills_nothing_by_name() -> None:
    text = RUN.read_text()
    assert "pkill" not in text and "killall" not in text
    assert ".ci/leftovers" in text
    found = TEST_COMMAND.findall(text)
    assert len(found) == 1, found
    readme = (ROOT / "README.md").read_text()
    shown = re.search(r"Run the checks and the tests.*?```sh\n(.*?)\n```", readme, re.S).group(1)  # type: ignore[union-attr]
    # the same steps; CI adds only quiet pip and no pytest cache in the clean clone
    assert found[0].replace(" -q", "").replace(" -p no:cacheprovider", "") == shown
    assert subprocess.run(check=False, args=["bash", "-n", str(RUN)], capture_output=True, timeout=10).returncode == 0


def _ci_copy(tmp_path: Path, command: str) -> Path:
    """A copy of .ci/ whose run has `command` (single-quoted bash) for the test command."""
    (tmp_path / ".ci").mkdir()
    text, n = TEST_COMMAND.subn(lambda _: f"bash -c {command}", RUN.read_text())
    assert n == 1
    (tmp_path / ".ci" / "run").write_text(text)
    (tmp_path / ".ci" / "leftovers").write_text(CHECK.read_text())
    return tmp_path / ".ci" / "run"


def _ci(run: Path, mark: str, timeout: float = 30) -> subprocess.CompletedProcess[str]:
    return subprocess.run(check=False, args=["bash", str(run)], env=_env(mark, None), capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)


@pytest.mark.timeout(60)
@pytest.mark.parametrize("command,code", [("'true'", 0), ("'exit 3'", 3), ("'exit 5'", 1)])
def test_ci_passes_on_the_exit_code_of_the_tests(command: str, code: int, tmp_path: Path, mark: str) -> None:
    done = _ci(_ci_copy(tmp_path, command), mark)
    assert done.returncode == code, done.stderr
    assert ("collected no tests" in done.stderr) == (command == "'exit 5'")


@pytest.mark.timeout(60)
def test_ci_fails_naming_a_process_the_tests_left_behind(tmp_path: Path, mark: str) -> None:
    run = _ci_copy(tmp_path, "'setsid sleep 60 </dev/null >/dev/null 2>&1 & echo $! > leaked.pid'")
    done = _ci(run, mark)
    pid = int((tmp_path / "leaked.pid").read_text())
    assert done.returncode == 1, done.stderr
    assert f"pid {pid}: sleep 60" in done.stderr, done.stderr
    assert not _alive(pid)


@pytest.mark.timeout(60)
def test_ci_stopped_by_sigterm_ends_its_tests(tmp_path: Path, mark: str) -> None:
    run = _ci_copy(tmp_path, "'echo $$ > tests.pid; sleep 60'")
    proc = subprocess.Popen(["bash", str(run)], env=_env(mark, None), stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert wait_for(lambda: (tmp_path / "tests.pid").exists() and (tmp_path / "tests.pid").read_text(), 10)
        shell = int((tmp_path / "tests.pid").read_text())
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=20)
        assert proc.returncode == 1, err
        assert "interrupted by SIGTERM" in err
        assert not _alive(shell)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
