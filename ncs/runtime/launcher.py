"""`ncs up`: an embedded Zenoh router, every role its own process, one summary.

The launcher opens a router session (no zenohd) on a Unix socket in a 0700 folder of its own, and
on TCP only for roles on other hosts (`--listen`, `--remote`); it starts each node with
`subprocess` (never fork after a session is open), waits until every node says "ready", sends
"go", then watches: heartbeats for progress and stalls, liveliness tokens and exit codes for
deaths. It ends the run on the recorder's summary, a dead node, a stall or Ctrl-C, and in every
case stops every node it started: a STOP message first, then SIGTERM, then SIGKILL.
"""

from __future__ import annotations

import os
import secrets
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import IO, Any

from ncs import plugins
from ncs.errors import RunError
from ncs.files import remove_abandoned_folders
from ncs.record.live import FINISH
from ncs.runtime import placement
from ncs.runtime.keeptime import KeepTime
from ncs.runtime.node import LAUNCHER_PID_ENV, WARNING, dies_with_launcher
from ncs.runtime.protocol import Bye, Go, Serve, Status, Stop, command_message
from ncs.runtime.roster import RECORDER, ROLES, Roster, describe
from ncs.runtime.spec import RunSpec
from ncs.runtime.timing import HEARTBEAT, JOIN_TIMEOUT, LEFT, POLL, REALTIME_LEAD, SILENT, STACK_WAIT, STALL_TIMEOUT, STOP_GRACE
from ncs.transport import codec
from ncs.transport import zenoh as zt

ROUTER = "router"  # the name of the router's Unix socket in the run's folder


class LaunchError(RunError):
    """A distributed run failed; the message names the role and why."""


@dataclass(frozen=True)
class LaunchOptions:
    scenario_file: str
    overrides: tuple[str, ...] = ()
    run_id: str | None = None
    listen: tuple[str, ...] = ()  # the router's endpoints for other hosts; with --remote, a free loopback port if empty
    remote: tuple[str, ...] = ()  # roles started elsewhere (`ncs role … --connect`), not spawned here
    stall_timeout: float = STALL_TIMEOUT  # s without any completed tick before the run is called stalled
    join_timeout: float = JOIN_TIMEOUT  # s for every node to be ready
    progress: Callable[[int, int, float], None] | None = None  # (tick, ticks, elapsed s)
    on_start: Callable[[str, list[str]], None] | None = None  # (run id, router endpoints), at "go"
    # (role, the command that starts it on its host, router endpoints), before waiting for a remote role
    on_remote: Callable[[str, str, list[str]], None] | None = None
    secret: bytes | None = field(default=None, repr=False)  # the run's secret (zt.Auth); a new one if None
    secret_hint: str = ""  # how a remote role is given the secret, for the command on_remote shows
    live: tuple[str, int] | None = None  # (host, port) the recorder serves the run on while it goes on
    pace: float | None = None  # virtual time held to this many times real time
    wait_viewer: bool = False  # with live: go only once a viewer has subscribed to the recorder's server
    placement: placement.Plan = field(default_factory=dict)  # the CPUs of each local role (ncs.runtime.placement)
    keep_time: KeepTime = field(default_factory=KeepTime)  # what each local role does to keep real time (ncs.runtime.keeptime)


STACK_LINES = 60  # lines of stderr the report quotes from a role that wrote its stacks


