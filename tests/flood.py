"""A local neighbour holding a run's TCP ports, for tests/test_up_neighbour.py. Standard library only:
the tests start it as a second OS user (`nobody`), who cannot read this project's environment.

    python3 tests/flood.py HALF_OPEN IDLE HOST:PORT...

On every port it holds HALF_OPEN connections that send a few bytes and then nothing (garbage,
or the start of a Zenoh frame whose length promises far more) and IDLE connections that send
nothing at all. Whatever the other end closes is opened again at once, so the count holds for
as long as this runs. It prints `holding N` once the N connections are open the first time,
and ends when its standard input closes.
"""

from __future__ import annotations

import os
import selectors
import socket
import sys
import threading

# the first bytes of a half-open connection, taken in turn: garbage, and a Zenoh TCP frame
# header (16-bit length, little-endian) announcing 65,535 bytes of which only two ever come
OPENINGS = (b"\x13\x37garbage", b"\xff\xff\x01\x02")


def _open(address: tuple[str, int], opening: bytes) -> socket.socket | None:
    try:
        sock = socket.create_connection(address, timeout=5)
        if opening:
            sock.sendall(opening)
        sock.setblocking(False)
        return sock
    except OSError:
        return None


def hold(targets: list[tuple[str, int]], half_open: int, idle: int, stop: threading.Event) -> None:
    """Keep every connection open, reopening those the other end closed, until `stop`."""
    wanted = [(address, OPENINGS[i % len(OPENINGS)] if i < half_open else b"")
              for address in targets for i in range(half_open + idle)]
    events = selectors.DefaultSelector()
    missing = list(wanted)
    announced = False
    while not stop.is_set():
        while missing:
            address, opening = missing.pop()
            sock = _open(address, opening)
            if sock is None:
                missing.append((address, opening))
                break  # the port refuses now (its backlog is full): try again after a look at the others
            events.register(sock, selectors.EVENT_READ, (address, opening))
        if not missing and not announced:
            print(f"holding {len(wanted)}", flush=True)
            announced = True
        for key, _ in events.select(timeout=0.05):
            sock = key.fileobj
            assert isinstance(sock, socket.socket)
            try:
                data = sock.recv(65536)
            except OSError:
                data = b""
            if not data:  # closed by the other end: open it again
                events.unregister(sock)
                sock.close()
                missing.append(key.data)


def main() -> None:
    half_open, idle = int(sys.argv[1]), int(sys.argv[2])
    targets = []
    for target in sys.argv[3:]:
        host, _, port = target.rpartition(":")
        targets.append((host, int(port)))
    stop = threading.Event()
    worker = threading.Thread(target=hold, args=(targets, half_open, idle, stop), daemon=True)
    worker.start()
    sys.stdin.read()  # until the test closes it (or dies)
    stop.set()
    worker.join(timeout=5)
    os._exit(0)


if __name__ == "__main__":
    main()
