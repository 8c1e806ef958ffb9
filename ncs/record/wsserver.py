"""The Foxglove WebSocket server of a live run (`--live`, started by the recorder): the part of the protocol a
viewer of a run needs (serverInfo, advertise, subscribe, unsubscribe, message data), on a thread
and an event loop of its own, with every wait a viewer could make endless bounded."""

from __future__ import annotations

import asyncio
import json
import struct
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any

from ncs.record.live import BACKLOG, CLOSE_WAIT, DRAIN, FINISH, OPEN_TIMEOUT, Viewer

if TYPE_CHECKING:
    from websockets.asyncio.server import Server, ServerConnection

    from ncs.record.mcap import LoopsRecorder, Recorder

LOOPBACK = "127.0.0.1"

# foxglove-sdk names the protocol foxglove.sdk.v1, the successor of foxglove.websocket.v1 with
# the same messages; the Foxglove app offers the first, @foxglove/ws-protocol clients the second
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
NORMAL = 1000  # the WebSocket close code of a run that ended
MESSAGE_DATA = 0x01  # the protocol's binary opcode: subscription id u32, log time u64 (ns), payload
INCOMING = 1 << 16  # bytes a viewer's message may hold: subscribe and unsubscribe are a few dozen


def serve(rec: Recorder | LoopsRecorder, port: int, host: str = LOOPBACK, viewer: Viewer | None = None) -> LiveServer:
    """Serve the recorder's channels on `host`:`port` (0: a free port); returns the server (call
    `.stop()` once the run has ended). `viewer` learns when a client first subscribes to one of them.
    Raises ValueError naming the address if it cannot listen there."""
    server = LiveServer(host, port, rec.schemas, viewer)
    rec.also(server.log)
    return server


class LiveServer:
    """A Foxglove WebSocket server on its own thread and event loop; the logs of `log` are called
    from the run's thread, `stop` once, at the end."""

    def __init__(self, host: str, port: int, schemas: dict[str, dict[str, Any]], viewer: Viewer | None = None,
                 backlog: int = BACKLOG) -> None:
        """Serve one channel per topic of `schemas` (topic to the JSON Schema of its messages),
        every one advertised to every viewer (they are all known before a viewer can connect);
        listens on `host`:`port` before it returns, so a port it cannot take is an error now."""
        from websockets.asyncio.server import serve as ws_serve
        from websockets.typing import Subprotocol

        self._viewer = viewer
        self._backlog = backlog
        self._channels = [{"id": cid, "topic": topic, "encoding": "json", "schemaName": schema["title"],
                           "schemaEncoding": "jsonschema", "schema": json.dumps(schema)}
                          for cid, (topic, schema) in enumerate(schemas.items(), 1)]
        self._viewers: tuple[_Viewer, ...] = ()  # replaced, never changed, so the run's thread reads it whole
        self._connections: set[ServerConnection] = set()  # every accepted connection, handshake done or not
        self._loop = asyncio.new_event_loop()

        async def listen() -> Server:  # websockets' server is made inside its loop
            return await ws_serve(self._handle, host, port, subprotocols=[Subprotocol(p) for p in SUBPROTOCOLS],
                                  open_timeout=OPEN_TIMEOUT, close_timeout=CLOSE_WAIT, max_size=INCOMING,
                                  compression=None, create_connection=_tracked(self._connections))

        try:
            self._server = self._loop.run_until_complete(listen())
        except OSError as exc:
            self._loop.close()
            raise ValueError(f"--live: cannot serve on {host}:{port} ({exc.strerror or exc}); choose another port") \
                from None
        self.port = int(self._server.sockets[0].getsockname()[1])
        self._session = str(time.time_ns())
        self._thread = threading.Thread(target=self._loop.run_forever, name="ncs-live", daemon=True)
        self._thread.start()

    def log(self, topic: str) -> Callable[[bytes, int], None]:
        """The log(data, log_time_ns) of `topic`: it sends a message to every viewer subscribed to it."""
        cid = next(c["id"] for c in self._channels if c["topic"] == topic)

        def log(data: bytes, log_time: int) -> None:
            for viewer in self._viewers:
                sub = viewer.subscriptions.get(cid)
                if sub is not None:
                    viewer.push(struct.pack("<BIQ", MESSAGE_DATA, sub, log_time) + data)

        return log

    def stop(self) -> None:
        """The run has ended: every viewer gets what its queue holds (within `DRAIN`) and a normal
        close (within `CLOSE_WAIT`); the server is gone within `FINISH` whatever the viewers do."""
        if self._loop.is_closed():
            return
        ending = asyncio.run_coroutine_threadsafe(self._end(), self._loop)
        try:
            ending.result(timeout=FINISH)
        except TimeoutError:  # cannot happen unless the loop itself hangs: the thread is a daemon
            ending.cancel()
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=FINISH)
        if not self._thread.is_alive():
            self._loop.close()

    async def _end(self) -> None:
        self._server.close(close_connections=False)  # no new connections
        viewers, self._viewers = self._viewers, ()
        await _within(DRAIN, [v.drained() for v in viewers])
        await _within(CLOSE_WAIT, [v.close() for v in viewers])
        for connection in tuple(self._connections):  # the ones left: mid-handshake, or deaf to the close
            connection.transport.abort()
        await _within(CLOSE_WAIT, [self._server.wait_closed()])

    async def _handle(self, connection: ServerConnection) -> None:
        """One viewer, from its handshake to its close: what the server is, its channels, then its
        subscriptions; what it sends besides is ignored (ncs advertises no client capability)."""
        from websockets.exceptions import ConnectionClosed

        viewer = _Viewer(connection, self._loop, self._backlog)
        sending = asyncio.create_task(viewer.send())
        try:
            await connection.send(json.dumps({"op": "serverInfo", "name": "ncs", "capabilities": [],
                                              "supportedEncodings": [], "metadata": {}, "sessionId": self._session}))
            await connection.send(json.dumps({"op": "advertise", "channels": self._channels}))
            self._viewers = (*self._viewers, viewer)
            async for message in connection:
                if isinstance(message, str) and viewer.take(message, len(self._channels)) and self._viewer is not None:
                    self._viewer.subscribed()
        except ConnectionClosed:
            pass
        finally:
            self._viewers = tuple(v for v in self._viewers if v is not viewer)
            if not viewer.ending:  # at the run's end, `_end` finishes it
                sending.cancel()


