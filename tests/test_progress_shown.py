"""A sweep or comparison shows a progress bar where a person watches it (an interactive prompt on a
terminal; a notebook's kernel likewise, through tqdm.auto), and none in a script, even on a terminal.

Both through a real terminal: the interpreter runs on a pseudo-terminal, as in a terminal window."""

from __future__ import annotations

import fcntl
import os
import pty
import struct
import subprocess
import sys
import termios
import time

import pytest

from support import ROOT, kill_group

STUDY = ('import ncs; sc = ncs.load("scalar", {"duration": 0.05}); '
         's = ncs.sweep(sc, {"channel.gamma": [0.02, 0.03]}); print("rows", len(s.rows))')


def _on_a_terminal(args: list[str], typed: str = "") -> str:
    """What `python ARGS` wrote to the terminal it ran on, `typed` typed into it."""
    main, child = pty.openpty()
    fcntl.ioctl(child, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))  # a window's 24 x 120: tqdm fits its bar to it
    proc = subprocess.Popen([sys.executable, *args], stdin=child, stdout=child, stderr=child, cwd=ROOT,
                            start_new_session=True)
    os.close(child)
    out = b""
    try:
        os.write(main, typed.encode())
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            try:
                chunk = os.read(main, 4096)
            except OSError:  # the child closed the terminal: it has ended
                break
            if not chunk:
                break
            out += chunk
        proc.wait(timeout=30)
    finally:
        os.close(main)
        kill_group(proc)  # type: ignore[arg-type]
    return out.decode(errors="replace")


@pytest.mark.timeout(180)
def test_a_sweep_at_the_interactive_prompt_shows_progress() -> None:
    shown = _on_a_terminal(["-i", "-q"], f"{STUDY}\nexit()\n")
    assert "rows 2" in shown, shown
    assert "sweep: 100%" in shown and "2/2" in shown, shown


@pytest.mark.timeout(180)
def test_a_script_on_a_terminal_shows_none() -> None:
    shown = _on_a_terminal(["-c", STUDY])
    assert "rows 2" in shown and "sweep" not in shown and "%|" not in shown, shown
