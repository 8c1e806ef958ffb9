"""What the tests share: the repository's scenarios, the `ncs` command run as a user runs it, and
the processes of a distributed run (each in its own process group, with its own port and run id,
nothing left behind, pass or fail). The fixtures are in conftest.py."""

from __future__ import annotations

import json
import os
import re
import secrets
import signal
import socket
import subprocess
import sys
import threading
import time
import tomllib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from ncs import scenario
from ncs.paper import NUMBERS
from ncs.plants.model import design_for
from ncs.runtime.local import simulate
from ncs.transport import zenoh as zt

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
# the shipped scenarios of one loop on its own channel (a [network] of many loops runs with
# ncs sim alone, its summary a summary per loop: ncs.runtime.local.simulate_network)
SINGLE_LOOP_SCENARIOS = sorted(p.name for p in SCENARIOS.glob("*.toml") if "network" not in tomllib.loads(p.read_text()))
# the shipped single-loop scenarios whose plant is native linear (an FMU plant's scenario says kind = "fmu")
LINEAR_SCENARIOS = [name for name in SINGLE_LOOP_SCENARIOS
                    if tomllib.loads((SCENARIOS / name).read_text())["plant"].get("kind", "linear") == "linear"]
PENDULUM = SCENARIOS / "pendulum.toml"
# the notebooks of examples/ (Jupytext percent-format scripts), run as scripts (tests/test_examples.py)
# and as notebooks (tests/test_notebooks.py), CI-sized unless NCS_FULL=1, within EXAMPLE_TIMEOUT (s)
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
# the worked example's scheme (examples/own_scheme.py), its classes alone: what a module beside a
# notebook, or a notebook's cell, defines
SIGN_ONLY_CLASSES = (ROOT / "examples" / "own_scheme.py").read_text().partition("\n# %% [markdown]\n# ## A run")[0]
EXAMPLE_TIMEOUT = 600 if os.environ.get("NCS_FULL") == "1" else 180  # on a loaded 2-core machine
# The pendulum broken by a wide margin: 1 bit per packet where eq. efkfek!!!45hgree asks for 6,
# the disturbance that pushes the unstable mode hardest, every packet delayed by gamma. z runs
# away: in 5 s |z(t_c+)|/(rho0 J) passes 1e10 at every reception, so no last-bit roundoff (another
# BLAS kernel, another machine) can bring a guarantee back; `--set` arguments of the ncs command.
BROKEN = ("--set", "scheme.packet=1", "--set", 'plant.disturbance.kind="worst"', "--set", 'channel.delay="max"')



# ---- the paper's LaTeX labels, which no text a person reads may show ------------------------------

def _label_patterns() -> dict[str, re.Pattern[str]]:
    """Every LaTeX label the paper numbers (ncs.paper.NUMBERS), and the name after fig: alone
    ("comparision1"); three that are English words a text may use (eq. calculation, Fig. encoder, Fig. system)
    only with their prefix."""
    names = {*NUMBERS, *(k.split(":", 1)[1] for k in NUMBERS if k.startswith("fig:")), "simrespand"}
    words = {"encoder", "calculation", "system"}
    alone = {n: re.compile(rf"(?<![\w:!'-]){re.escape(n)}(?![\w!'-])") for n in sorted(names - words)}
    prefixed = {n: re.compile(rf"\b(?:eq\.|Fig\.) {n}\b") for n in sorted(words)}
    return alone | prefixed


LABEL_PATTERNS = _label_patterns()


def tex_labels_in(text: str) -> list[str]:
    """The paper's LaTeX labels `text` shows ('Sufi!!221', 'Fig. simrespand'), [] when none."""
    return [name for name, pattern in LABEL_PATTERNS.items() if pattern.search(text)]

# ---- scenarios, in this process -------------------------------------------------------------------

def load(name: str, *overrides: str) -> scenario.Scenario:
    """The shipped scenario `name` (a file of scenarios/), with `KEY=VALUE` overrides."""
    sc, _ = scenario.load(SCENARIOS / name, list(overrides))
    return sc


def sim(name: str, *overrides: str) -> dict[str, Any]:
    """The summary of the shipped scenario `name` simulated in this process."""
    return simulate(design_for(load(name, *overrides))).summary.to_dict()


