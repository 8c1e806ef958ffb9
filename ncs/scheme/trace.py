"""Delay traces, read at design: the file `channel.delay = "trace"` replays (docs/channel.md).

The paper's channel delays every packet by at most gamma. A trace replays measured or modelled
delays, which may pass gamma; the design reads it once, in whole ticks (`Design.delay_trace`), and
the trace delay law (ncs.network.delay) hands them out in order. The channel's laws themselves,
delay and loss, live with the network models (ncs.network).
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import os
from collections.abc import Iterable, Iterator
from typing import BinaryIO

from ncs import shipped
from ncs.errors import ScenarioError
from ncs.files import open_regular
from ncs.scenario import Scenario, keyed_error

MAX_TRACE_BYTES = 2**24  # a trace of a million delays is some 10 MB


def trace_file(sc: Scenario) -> str:
    """The path of the scenario's trace: a shipped one by name, else the file as resolved on load."""
    name = sc.channel.trace or ""
    found = shipped.trace(name)
    return str(found) if found is not None else name


def parse_trace(text: str, where: str, limit: int | None = None) -> tuple[float, ...]:
    """Delays in seconds: one number a line, or CSV whose header has a `delay` column; blank lines
    and lines starting with # are skipped; at most `limit` delays (None: all). A ValueError names
    the line and what was expected, never what the line holds: a trace path may name any file."""
    return _parsed(enumerate(text.splitlines(), 1), where, limit)


def _parsed(numbered: Iterable[tuple[int, str]], where: str, limit: int | None) -> tuple[float, ...]:
    """The delays of `numbered` (line number, text) lines, read only as far as `limit` delays."""
    lines: Iterator[tuple[int, str]] = ((n, line) for n, line in numbered if line.strip() and not line.lstrip().startswith("#"))
    first = next(lines, None)
    if first is None:
        raise ValueError(f"{where}: holds no delay (one delay in seconds a line, or CSV with a delay column)")
    column = None
    if "," in first[1] or not _is_number(first[1]):
        names = [h.strip() for h in next(csv.reader(io.StringIO(first[1])))]
        if "delay" not in names:
            raise ValueError(f"{where}, line {first[0]}: is neither a delay in seconds nor a CSV header with a column "
                             f"named delay (of its {len(names)} columns none is)")
        column = names.index("delay")
    else:
        lines = itertools.chain([first], lines)
    out: list[float] = []
    for n, line in itertools.islice(lines, limit):
        cells = next(csv.reader(io.StringIO(line))) if column is not None else [line]
        where_n = f"{where}, line {n}"
        if column is not None and column >= len(cells):
            raise ValueError(f"{where_n}: has {len(cells)} columns, no column {column + 1} (delay)")
        try:
            value = float(cells[column or 0])
        except ValueError:
            raise ValueError(f"{where_n}: {'its delay column' if column is not None else 'the line'} is not a "
                             "number (a delay in seconds)") from None
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{where_n}: the delay {value:g} must be a finite number > 0 (s)")
        out.append(value)
    if not out:
        raise ValueError(f"{where}: holds no delay below its header")
    return tuple(out)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _file_lines(handle: BinaryIO, where: str) -> Iterator[tuple[int, str]]:
    """The file's lines, numbered from 1, read one at a time and no further than MAX_TRACE_BYTES
    (a file such as /proc/self/environ tells no size beforehand)."""
    if os.fstat(handle.fileno()).st_size > MAX_TRACE_BYTES:
        raise ValueError(f"{where}: larger than {MAX_TRACE_BYTES // 2**20} MB")
    left = MAX_TRACE_BYTES
    for n in itertools.count(1):
        raw = handle.readline(left + 1)
        if not raw:
            return
        left -= len(raw)
        if left < 0:
            raise ValueError(f"{where}: larger than {MAX_TRACE_BYTES // 2**20} MB")
        try:
            yield n, raw.decode()
        except UnicodeDecodeError as exc:
            raise ValueError(f"{where}, line {n}: not text (its byte {exc.start + 1} is not UTF-8)") from None


def read_trace(sc: Scenario, limit: int | None = None) -> tuple[float, ...]:
    """The trace's delays in seconds, as written, read only as far as its first `limit` delays
    (None: all): what a run can draw, however long the file. A ScenarioError naming channel.trace
    when the file cannot be read or does not parse, with the line, never its content."""
    path = trace_file(sc)
    try:
        with open_regular(path) as handle:
            return _parsed(_file_lines(handle, path), path, limit)
    except OSError as exc:
        raise keyed_error(sc, "channel.trace", f"cannot read the trace ({exc.strerror}); give a file of delays in "
                          f"seconds, or one of the shipped {', '.join(shipped.trace_names())}") from None
    except ValueError as exc:
        raise ScenarioError(f"channel.trace = {sc.channel.trace}: {exc}") from None


def trace_ticks(sc: Scenario, modes: int) -> tuple[int, ...]:
    """The trace's delays times channel.trace_scale, in whole ticks by the rule gamma's longest
    draw is found by (`Scenario.delay_ticks`), at least one: a delay of gamma gives the ticks of
    `delay = "max"`, one past gamma more than that. Only the first ticks x `modes` delays: the
    channel draws one a packet, and each of the `modes` channel modes sends at most one a tick,
    so a run never draws more (nor cycles the trace before it has drawn them all)."""
    if sc.channel.delay != "trace":
        return ()
    scale = sc.channel.trace_scale
    return tuple(max(1, sc.delay_ticks(d * scale)) for d in read_trace(sc, max(1, sc.ticks * modes)))
