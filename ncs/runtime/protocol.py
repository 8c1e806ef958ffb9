"""The control protocol of a distributed run, as typed values: the launcher's commands on the
run's control key (go, serve, stop, bye) and each node's status on its own status key.

A message is JSON only on the wire; each side builds and reads it here, so a field has one name
in one place. A status that does not parse is dropped and counted, as any malformed message is
(`ncs.transport.zenoh.read_json`); what a status says of its sender is never read from its body
(the key and the seal name the sender).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Literal

State = Literal["starting", "running", "done", "stopped", "error"]


@dataclass(frozen=True)
class Go:
    """The launcher's "go": every node starts its ticks, as this says."""

    t0: float | None = None  # real time: the wall time of tick 0
    pace: float | None = None  # virtual time held to this many times real time (the plant paces the loop)
    live: tuple[str, int] | None = None  # (host, port) the recorder serves the run on, Foxglove WebSocket


@dataclass(frozen=True)
class Serve:
    """Before go, with `ncs up --live --wait-viewer`: the recorder serves the run's channels now, so a
    viewer can subscribe before tick 0 (said again every heartbeat while the launcher waits)."""

    live: tuple[str, int]  # (host, port) of the Foxglove WebSocket server


@dataclass(frozen=True)
class Stop:
    """End the run now (Ctrl-C, a signal, a failed role): every node stops and leaves."""

    reason: str = ""  # why, for the recording's end record: "stopped by SIGTERM"


@dataclass(frozen=True)
class Bye:
    """Every node reported done: each closes its session and ends."""


Command = Go | Serve | Stop | Bye
_NAMES: dict[type[Command], str] = {Go: "go", Serve: "serve", Stop: "stop", Bye: "bye"}


def command_message(run_id: str, command: Command) -> dict[str, Any]:
    """`command` as the JSON object sent on the run's control key."""
    return {"run": run_id, "cmd": _NAMES[type(command)], **asdict(command)}


def read_command(data: dict[str, Any]) -> tuple[object, Command | None]:
    """(the run id it names, the command, or None if it is none of go, serve, stop and bye)."""
    name = data.get("cmd")
    try:
        if name == "go":
            live = data.get("live")
            command: Command | None = Go(_number(data.get("t0")), _number(data.get("pace")),
                                         None if live is None else (str(live[0]), int(live[1])))
        elif name == "serve":
            command = Serve((str(data["live"][0]), int(data["live"][1])))
        else:
            command = Stop(str(data.get("reason", ""))) if name == "stop" else Bye() if name == "bye" else None
    except (TypeError, ValueError, IndexError, KeyError):
        command = None
    return data.get("run"), command


@dataclass(frozen=True, kw_only=True)
class Status:
    """A node's status: a heartbeat (tick, what it waits for), its "ready", "done" or "error"."""

    state: State
    tick: int = -1  # last tick completed
    waiting: tuple[str, int] | None = None  # (producer, tick) the node's loop is blocked on
    pid: int | None = None
    drops: dict[str, int] = field(default_factory=dict)  # messages dropped, by reason (zt.Drops.as_dict)
    drops_by_key: dict[str, dict[str, int]] = field(default_factory=dict)
    ready: bool = False  # subscribed and matched: it waits for go
    scenario: str | None = None  # with ready: the hash of the scenario it runs (ncs.runtime.roster)
    error: str | None = None  # state "error": what went wrong
    explained: bool = False  # the error says it all (a RunError): no need for the tail of its stderr
    cpu_s: float = 0.0  # with done: CPU seconds of the process from go to done
    windows: int = 0  # with a role's done: the frame messages (windows) it sent
    summary: dict[str, Any] | None = None  # with the recorder's done: the run's summary
    recording: str | None = None  # with the recorder's done: the MCAP file it wrote, if any
    viewer: bool = False  # the recorder's, after Serve: a viewer has subscribed (go may follow)

    def message(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_message(cls, data: dict[str, Any]) -> Status | None:
        """The status `data` says, or None if it is not one."""
        try:
            waiting = data.get("waiting")
            summary = data.get("summary")
            state = data["state"]
            if state not in ("starting", "running", "done", "stopped", "error"):
                return None
            return cls(state=state, tick=int(data.get("tick", -1)),
                       waiting=None if waiting is None else (str(waiting[0]), int(waiting[1])),
                       pid=None if data.get("pid") is None else int(data["pid"]),
                       drops={str(k): int(v) for k, v in dict(data.get("drops") or {}).items()},
                       drops_by_key={str(k): {str(r): int(n) for r, n in dict(c).items()}
                                     for k, c in dict(data.get("drops_by_key") or {}).items()},
                       ready=bool(data.get("ready")), scenario=_text(data.get("scenario")),
                       error=_text(data.get("error")), explained=bool(data.get("explained")),
                       cpu_s=float(data.get("cpu_s") or 0.0), windows=int(data.get("windows") or 0),
                       summary=None if summary is None else dict(summary), recording=_text(data.get("recording")),
                       viewer=bool(data.get("viewer")))
        except (KeyError, TypeError, ValueError, IndexError):
            return None


def _number(value: object) -> float | None:
    return None if value is None else float(value)  # type: ignore[arg-type]  # a bad value raises, read_command catches


def _text(value: object) -> str | None:
    return None if value is None else str(value)