# ---- the ncs command, in a child process ----------------------------------------------------------

def ncs_command(*args: str | Path) -> list[str]:
    """The argument vector of `python -m ncs ARGS`, for a process a test starts itself."""
    return [sys.executable, "-m", "ncs", *map(str, args)]


def ncs(*args: str | Path, timeout: float = 120, check: bool = True) -> subprocess.CompletedProcess[str]:
    """`python -m ncs ARGS` run to its end from the repository root, bounded by `timeout`; with
    `check`, a nonzero exit fails the test with the command's stderr."""
    done = subprocess.run(check=False, args=ncs_command(*args), capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)
    if check and done.returncode != 0:
        raise AssertionError(f"ncs {' '.join(map(str, args))} exited {done.returncode}:\n{done.stderr}")
    return done


def ncs_json(*args: str | Path) -> dict[str, Any]:
    """What `ncs ARGS --json` printed, the command having exited 0."""
    return json.loads(ncs(*args, "--json").stdout)


# ---- the processes of a run -----------------------------------------------------------------------

def new_run_id(label: str) -> str:
    return f"t-{label}-{secrets.token_hex(4)}"


def up_args(run_id: str, *extra: str, scenario: str | Path = PENDULUM) -> list[str]:
    """`ncs up` of `scenario` with its own run id (a local run: Unix sockets in a folder of its own)."""
    return ncs_command("up", scenario, "--run-id", run_id, *extra)


def secret_and_login(folder: Path, run_id: str) -> tuple[Path, str]:
    """A new secret file in `folder`, to give `ncs up --secret-file`, and the router login it gives
    run `run_id`: what a test's intruder holds when the login has leaked but the secret has not."""
    secret = folder / "secret"
    zt.write_secret_file(secret, zt.new_secret())
    return secret, zt.router_login(zt.read_secret_file(secret), run_id)


def leftovers(run_id: str) -> list[str]:
    """Processes whose command line names this run id (there must be none once a run ended)."""
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            state = Path(f"/proc/{pid}/stat").read_text().split(") ")[-1][:1]
        except OSError:
            continue
        if run_id in cmdline and state != "Z":
            found.append(f"{pid}: {cmdline.strip()}")
    return found


def role_pid(run_id: str, role: str) -> int | None:
    """The pid of the process running `role` for this run, if there is one."""
    for entry in leftovers(run_id):
        pid, _, cmdline = entry.partition(": ")
        if f" role {role} " in cmdline:
            return int(pid)
    return None


def kill_group(proc: subprocess.Popen[str]) -> None:
    """Ends the process and whatever it spawned (stopped ones too), then reaps it."""
    try:
        os.killpg(proc.pid, signal.SIGCONT)
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


@contextmanager
def started(args: list[str], env: dict[str, str] | None = None) -> Iterator[subprocess.Popen[str]]:
    """A process (and whatever it spawns) in a new process group, killed as a group on the way out."""
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, cwd=ROOT, env=env)
    try:
        yield proc
    finally:
        kill_group(proc)


