"""The signals that end a command as Ctrl-C does: SIGINT, SIGTERM (what `timeout`, systemd and CI
cancellations send) and SIGHUP (a closed terminal). Each unwinds the command like Ctrl-C, so every
`finally` runs, roles are stopped and files finished; the command then exits 128 + the signal's
number, as a shell reports a process that signal ended (130, 143, 129)."""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Stopped(KeyboardInterrupt):
    """One of STOP_SIGNALS arrived; `code` is the exit code that says which."""

    def __init__(self, signum: int) -> None:
        self.signal = signal.Signals(signum).name
        self.signum = signum
        self.code = 128 + signum
        super().__init__(self.signal)


@contextmanager
def _handling(handler: Callable[[int, FrameType | None], None]) -> Iterator[None]:
    previous = {s: signal.signal(s, handler) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)


class StopOnSignals:
    """A stop signal ends a run at the next tick boundary, never in the middle of writing a tick or
    a chunk: the handler only notes the signal and `check`, an observer that runs after the
    recorder, raises `Stopped`. A second signal raises at once, for a run that no longer ticks; so
    does the first with `at_once_before_ticks` until `check` first runs (a run that waits for a
    viewer has no tick to end at).
    (Python's default SIGTERM ends the process without unwinding, leaving the file unfinished.)"""

    def __init__(self, at_once_before_ticks: bool = False) -> None:
        self.signum: int | None = None
        self._ticking = not at_once_before_ticks

    def _note(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is not None or not self._ticking:
            raise Stopped(signum)
        self.signum = signum

    def check(self, tick: int, frames: dict[str, object]) -> None:
        self._ticking = True
        if self.signum is not None:
            raise Stopped(self.signum)

    @contextmanager
    def installed(self) -> Iterator[StopOnSignals]:
        with _handling(self._note):
            yield self


@contextmanager
def raising() -> Iterator[None]:
    """The first stop signal raises `Stopped` where the program is (as Ctrl-C raises
    KeyboardInterrupt); later ones are ignored, so that the stopping it starts (bounded by its
    own timeouts) is not itself cut short."""
    def first(signum: int, frame: FrameType | None) -> None:
        for s in STOP_SIGNALS:
            signal.signal(s, signal.SIG_IGN)
        raise Stopped(signum)

    with _handling(first):
        yield