@dataclass
class _Peer:
    """What the launcher knows of one node."""

    role: str
    process: subprocess.Popen[bytes] | None = None
    stderr: IO[bytes] | None = None
    status: Status = field(default_factory=lambda: Status(state="starting"))  # its latest
    heard: float = 0.0  # monotonic time of its last status
    ready: bool = False
    scenario: str | None = None  # the scenario hash its ready status gave (later heartbeats carry none)
    done: bool = False
    alive: bool = False
    left: float = 0.0  # monotonic time its liveliness token went, until a status proves it still here

    def _stderr_lines(self) -> list[str]:
        assert self.stderr is not None
        self.stderr.flush()
        self.stderr.seek(0)
        return self.stderr.read().decode(errors="replace").strip().splitlines()

    def warnings(self) -> list[str]:
        """The warnings a node that ran here wrote to its stderr (`ncs.runtime.node.WARNING`)."""
        return [] if self.stderr is None else [line for line in self._stderr_lines() if WARNING in line]

    def dump_stacks(self) -> bool:
        """Ask the node, still running here, where it is: its Python threads' stacks to its stderr
        (ncs/__main__.py registers the handler); whether they came within STACK_WAIT."""
        assert self.process is not None and self.stderr is not None
        before = len(self._stderr_lines())
        try:
            self.process.send_signal(signal.SIGUSR1)
        except (ProcessLookupError, ValueError):
            return False
        deadline = time.monotonic() + STACK_WAIT
        while time.monotonic() < deadline:
            if any(line.startswith("Current thread") for line in self._stderr_lines()[before:]):
                time.sleep(0.1)  # the other threads' stacks come just before that one's end
                return True
            time.sleep(0.05)
        return False

    def stderr_tail(self, lines: int = 12) -> str:
        if self.stderr is None:
            return "(started on another host: see its own terminal)"
        return "\n".join("    " + line for line in self._stderr_lines()[-lines:]) or "    (nothing on stderr)"


@dataclass
class LaunchResult:
    summary: dict[str, Any]
    run_id: str
    warnings: list[str] = field(default_factory=list)  # what went wrong after the run's result was in


