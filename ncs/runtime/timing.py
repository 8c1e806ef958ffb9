"""When the processes of a distributed run start, how fast they go and how long they wait for
each other.

Generous on purpose: a role on a loaded machine (a shared CI host, a sweep beside it) can take
many seconds to import, build its design and open its session, and a timeout that fires then
fails a run that was fine. A run that is really stuck is still named, only later.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

JOIN_TIMEOUT = 30.0  # s for every node to be ready at the start, and to leave after the end


@dataclass(frozen=True)
class Go:
    """What the launcher's "go" tells every node of how to run."""

    t0: float | None = None  # real time: the wall time of tick 0
    pace: float | None = None  # virtual time held to this many times real time (the plant paces the loop)
    live: tuple[str, int] | None = None  # (host, port) the recorder serves the run on, Foxglove WebSocket

    def message(self, run_id: str) -> dict[str, Any]:
        return {"run": run_id, "cmd": "go", "t0": self.t0, "pace": self.pace, "live": self.live}

    @classmethod
    def from_message(cls, data: dict[str, Any]) -> Go:
        live = data.get("live")
        return cls(data.get("t0"), data.get("pace"), None if live is None else (str(live[0]), int(live[1])))
