"""The network model past the paper's assumptions: delay traces and packet loss (docs/channel.md).

The paper's channel delays every packet by at most gamma and loses none. A trace
(`channel.delay = "trace"`) replays measured or modelled delays, which may pass gamma; a loss law
(`channel.loss`) drops packets, independently with probability P or in bursts from the two-state
Gilbert-Elliott chain. Both are drawn per packet, in the order the channel sees packets, from
their own random stream, so a run without loss draws exactly the delays it drew before.
"""

from __future__ import annotations

import csv
import io
import math
import random
from collections.abc import Callable

from ncs import shipped
from ncs.errors import ScenarioError
from ncs.files import open_regular
from ncs.scenario import GilbertLoss, Scenario, keyed_error

MAX_TRACE_BYTES = 2**24  # a trace of a million delays is some 10 MB

LossLaw = Callable[[], bool]  # one packet: True when the channel loses it


def trace_file(sc: Scenario) -> str:
    """The path of the scenario's trace: a shipped one by name, else the file as resolved on load."""
    name = sc.channel.trace or ""
    found = shipped.trace(name)
    return str(found) if found is not None else name


def parse_trace(text: str, where: str) -> tuple[float, ...]:
    """Delays in seconds: one number a line, or CSV whose header has a `delay` column; blank lines
    and lines starting with # are skipped. A ValueError names the line and what was expected."""
    lines = [(n, line) for n, line in enumerate(text.splitlines(), 1) if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise ValueError(f"{where}: holds no delay (one delay in seconds a line, or CSV with a delay column)")
    column = None
    first = lines[0][1]
    if "," in first or not _is_number(first):
        header = next(csv.reader(io.StringIO(first)))
        names = [h.strip() for h in header]
        if "delay" not in names:
            raise ValueError(f"{where}, line {lines[0][0]}: a CSV trace needs a column named delay (got {', '.join(names)})")
        column = names.index("delay")
        lines = lines[1:]
    out = []
    for n, line in lines:
        cell = next(csv.reader(io.StringIO(line)))[column] if column is not None else line
        try:
            value = float(cell)
        except (ValueError, IndexError):
            raise ValueError(f"{where}, line {n}: {cell.strip()[:40]!r} is not a delay in seconds") from None
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{where}, line {n}: the delay {value:g} must be a finite number > 0 (s)")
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


def read_trace(sc: Scenario) -> tuple[float, ...]:
    """The trace's delays in seconds, as written; a ScenarioError naming channel.trace when the
    file cannot be read or does not parse."""
    path = trace_file(sc)
    try:
        with open_regular(path) as handle:
            raw = handle.read(MAX_TRACE_BYTES + 1)
        if len(raw) > MAX_TRACE_BYTES:
            raise ValueError(f"{path}: larger than {MAX_TRACE_BYTES // 2**20} MB")
        return parse_trace(raw.decode(), path)
    except OSError as exc:
        raise keyed_error(sc, "channel.trace", f"cannot read the trace ({exc.strerror}); give a file of delays in "
                          f"seconds, or one of the shipped {', '.join(shipped.trace_names())}") from None
    except UnicodeDecodeError as exc:
        raise keyed_error(sc, "channel.trace", f"not a text file (byte {exc.start} is not UTF-8)") from None
    except ValueError as exc:
        raise ScenarioError(f"channel.trace = {sc.channel.trace}: {exc}") from None


def trace_ticks(sc: Scenario) -> tuple[int, ...]:
    """The trace's delays times channel.trace_scale, in whole ticks by the rule gamma's longest
    draw is found by (`Scenario.delay_ticks`), at least one: a delay of gamma gives the ticks of
    `delay = "max"`, one past gamma more than that."""
    if sc.channel.delay != "trace":
        return ()
    scale = sc.channel.trace_scale
    return tuple(max(1, sc.delay_ticks(d * scale)) for d in read_trace(sc))


def loss_law(sc: Scenario, seed: int) -> LossLaw | None:
    """Whether each packet is lost, per `channel.loss`; None for a channel that loses nothing."""
    loss = sc.channel.loss
    rng = random.Random(f"{seed}:loss")
    if isinstance(loss, GilbertLoss):
        return GilbertElliott(loss, rng)
    if loss == 0:
        return None
    return lambda: rng.random() < loss


class GilbertElliott:
    """The two-state Gilbert-Elliott loss chain, one step per packet (Gilbert 1960, Elliott 1963;
    named as in Hasslinger and Hohlfeld 2008): in the good state G a packet is delivered with
    probability k, in the bad state B with probability h; after each packet the state moves
    G -> B with probability p and B -> G with probability r. It starts in G."""

    def __init__(self, loss: GilbertLoss, rng: random.Random) -> None:
        self._loss, self._rng = loss, rng
        self.bad = False

    def __call__(self) -> bool:
        loss, rng = self._loss, self._rng
        lost = rng.random() >= (loss.h if self.bad else loss.k)
        self.bad = rng.random() < (1 - loss.r if self.bad else loss.p)
        return lost
