"""`ncs sim --live` and `ncs up --live`: a run served over the Foxglove WebSocket protocol while it goes on.

The server is a second sink on the recorder's foxglove-sdk context, beside the MCAP file: the
same channels, schemas and message bytes. Each client has a bounded queue in the SDK, which
drops that client's oldest messages when it falls behind (and disconnects a client whose control
queue fills): a slow or vanished subscriber never blocks the run. `Pacer` holds a virtual-time
run to a multiple of real time, so a person can follow it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the MCAP writer is the recorder's: a role's process needs Pacer alone (ncs.runtime.node)
    from ncs.record.mcap import Recorder

LOOPBACK = "127.0.0.1"
BACKLOG = 4096  # messages queued per client before its oldest are dropped: a few seconds of a run


def serve(rec: Recorder, port: int, host: str = LOOPBACK, viewer: Viewer | None = None) -> Any:
    """Start the Foxglove WebSocket server for the recorder's channels; returns it (call `.stop()`).
    `viewer` learns when a client first subscribes to one of them."""
    import foxglove

    from ncs.record.mcap import FoxgloveSink

    sink = rec.sink
    if not isinstance(sink, FoxgloveSink):
        raise ValueError("a live run needs the recorder's foxglove-sdk writer")
    try:
        return foxglove.start_server(name="ncs", host=host, port=port, context=sink.context,
                                     message_backlog_size=BACKLOG,
                                     server_listener=None if viewer is None else viewer.listener())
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


class Viewer:
    """Whether a viewer has subscribed to a channel of the live server (`--wait-viewer`): the run
    starts on the first subscription, so the viewer gets every message from tick 0 on."""

    def __init__(self) -> None:
        self._subscribed = threading.Event()

    @property
    def here(self) -> bool:
        return self._subscribed.is_set()

    def listener(self) -> Any:
        """A foxglove-sdk ServerListener whose on_subscribe (called on the server's thread) notes it."""
        from foxglove.websocket import ServerListener

        subscribed = self._subscribed

        class Subscribed(ServerListener):
            def on_subscribe(self, client: Any, channel: Any) -> None:
                subscribed.set()

        return Subscribed()

    def wait(self, between: Callable[[], None]) -> None:
        """Until a viewer subscribes, however long a person takes; `between` runs every tenth of
        a second (to raise on a signal)."""
        while not self._subscribed.wait(0.1):
            between()
