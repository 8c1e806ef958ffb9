"""`ncs sim --live` and `ncs up --live`: a run served over the Foxglove WebSocket protocol while it goes on.

The server is a second sink on the recorder's foxglove-sdk context, beside the MCAP file: the
same channels, schemas and message bytes. Each client has a bounded queue in the SDK, which
drops that client's oldest messages when it falls behind (and disconnects a client whose control
queue fills): a slow or vanished subscriber never blocks the run. `Pacer` holds a virtual-time
run to a multiple of real time, so a person can follow it.
"""

from __future__ import annotations

import time
from typing import Any

from ncs.record.mcap import FoxgloveSink, Recorder

LOOPBACK = "127.0.0.1"
BACKLOG = 4096  # messages queued per client before its oldest are dropped: a few seconds of a run


def serve(rec: Recorder, port: int, host: str = LOOPBACK) -> Any:
    """Start the Foxglove WebSocket server for the recorder's channels; returns it (call `.stop()`)."""
    import foxglove

    sink = rec.sink
    if not isinstance(sink, FoxgloveSink):
        raise ValueError("a live run needs the recorder's foxglove-sdk writer")
    try:
        return foxglove.start_server(name="ncs", host=host, port=port, context=sink.context,
                                     message_backlog_size=BACKLOG)
    except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types for a port it cannot bind
        raise ValueError(f"--live: cannot serve on {host}:{port} ({exc}); choose another port") from None


class Pacer:
    """Holds tick k until (k + 1) dt / pace of wall time has passed since the start."""

    def __init__(self, dt: float, pace: float) -> None:
        self._step = dt / pace
        self._start = time.monotonic()

    def hold(self, tick: int) -> None:
        delay = self._start + (tick + 1) * self._step - time.monotonic()
        if delay > 0:
            time.sleep(delay)

    def observe(self, tick: int, frames: dict[str, object]) -> None:
        """As an observer of `simulate` (`ncs sim --pace`)."""
        self.hold(tick)