def _tracked(connections: set[ServerConnection]) -> type[ServerConnection]:
    """websockets' connection, noted in `connections` from its accept to its loss: the server
    knows of a connection only once its handshake is done, and `_end` must cut the others too."""
    from websockets.asyncio.server import ServerConnection

    class Tracked(ServerConnection):
        def connection_made(self, transport: asyncio.BaseTransport) -> None:
            connections.add(self)
            super().connection_made(transport)

        def connection_lost(self, exc: Exception | None) -> None:
            connections.discard(self)
            super().connection_lost(exc)

    return Tracked


async def _within(seconds: float, waits: Iterable[Any]) -> None:
    """Until every one of `waits` has finished or `seconds` have passed; those left are cancelled."""
    tasks = [asyncio.ensure_future(w) for w in waits]
    if not tasks:
        return
    _, late = await asyncio.wait(tasks, timeout=seconds)
    for task in late:
        task.cancel()


class _Viewer:
    """One connected viewer: its subscriptions (channel id to its subscription id) and the queue
    of messages for it, at most `backlog` long (the oldest dropped first, and counted)."""

    def __init__(self, connection: ServerConnection, loop: asyncio.AbstractEventLoop, backlog: int) -> None:
        self.connection = connection
        self.subscriptions: dict[int, int] = {}
        self.dropped = 0
        self.ending = False
        self._queue: deque[bytes] = deque(maxlen=backlog)
        self._loop = loop
        self._wake = asyncio.Event()
        self._sender: asyncio.Task[None] | None = None

    def push(self, frame: bytes) -> None:
        """On the run's thread: queue `frame`, and wake the sender if it sleeps."""
        if len(self._queue) == self._queue.maxlen:
            self.dropped += 1
        self._queue.append(frame)
        if not self._wake.is_set():  # read across threads: at worst one wake-up too many
            self._loop.call_soon_threadsafe(self._wake.set)

    async def send(self) -> None:
        """The queue to the connection, in order, until the run's end has emptied it or the
        viewer has gone."""
        from websockets.exceptions import ConnectionClosed

        self._sender = asyncio.current_task()
        try:
            while True:
                while self._queue:
                    await self.connection.send(self._queue.popleft())
                if self.ending:
                    return
                self._wake.clear()
                if not self._queue:  # a push between the loop's last look and the clear
                    await self._wake.wait()
        except ConnectionClosed:
            pass

    async def drained(self) -> None:
        """Once the sender has sent all the queue holds (the run adds nothing more)."""
        self.ending = True
        self._wake.set()
        if self._sender is not None:
            await asyncio.shield(self._sender)

    async def close(self) -> None:
        """A normal close; its reason says how many messages this viewer lost, if it lost any."""
        if self._sender is not None:
            self._sender.cancel()  # still sending after DRAIN: a viewer that stopped reading
        lost = len(self._queue) + self.dropped
        reason = "the run ended" + (f"; {lost} messages dropped: the viewer read too slowly" if lost else "")
        await self.connection.close(NORMAL, reason)

    def take(self, message: str, channels: int) -> bool:
        """A viewer's text message: subscribe or unsubscribe (anything else is ignored); True if it
        subscribed to a channel."""
        try:
            op = json.loads(message)
            if op.get("op") == "subscribe":
                subscribed = False
                for sub in op["subscriptions"]:
                    cid, sid = sub["channelId"], sub["id"]
                    if type(cid) is int and type(sid) is int and 1 <= cid <= channels and 0 <= sid < 1 << 32:
                        self.subscriptions[cid] = sid
                        subscribed = True
                return subscribed
            if op.get("op") == "unsubscribe":
                gone = set(op["subscriptionIds"])
                self.subscriptions = {c: s for c, s in self.subscriptions.items() if s not in gone}
        except (ValueError, TypeError, KeyError, AttributeError):
            pass  # a malformed message from a viewer changes nothing
        return False
