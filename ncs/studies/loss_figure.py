"""The loss figure of `ncs figures`: how long the pendulum and the scalar plant survive a channel that
loses packets, with the recovery packet (ncs.scheme.recovery, the default) and without it
(`scheme.recovery = false`: the paper's packet after every give-up), docs/channel.md.

The paper assumes no loss; the figure shows what its design does without that assumption, as
survival over the horizon: the fraction of runs diverged by time t (the run's plant check: a mode
past its point of no return, ncs.scheme.no_return, or a state beyond the state bound), at t = the
horizon and a tenth of it, against the probability that a packet is lost; beside it R_s. A run of
length H has diverged by t <= H exactly when a run of length t of the same seed has (a run does not
look ahead), so one run per seed gives both times. The mean-square condition of the recovery packet,
p < e^{-2 A (D + 1) dt}, is marked per plant.
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ncs.plot.loss import LossCurve, loss_figure

LOSS = "channel.loss"
LOSS_RANGE = (0.0, 0.6)  # the losses swept: past both plants' mean-square limits with recovery (0.33, 0.57)
PLANTS = (("pendulum", "pendulum", "C0"), ("scalar", "scalar", "C3"))  # (label, shipped scenario, colour)
POLICIES = (("recovery", "scheme.recovery=true"), ("paper's packet", "scheme.recovery=false"))  # (label, override)
PAPER = ("The paper assumes every packet arrives (Assumption on the channel: a delay of at most gamma, no "
         "loss); it states nothing about losses. This figure is ncs's own: the design run over a lossy channel.")


def diverged_by(rows: Sequence[dict[str, Any]], t: float) -> float:
    """The fraction of `rows` (runs) diverged at or before t seconds."""
    return sum(r["diverged_at"] is not None and r["diverged_at"] <= t for r in rows) / len(rows)


def _by_loss(rows: Sequence[dict[str, Any]]) -> dict[float, list[dict[str, Any]]]:
    out: dict[float, list[dict[str, Any]]] = {}
    for r in rows:
        out.setdefault(r[LOSS], []).append(r)
    return out


def curve(plant: str, policy: str, rows: Sequence[dict[str, Any]], times: Sequence[float], color: str,
          loss_limit: float | None) -> LossCurve:
    by_loss = _by_loss(rows)
    xs = sorted(by_loss)
    return LossCurve(plant=plant, policy=policy, loss=xs, times=list(times),
                     diverged=[[diverged_by(by_loss[x], t) for x in xs] for t in times],
                     R_s=[statistics.fmean(r["R_s"] for r in by_loss[x]) for x in xs],
                     runs=len(by_loss[xs[0]]), loss_limit=loss_limit, color=color)


def _words(c: LossCurve) -> str:
    """What one plant and policy measured: the fraction diverged by each time, at the losses where it changes."""
    parts = []
    for t, fractions in zip(c.times, c.diverged):
        first = next((x for x, f in zip(c.loss, fractions) if f > 0), None)
        every = next((x for x, f in zip(c.loss, fractions) if f == 1), None)
        parts.append(f"by {t:g} s " + ("no run diverged at any loss swept" if first is None else
                                       f"the first runs diverged at loss {first:.3g}"
                                       + ("" if every is None else f", all from {every:.3g}")))
    return f"{c.plant}, {c.policy} ({c.runs} runs per loss): " + "; ".join(parts)


def draw(rows: dict[tuple[str, str], list[dict[str, Any]]], limits: dict[str, float], duration: float, stem: Path,
         formats: Sequence[str]) -> tuple[str, list[Path], list[str]]:
    """The figure from the sweep rows of each (plant, policy): (its title, its files, what the runs measured).
    `limits`: each plant's mean-square loss limit with recovery."""
    times = (duration / 10, duration)
    curves = [curve(label, policy, rows[label, policy], times, color, limits.get(label))
              for label, _, color in PLANTS for policy, _ in POLICIES]
    title = "Packet loss: the fraction of runs diverged by time t, with and without the recovery packet"
    notes = [f"{curves[0].runs} seed(s) x {duration:g} s per loss; independent losses (channel.loss = P); the "
             "benign disturbance of each scenario; diverged = past the point of no return or beyond the state "
             "bound (docs/channel.md)."]
    files = loss_figure(title, curves, notes, stem, formats)
    return title, files, [_words(c) for c in curves]