def wait_for(predicate: Callable[[], object], timeout: float, step: float = 0.02) -> bool:
    """Polls `predicate` until it holds or `timeout` seconds passed; whether it holds then."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step)
    return bool(predicate())


class Lines:
    """The lines a process writes to one stream, collected by a thread (so a test never blocks on a pipe)."""

    def __init__(self, stream: IO[str] | None) -> None:
        assert stream is not None, "the process was started without a pipe for this stream"
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream: IO[str]) -> None:
        for line in stream:
            self.lines.append(line)

    def has(self, text: str) -> bool:
        return any(text in line for line in self.lines)

    def text(self) -> str:
        self._thread.join(timeout=2)
        return "".join(self.lines)


# A run that cannot end before a test's signal, kill or fault: 8e8 ticks of the pendulum, which
# `ncs sim`'s own speed (~50,000 ticks/s) would take 4 h to run, far past every test's timeout. For
# a test that stops the run itself and needs no whole-run result.
ENDLESS = ("--set", "duration=4000000")
ENDLESS_TICKS = 4_000_000 / 0.005
# A run that ends by itself but not before 15 s of wall time, however fast the machine or ncs:
# paced to 4 times real time, tick k is not computed before k*dt/4 s after the start. For a test
# that acts mid-run within a few seconds of the start and then compares the whole run's digest.
PACED = ("--set", "duration=60", "--pace", "4")


def json_summary(proc: subprocess.Popen[str], err: Lines, run_id: str, timeout: float = 120) -> dict[str, Any]:
    """What `ncs up … --json` (`proc`, started with pipes) printed, once it exited 0 and left no
    process of its run behind; fails with its stderr otherwise."""
    assert proc.stdout is not None
    out = proc.stdout.read()
    proc.wait(timeout=timeout)
    assert proc.returncode == 0, err.text()
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)
    return dict(json.loads(out))


def wait_started(err: Lines, proc: subprocess.Popen[str], timeout: float = 60) -> None:
    """Until the launcher says the run started; fails, with its stderr, if it ended first."""
    assert wait_for(lambda: err.has("started") or proc.poll() is not None, timeout), err.text()
    assert proc.poll() is None, err.text()


def run_pids(proc: subprocess.Popen[str], run_id: str) -> list[int]:
    """The launcher `proc` and every process of its run found in /proc (by the run id)."""
    return sorted({proc.pid, *(int(entry.partition(":")[0]) for entry in leftovers(run_id))})


def listening_tcp(pids: list[int]) -> list[tuple[str, int]]:
    """The TCP sockets (IPv4 and IPv6) that these processes hold in the LISTEN state, as
    (address, port): their descriptors' socket inodes, looked up in /proc/net/tcp and tcp6."""
    inodes = set()
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
                if target.startswith("socket:["):
                    inodes.add(target[len("socket:["):-1])
        except OSError:  # it ended meanwhile
            continue
    found = []
    for table, family in (("tcp", socket.AF_INET), ("tcp6", socket.AF_INET6)):
        for line in Path(f"/proc/net/{table}").read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state == "0A" and inode in inodes:  # 0A: TCP_LISTEN
                address, port = local.split(":")
                raw = bytes.fromhex(address)  # each 32-bit word in the kernel's (little-endian) order
                host = socket.inet_ntop(family, b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4)))
                found.append((host, int(port, 16)))
    return found


def _panels(node: Any) -> list[tuple[str, str]]:
    """(panel type, referenced path or topic) of every panel of a Foxglove layout."""
    found: list[tuple[str, str]] = []
    if isinstance(node, dict):
        if node.get("type") == "panel":
            config = node.get("config", {})
            found += [(node["panelType"], p["value"]) for p in config.get("paths", [])]
            if "topicToRender" in config:
                found.append((node["panelType"], config["topicToRender"]))
        for value in node.values():
            found += _panels(value)
    elif isinstance(node, list):
        for value in node:
            found += _panels(value)
    return found


def _resolve(message: Any, fields: str) -> Any:
    """A message path's value: `.name` and `[i]` steps, Foxglove's `.@function` modifiers dropped."""
    for name, index in re.findall(r"\.(?!@)([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]", re.sub(r"\.@\w+", "", fields)):
        message = message[name] if name else message[int(index)]
    return message


def layout_paths_in_recording(layout: Any, path: Path) -> tuple[list[tuple[str, str]], int]:
    """(every panel's reference, how many plotted paths) of a Foxglove layout, each asserted to exist in
    the MCAP recording at `path`: a plotted path is a number in its topic's first message, a log topic a
    foxglove.Log channel."""
    from mcap.reader import make_reader

    references = _panels(layout)
    first: dict[str, Any] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        schemas = {c.topic: reader.get_summary().schemas[c.schema_id].name
                   for c in reader.get_summary().channels.values()}
        for _, channel, message in reader.iter_messages():
            first.setdefault(channel.topic, json.loads(message.data))
    plotted = 0
    for kind, reference in references:
        topic, _, fields = reference.partition(".")
        assert topic in first, f"{reference}: no topic {topic} in the recording"
        if kind == "Log":
            assert schemas[topic] == "foxglove.Log"
        else:
            value = _resolve(first[topic], "." + fields)
            assert isinstance(value, (int, float)) and not isinstance(value, bool), reference
            plotted += 1
    return references, plotted
