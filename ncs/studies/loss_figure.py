"""The loss figure of `ncs figures`: how the pendulum and the scalar plant degrade as the channel
loses packets, under the acknowledgement policy of ncs.scheme.acks (docs/channel.md).

The paper assumes no loss; the figure shows what its design does without that assumption: R_s
(retransmissions add packets) and the worst |z|/J over the seeds, against the probability that a
packet is lost. A plant "stops being bounded" at the smallest loss from which, at that loss and
every larger one swept, most of its runs diverged (their state left the bound the design implies
or stopped being finite: the run's plant check).
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ncs.record.loss_plot import LossCurve, loss_figure

LOSS = "channel.loss"
LOSS_RANGE = (0.0, 0.6)  # the losses swept: past where every shipped plant diverged, measured
PLANTS = (("pendulum", "pendulum", "C0"), ("scalar", "scalar", "C3"))  # (label, shipped scenario, colour)
PAPER = ("The paper assumes every packet arrives (Assumption on the channel: a delay of at most gamma, no "
         "loss); it states nothing about losses. This figure is ncs's own: the design run over a lossy channel.")


def unbounded_from(rows: Sequence[dict[str, Any]]) -> float | None:
    """The smallest loss at which, and at every larger loss swept, most runs diverged; None when no such loss."""
    by_loss = _by_loss(rows)
    found = None
    for loss in sorted(by_loss, reverse=True):
        runs = by_loss[loss]
        if 2 * sum(r["diverged"] for r in runs) <= len(runs):
            break
        found = loss
    return found


def _by_loss(rows: Sequence[dict[str, Any]]) -> dict[float, list[dict[str, Any]]]:
    out: dict[float, list[dict[str, Any]]] = {}
    for r in rows:
        out.setdefault(r[LOSS], []).append(r)
    return out


def curve(plant: str, rows: Sequence[dict[str, Any]], color: str) -> LossCurve:
    by_loss = _by_loss(rows)
    xs = sorted(by_loss)
    rates = [[r["R_s"] for r in by_loss[x]] for x in xs]
    return LossCurve(plant=plant, loss=xs, R_s=[statistics.fmean(v) for v in rates],
                     R_s_range=[(min(v), max(v)) for v in rates],
                     z_over_J=[max(r["max_z_over_J"] for r in by_loss[x]) for x in xs],
                     unbounded_from=unbounded_from(rows), color=color)


def draw(rows_by_plant: dict[str, list[dict[str, Any]]], seeds: int, duration: float, stem: Path,
         formats: Sequence[str]) -> tuple[str, list[Path], list[str]]:
    """The figure from each plant's sweep rows: (its title, its files, what the runs measured)."""
    curves = [curve(label, rows_by_plant[label], color) for label, _, color in PLANTS]
    title = "Packet loss: $R_s$ and the worst $|z|/J$ against the loss probability"
    notes = [f"{seeds} seed(s) x {duration:g} s per loss; independent losses (channel.loss = P); the sensor gives a "
             "packet up D + 1 ticks after it left and triggers again (docs/channel.md)."]
    files = loss_figure(title, curves, notes, stem, formats)
    measured = [f"{c.plant}: " + (f"stops being bounded from loss {c.unbounded_from:.3g} (most runs diverged there "
                                  "and at every larger loss swept)" if c.unbounded_from is not None
                                  else f"bounded at every loss swept (up to {c.loss[-1]:.3g})")
                + f"; R_s {c.R_s[0]:.3g} bit/s at loss {c.loss[0]:.3g}, {c.R_s[-1]:.3g} bit/s at {c.loss[-1]:.3g}"
                for c in curves]
    return title, files, measured
