"""`ncs sim --live` and `ncs up --live`: a run served over the Foxglove WebSocket protocol while it
goes on; the bounds that hold the server, and the viewer a run may wait for.

The server (`ncs.record.wsserver`, the recorder's alone) is fed by the recorder: the same channels, schemas and
message bytes as the MCAP file. Nothing a viewer does reaches the run: each
viewer has a bounded queue that drops its oldest messages when the viewer falls behind, a
connection that does not finish its handshake is dropped after `OPEN_TIMEOUT`, and stopping waits
at most `DRAIN` for every viewer to take its queue, then `CLOSE_WAIT` for it to answer the close
(code 1000), then cuts whoever is left. A live run is paced (ncs.runtime.clock.Paced), so a
person can follow it.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

BACKLOG = 4096  # messages queued per viewer before its oldest are dropped: a few seconds of a run
OPEN_TIMEOUT = 10.0  # s for a connection to finish its WebSocket handshake, else it is dropped
DRAIN = 2.0  # s at the run's end for every viewer to take what its queue still holds
CLOSE_WAIT = 1.0  # s for a viewer to answer the close before its connection is cut
FINISH = DRAIN + CLOSE_WAIT + 1.0  # s the server's stop takes at most (the last second: cutting, joining)


class Viewer:
    """Whether a viewer has subscribed to a channel of the live server (`--wait-viewer`): the run
    starts on the first subscription, so the viewer gets every message from tick 0 on."""

    def __init__(self) -> None:
        self._subscribed = threading.Event()

    @property
    def here(self) -> bool:
        return self._subscribed.is_set()

    def subscribed(self) -> None:
        """Called by the server (on its thread) when a viewer subscribes."""
        self._subscribed.set()

    def wait(self, between: Callable[[], None]) -> None:
        """Until a viewer subscribes, however long a person takes; `between` runs every tenth of
        a second (to raise on a signal)."""
        while not self._subscribed.wait(0.1):
            between()