class Launcher:
    def __init__(self, spec: RunSpec, options: LaunchOptions) -> None:
        self.scenario = scenario = spec.scenario
        self.options = options
        self.run_id = zt.check_run_id(options.run_id or f"{_chunk(scenario.name)}-{secrets.token_hex(4)}")
        self.roster = Roster.of(scenario)
        members = self.roster.members
        unknown = set(options.remote) - set(members)
        if unknown:
            raise LaunchError(f"--remote {', '.join(sorted(unknown))}: not a role; the roles are {', '.join(members)}")
        self.peers = {role: _Peer(role) for role in members}
        # every node starts at once (imports, design, session): a run of many loops takes that many
        # times longer to be ready, on a host of few CPUs, than one loop's five nodes
        self.join_timeout = options.join_timeout * max(1.0, len(members) / len(ROLES))
        self.secret = options.secret or zt.new_secret()
        self.drops = zt.Drops()
        remove_abandoned_folders(zt.temp_bases())
        # local links are Unix sockets in a 0700 folder: no other user can even connect to them,
        # and the kernel's path per message is much shorter than TCP's over loopback (pendulum,
        # 5 runs each: 3,305 -> 3,506 ticks/s). TCP only where a role elsewhere must reach the router.
        self._sockets = zt.socket_folder([*members, ROUTER])
        self.router_socket = zt.socket_endpoint(self._sockets.name, ROUTER)
        self.public = list(options.listen) or ([f"tcp/127.0.0.1:{zt.free_port()}"] if options.remote else [])
        self.endpoints = [*self.public, self.router_socket]
        self.mesh = {role: zt.socket_endpoint(self._sockets.name, role) for role in members if role not in options.remote}
        self.expected = spec.hash  # what every node's ready status must give
        self._spec = spec.write(self._sockets.name)

    def run(self) -> LaunchResult:
        members = self.roster.members
        what = f"ncs up: cannot open the run's router on {', '.join(self.endpoints)}"
        if not all(map(zt.is_unix_socket, self.public)):
            zt.open_files_for_accept()
        try:
            auth = zt.Auth(self.secret, self.run_id, zt.LAUNCHER, (*members, zt.LAUNCHER))
            with zt.run_session(zt.config("router", self.endpoints, []), what, auth) as link:
                self._declare_all(link)
                try:
                    for role in members:
                        if role not in self.options.remote:
                            self._spawn(role)
                    self._tell_remote()
                    self._wait_ready()
                    if self.options.wait_viewer:
                        self._wait_viewer()
                    started, cpu = time.monotonic(), time.process_time()
                    t0 = time.time() + REALTIME_LEAD if self.scenario.clock.mode == "realtime" else None
                    go = Go(t0, None if t0 is not None else self.options.pace, self.options.live)
                    zt.put_json(self._ctl, command_message(self.run_id, go))
                    if self.options.on_start is not None:
                        self.options.on_start(self.run_id, self.endpoints)
                    summary = self._watch(started)
                    elapsed = time.monotonic() - started
                    self._finish()
                    cpu_s = {p.role: p.status.cpu_s for p in self.peers.values()}
                    cpu_s["launcher"] = time.process_time() - cpu
                except BaseException as exc:
                    self._stop_everyone(_why_stopped(exc))
                    self._reap(STOP_GRACE)
                    raise
                # after "bye" every node ends by itself; a loaded machine may take seconds to close sessions
                self._check_exits(self._reap(self.options.join_timeout))
        finally:
            self._sockets.cleanup()
        warnings = [line for p in self.peers.values() for line in p.warnings()]
        if link.close_error is not None:
            warnings.append(f"ncs up: warning: the router's session did not close cleanly ({link.close_error})")
        summary["transport"] = {
            "run_id": self.run_id, "router": self.endpoints, "wall_s": elapsed,
            "ticks_per_s": self.scenario.ticks / elapsed if elapsed > 0 else None,
            "cpu_s": cpu_s,  # CPU seconds of each process from go to done (remote roles: their host's)
            "windows": {p.role: p.status.windows for p in self.peers.values() if p.role != RECORDER},
            "drops": {**{p.role: p.status.drops for p in self.peers.values()},
                      zt.LAUNCHER: self.drops.as_dict()},
            "drops_by_key": {**{p.role: p.status.drops_by_key for p in self.peers.values()},
                             zt.LAUNCHER: self.drops.by_key},
            "recording": self.peers[RECORDER].status.recording,
        }
        return LaunchResult(summary, self.run_id, warnings)

    # ---- setting up -----------------------------------------------------------------------------

    def _declare_all(self, link: zt.RunSession) -> None:
        import zenoh

        run = self.run_id
        self._status = link.fifo(zt.key(run, "*", "status"), self.drops)
        self._alive = link.declare(link.session.liveliness().declare_subscriber(
            zt.key(run, "*", "alive"), zenoh.handlers.FifoChannel(256), history=True))
        self._ctl = link.publisher(zt.ctl_key(run))
        # STOP on every key a node may be blocked on: the role frames and the recorder's logs
        self._stops = [link.publisher(zt.key(run, producer, topic)) for producer, topic in sorted(self.roster.keys())]
        self._stops.append(link.publisher(zt.key(run, "launcher", "log")))

    def node_command(self, role: str, endpoint: str, scenario: list[str] | None = None) -> list[str]:
        """The command line of one node of this run: by default what a remote host types (the
        scenario file and its --set options; the launcher checks the scenario's hash), or with
        `scenario` the arguments that give it the scenario instead (a local node's run spec)."""
        if scenario is None:
            scenario = [self.options.scenario_file, *(a for s in self.options.overrides for a in ("--set", s))]
        # the plug-ins this command allowed, allowed to the node too (a local one also inherits NCS_ALLOW_PLUGINS)
        allowed = [a for module in sorted(plugins.allowed()) for a in ("--allow-plugin", module)]
        # -P: the current directory cannot shadow the installed package (a folder ./ncs would run as every role)
        return [sys.executable, "-P", "-m", "ncs", "role", role, *scenario, *allowed, "--connect", endpoint,
                "--run-id", self.run_id]

    def mesh_args(self, role: str) -> list[str]:
        """A local node's direct links: its own listener, and a link to each earlier local neighbour.

        Frames then take one hop instead of two through the router (the run is latency-bound:
        every message of the loop waits for the one before). One side of each pair connects, so
        every pair has one link; remote roles stay clients of the router, which forwards for them."""
        args = ["--listen", self.mesh[role]]
        for other in self.links(role):
            args += ["--peer", self.mesh[other]]
        return args

    def links(self, role: str) -> list[str]:
        """The local roles `role` opens a direct link to (its earlier local neighbours); its session
        does not open, so it cannot join, before each of them listens."""
        if role not in self.mesh:
            return []
        members = self.roster.members
        return [n for n in members[:members.index(role)] if n in self.mesh and n in self.roster.neighbours(role)]

    def _spawn(self, role: str) -> None:
        peer = self.peers[role]
        peer.stderr = tempfile.TemporaryFile()
        # same process group as the launcher (a test or a shell can end the whole run at once);
        # --managed makes the node ignore Ctrl-C, which the launcher handles for everyone. The node
        # dies with the thread that spawns it (PR_SET_PDEATHSIG): this one, which runs the whole run
        spec = ["--spec", str(self._spec)]  # the scenario validated here: the node reads no TOML (ncs.runtime.spec)
        command = (self.node_command(role, self.router_socket, spec) + self.mesh_args(role)
                   + (["--join-timeout", f"{self.join_timeout:g}"] if self.roster.loops else [])
                   + self.options.keep_time.args() + placement.args(self.options.placement.get(role)) + ["--managed"])
        # the secret through the environment: /proc/<pid>/environ is readable by its owner only,
        # a command line by everyone
        env = dict(os.environ, **{zt.SECRET_ENV: self.secret.hex(), LAUNCHER_PID_ENV: str(os.getpid())})
        # where this process found its allowed plug-ins, so the node imports the same code
        env["PYTHONPATH"] = plugins.pythonpath(os.environ.get("PYTHONPATH", ""))
        if not env["PYTHONPATH"]:
            del env["PYTHONPATH"]
        peer.process = subprocess.Popen(command, env=env,
                                        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                        stderr=peer.stderr,
                                        preexec_fn=dies_with_launcher())

    def _tell_remote(self) -> None:
        if self.options.on_remote is None:
            return
        for role in self.options.remote:
            command = " ".join(self.node_command(role, "tcp/<THIS-HOST>:<PORT>")[4:])  # after "python -P -m ncs"
            self.options.on_remote(role, f"ncs {command} {self.options.secret_hint}".strip(), self.public)

    # ---- watching -------------------------------------------------------------------------------

    def _drain(self) -> None:
        """Take every status and liveliness change that came in; raise on an error or a death."""
        import zenoh

        now = time.monotonic()
        while (message := self._status.try_recv()) is not None:
            data = zt.read_json(message, self.drops)
            peer = self.peers.get(message.role)  # the member its key names and its seal proves, never a body's word
            if peer is None or data is None:
                continue
            status = Status.from_message(data)
            if status is None:
                self.drops.add("malformed", message.key)
                continue
            peer.status, peer.heard, peer.left = status, now, 0.0
            if status.ready:
                peer.ready, peer.scenario = True, status.scenario
            peer.done = status.state == "done"
            if status.state == "error":
                self._fail(peer, f"{describe(peer.role)} failed: {status.error}", tail=not status.explained)
        while (sample := self._alive.try_recv()) is not None:
            peer = self.peers.get(str(sample.key_expr).split("/")[-2])
            if peer is None:
                continue
            if sample.kind == zenoh.SampleKind.PUT:
                peer.alive = True
            elif peer.heard and not peer.done:  # before its first status, its exit code or the join timeout tell
                peer.left = now
        for peer in self.peers.values():
            if peer.left and not peer.done and now - peer.left > LEFT:
                self._fail(peer, f"{describe(peer.role)} left the run (its liveliness token is gone, and so are its heartbeats)")
            if peer.process is not None and peer.process.poll() is not None and not peer.done:
                self._fail(peer, f"{describe(peer.role)} died ({_exit_reason(peer.process.returncode)})")

    def _fail(self, peer: _Peer, message: str, tail: bool = True) -> None:
        """Raise the run's failure; with `tail`, followed by what the role's stderr ended with."""
        if not tail:
            raise LaunchError(message)
        if peer.process is not None:
            try:
                peer.process.wait(timeout=0.5)  # let its stderr be complete
            except subprocess.TimeoutExpired:
                pass
        raise LaunchError(f"{message}\n  stderr of {peer.role}:\n{peer.stderr_tail()}")

    def _wait_ready(self) -> None:
        deadline = time.monotonic() + self.join_timeout
        while not all(p.ready for p in self.peers.values()):
            self._drain()
            if time.monotonic() > deadline:
                raise LaunchError(self._not_ready_report())
            time.sleep(POLL)
        for peer in self.peers.values():
            if peer.scenario != self.expected:
                raise LaunchError(f"{describe(peer.role)} runs another scenario (hash {peer.scenario}, "
                                  f"expected {self.expected}): give every host the same file and --set options")

    def _wait_viewer(self) -> None:
        """The recorder serves the run's channels before go (Serve), and go waits until a viewer
        has subscribed to one, however long a person takes to open it: a role's death or error
        still ends the wait, and so does Ctrl-C. Serve is said again every heartbeat, which tells
        every node waiting for go that the launcher is still there."""
        assert self.options.live is not None
        serve = command_message(self.run_id, Serve(self.options.live))
        recorder = self.peers["recorder"]
        said = -HEARTBEAT
        while not recorder.status.viewer:
            if time.monotonic() - said >= HEARTBEAT:
                zt.put_json(self._ctl, serve)
                said = time.monotonic()
            self._drain()
            time.sleep(POLL)

    def _not_ready_report(self) -> str:
        """Who held up the start, first: never heard of, or joined and then silent (hung, suspended);
        then who joined and is not ready, still sending heartbeats (it waits for the others)."""
        now = time.monotonic()
        late = [p for p in self.peers.values() if not p.ready]
        absent = [p.role for p in late if not p.heard and not p.alive]
        silent = [p.role for p in late if (p.heard or p.alive) and now - p.heard > SILENT]
        waiting = [p.role for p in late if p.heard and now - p.heard <= SILENT]
        # a role whose direct link goes to a role that is not in yet cannot open its session either
        linked = [r for r in absent if set(self.links(r)) & {*absent, *silent}]
        never = [r for r in absent if r not in linked]
        parts = []
        if never:
            parts.append(f"{', '.join(never)} never joined")
        if silent:
            parts.append(f"{', '.join(silent)} joined, then went silent (hung or suspended)")
        if linked:
            parts.append(f"{', '.join(linked)} never joined either, held up by their direct links to those")
        if waiting:
            parts.append(f"{', '.join(waiting)} joined and waits for the others")
        report = [f"ncs up: {'; '.join(parts)} within {self.join_timeout:g} s "
                  f"(router at {', '.join(self.endpoints)})"]
        for role in (*never, *silent, *linked):  # what each one that held up the start said, if it runs here
            peer = self.peers[role]
            if peer.process is not None:
                code = peer.process.poll()
                state = "still running" if code is None else f"exited with code {code}"
                lines = 12 if code is not None or not peer.dump_stacks() else STACK_LINES
                report.append(f"  {role} (pid {peer.process.pid}, {state}), its stderr:\n{peer.stderr_tail(lines)}")
        return "\n".join(report)

    def _watch(self, started: float) -> dict[str, Any]:
        ticks = self.scenario.ticks
        progress_at = time.monotonic()
        last: tuple[int, ...] = ()
        recorder = self.peers[RECORDER]
        while not recorder.done:
            time.sleep(POLL)
            self._drain()
            now = time.monotonic()
            reached = tuple(p.status.tick for p in self.peers.values())
            if reached != last:
                progress_at, last = now, reached
            lowest = min(reached)
            # every tick done, a live run's recorder still hands its viewers their last messages
            finishing = FINISH if self.options.live is not None and lowest == ticks - 1 else 0.0
            if now - progress_at > self.options.stall_timeout + finishing:
                raise LaunchError(self._stall_report(now))
            if self.options.progress is not None:
                self.options.progress(lowest + 1, ticks, now - started)
        if recorder.status.summary is None:
            raise LaunchError("ncs up: the recorder reported done without the run's summary")
        return recorder.status.summary

    def _stall_report(self, now: float) -> str:
        lines = [f"ncs up: stalled, no role completed a tick for {self.options.stall_timeout:g} s"]
        for peer in self.peers.values():
            st = peer.status
            waiting = st.waiting
            where = f"at tick {st.tick}"
            if now - peer.heard > SILENT:
                lines.append(f"  {peer.role} ({where}): no heartbeat for {now - peer.heard:.1f} s: "
                             "hung or suspended")
            elif waiting:
                lines.append(f"  {peer.role} ({where}) waits for the {waiting[0]}'s "
                             f"{'log' if peer.role == 'recorder' else 'frame'} of tick {waiting[1]}")
            else:
                lines.append(f"  {peer.role} ({where}): {st.state}")
        return "\n".join(lines)

    # ---- ending ---------------------------------------------------------------------------------

    def _finish(self) -> None:
        """Every role reports done (their last messages are in), then bye; they close themselves."""
        deadline = time.monotonic() + self.options.join_timeout
        while not all(p.done for p in self.peers.values()):
            self._drain()
            if time.monotonic() > deadline:
                raise LaunchError("ncs up: the recorder finished but "
                                  + ", ".join(p.role for p in self.peers.values() if not p.done)
                                  + " never reported done")
            time.sleep(POLL)
        zt.put_json(self._ctl, command_message(self.run_id, Bye()))

    def _stop_everyone(self, reason: str) -> None:
        zt.put_json(self._ctl, command_message(self.run_id, Stop(reason)))
        tag = codec.run_tag(self.run_id)
        for pub in self._stops:
            pub.put(codec.encode_stop(tag))

    def _reap(self, grace: float) -> set[str]:
        """Wait `grace` s for every spawned node to leave; then SIGTERM, then SIGKILL, whoever does not.
        Returns the roles that had to be signalled."""
        spawned = {p.role: p.process for p in self.peers.values() if p.process is not None}
        signalled: set[str] = set()
        for sig in (None, signal.SIGTERM, signal.SIGKILL):
            if sig is not None:
                for role, proc in spawned.items():
                    if proc.poll() is None:
                        if sig == signal.SIGKILL:
                            proc.send_signal(signal.SIGCONT)  # a suspended node, too
                        proc.send_signal(sig)
                        signalled.add(role)
            deadline = time.monotonic() + (grace if sig is None else STOP_GRACE / 2)
            while time.monotonic() < deadline and any(p.poll() is None for p in spawned.values()):
                time.sleep(0.01)
        for proc in spawned.values():
            proc.wait()
        return signalled

    def _check_exits(self, signalled: set[str]) -> None:
        """A node that reported "done" must still end cleanly: a crash at exit (a plant library that
        corrupts the heap as the process ends, say) fails the run, named, never hidden."""
        for peer in self.peers.values():
            if peer.process is None:
                continue
            code = peer.process.returncode
            if peer.role in signalled:
                raise LaunchError(f"{describe(peer.role)} did not exit after the run; it was ended "
                                  f"({_exit_reason(code)})\n  stderr of {peer.role}:\n{peer.stderr_tail()}")
            if code != 0:
                raise LaunchError(f"{describe(peer.role)} reported done but then ended with {_exit_reason(code)}"
                                  f"\n  stderr of {peer.role}:\n{peer.stderr_tail()}")


def _chunk(name: str) -> str:
    """A scenario name made fit for a run id."""
    return "".join(c if c.isalnum() or c in "_.-" else "-" for c in name)[:40] or "run"


def _exit_reason(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def launch(spec: RunSpec, options: LaunchOptions) -> LaunchResult:
    """`ncs up`; Ctrl-C ends the run and raises KeyboardInterrupt after every node has stopped."""
    return Launcher(spec, options).run()


def _why_stopped(exc: BaseException) -> str:
    """What the recording's end record says of a run the launcher stopped: the signal that stopped
    it (ncs.cli.signals.Stopped names it), or the first line of the failure."""
    signal_name = getattr(exc, "signal", None)
    if isinstance(signal_name, str):
        return f"stopped by {signal_name}"
    first = str(exc).strip().splitlines()
    return f"stopped: {first[0] if first else type(exc).__name__}"
