"""Two hosts, emulated: the controller in a second network namespace, linked by a veth pair.

The namespaces, the veth pair and its /30 are made here and deleted afterwards; the run talks
only to those two addresses and to loopback. Skipped, with the reason, where namespaces cannot
be made (not root, no `ip`, no CAP_SYS_ADMIN)."""

from __future__ import annotations

import json
import secrets
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from ncs import scenario
from ncs.plants.model import design_for
from ncs.runtime.local import simulate
from ncs.transport.zenoh import free_port

from support import PENDULUM, ROOT, Lines, kill_group, leftovers, ncs_command, new_run_id, wait_for

HOST_A, HOST_B = "10.213.7.1", "10.213.7.2"  # a /30 of their own, on the veth pair only


def _ip(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(check=False, args=["ip", *args], capture_output=True, text=True, timeout=10)


@pytest.fixture
def two_hosts() -> Iterator[tuple[str, str]]:
    if shutil.which("ip") is None:
        pytest.skip("no `ip` command: cannot make network namespaces")
    tag = secrets.token_hex(3)
    a, b = f"ncs-a-{tag}", f"ncs-b-{tag}"
    made: list[str] = []
    try:
        for ns in (a, b):
            done = _ip("netns", "add", ns)
            if done.returncode != 0:
                reason = f"cannot make network namespaces here: {done.stderr.strip()}"
                print(reason)
                pytest.skip(reason)
            made.append(ns)
        steps = [
            ("link", "add", f"va-{tag}", "netns", a, "type", "veth", "peer", "name", f"vb-{tag}", "netns", b),
            ("-n", a, "addr", "add", f"{HOST_A}/30", "dev", f"va-{tag}"),
            ("-n", b, "addr", "add", f"{HOST_B}/30", "dev", f"vb-{tag}"),
            ("-n", a, "link", "set", f"va-{tag}", "up"), ("-n", b, "link", "set", f"vb-{tag}", "up"),
            ("-n", a, "link", "set", "lo", "up"), ("-n", b, "link", "set", "lo", "up"),
        ]
        for step in steps:
            done = _ip(*step)
            if done.returncode != 0:
                reason = f"cannot wire the namespaces (ip {' '.join(step)}): {done.stderr.strip()}"
                print(reason)
                pytest.skip(reason)
        yield a, b
    finally:
        for ns in made:
            _ip("netns", "del", ns)  # takes the veth pair with it


@pytest.mark.timeout(120)
def test_controller_on_a_second_host(two_hosts: tuple[str, str], tmp_path: Path) -> None:
    ns_a, ns_b = two_hosts
    secret = tmp_path / "run.secret"  # created 0600 by `ncs up`; "copied" to the other host: same disk
    run_id, port = new_run_id("netns"), free_port()
    sc, _ = scenario.load(PENDULUM)
    expected = simulate(design_for(sc)).summary.digest
    router = f"tcp/{HOST_A}:{port}"
    launcher = subprocess.Popen(
        ["ip", "netns", "exec", ns_a, *ncs_command("up", PENDULUM, "--json", "--run-id", run_id, "--listen", router,
                                                   "--remote", "controller", "--secret-file", str(secret))],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, cwd=ROOT)
    controller = None
    try:
        err = Lines(launcher.stderr)
        assert wait_for(lambda: err.has("waiting for controller"), 30), err.text()
        controller = subprocess.Popen(
            ["ip", "netns", "exec", ns_b, *ncs_command("role", "controller", PENDULUM, "--connect", router,
                                                       "--run-id", run_id, "--secret-file", str(secret))],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, cwd=ROOT)
        out = launcher.stdout.read()  # type: ignore[union-attr]
        launcher.wait(timeout=60)
        _, controller_err = controller.communicate(timeout=20)
        assert launcher.returncode == 0, err.text()
        assert controller.returncode == 0, controller_err
        assert json.loads(out)["digest"] == expected
    finally:
        kill_group(launcher)
        if controller is not None:
            kill_group(controller)
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)
