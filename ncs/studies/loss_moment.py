"""The measured second moment of the channel mode against the mean-square loss condition of the
recovery packet (ncs.scheme.recovery, docs/channel.md "Recovery"): the figure `loss-moment` of
`ncs figures` and what tests/test_loss_moment.py holds.

With recovery the loop is bounded in mean square iff the loss law's streak rate is below
p* = e^{-2 A (D + 1) dt}: the probability p itself for independent losses, rho(diag(1 - k, 1 - h) P)
for the Gilbert-Elliott chain. A run measures it by the running time-average of |z|^2/J^2 of its
channel mode over [0, t]: below p* it levels off (the loop is ergodic with a finite stationary
second moment), above it it grows without bound, as the longest streak of losses in [0, t] does:
roughly as t^(2 A (D + 1) dt / ln(1/p) - 1) under independent loss p.

That growth rides on the longest streak, so one seed's average jumps when a longer streak comes and
falls back between them; the figure and the test read it across seeds by the geometric mean of
`growth`, the running average at the horizon over that at a hundredth of it (1 where it levels off).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import cast

from ncs import scenario as scenario_module
from ncs.errors import ScenarioError
from ncs.plants.model import design_for
from ncs.plot.loss import MomentCurve, moment_figure
from ncs.roles.frames import SensorFrame
from ncs.runtime import local
from ncs.scenario import GilbertLoss, PluginLaw, Scenario
from ncs.scheme import recovery

EARLY = 100  # growth compares the running average at the horizon with that at the horizon / EARLY
POINTS = 13  # window ends, log-spaced from horizon / 1000 to the horizon
# the loss laws drawn (channel.loss values): independent losses on both sides of the scalar design's
# p* = 0.573, and two Gilbert-Elliott chains, one below p* (rate 0.3, mean loss 0.107) and one above
# (rate 0.81) at the mean loss 0.3 that is bounded when the losses are independent
PLANT = "scalar"  # the shipped scenario measured, with its own channel (its D, its delays)
LAWS = ("0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "0.7", "0.8",
        '{ kind = "gilbert", p = 0.1, r = 0.6, k = 1.0, h = 0.25 }',
        '{ kind = "gilbert", p = 0.05, r = 0.1, k = 1.0, h = 0.1 }')


def scenario(law: str, duration: float, plant: str = PLANT) -> Scenario:
    """The shipped `plant` with channel.loss = `law` (a TOML value) for `duration` s."""
    return scenario_module.load(plant, [f"channel.loss={law}", f"duration={duration}"])[0]


def streak_rate(sc: Scenario) -> float:
    """The scenario's loss law against p*: p for independent losses, rho(diag(1 - k, 1 - h) P) for a
    Gilbert-Elliott chain (ncs.scheme.recovery.gilbert_rate)."""
    loss = sc.channel.loss
    if isinstance(loss, PluginLaw):
        raise ScenarioError(f'channel.loss.kind = "{loss.kind}": a streak rate is known for the built-in loss laws only')
    return recovery.gilbert_rate(loss) if isinstance(loss, GilbertLoss) else float(loss)


def ends(ticks: int, points: int = POINTS) -> list[int]:
    """`points` window ends (ticks), log-spaced from ticks / 1000 to ticks, ticks / EARLY among them
    when points = POINTS."""
    return sorted({max(1, round(ticks * 10 ** (-3 * (points - 1 - i) / (points - 1)))) for i in range(points)})


def running_second_moment(sc: Scenario, at: Sequence[int]) -> list[float]:
    """The time-average of (z/J)^2 of the first channel mode over ticks [0, e), for each e in `at`
    (ticks, increasing, at most the run's): one `ncs sim` run of `sc`, z read at every tick from the
    sensor's frame (the monitor's z, before a reception at that tick)."""
    design = design_for(sc)
    J = design.channel_modes[0].J
    total, out, marks = 0.0, [], iter(at)
    mark = next(marks)

    def observe(tick: int, frames: dict[str, object]) -> None:
        nonlocal total, mark
        total += (cast(SensorFrame, frames["sensor"]).z[0] / J) ** 2
        if tick + 1 == mark:
            out.append(total / mark)
            mark = next(marks, -1)

    local.simulate(design, observers=[observe])
    return out


def growth(running: Sequence[float], at: Sequence[int]) -> float:
    """The running average at the last end over that at the end nearest last / EARLY."""
    early = min(range(len(at)), key=lambda i: abs(math.log(at[i] * EARLY / at[-1])))
    return running[-1] / running[early]


def geometric_mean(values: Sequence[float]) -> float:
    return math.exp(statistics.fmean(math.log(v) for v in values))


@dataclass(frozen=True, kw_only=True)
class Moment:
    """One loss law's runs: the running second moment per seed, and its growth across seeds."""

    label: str  # the loss law, for a legend
    rate: float  # p, or the Gilbert-Elliott rho: against p*
    limit: float  # p* of the design
    times: list[float]  # the window ends (s)
    running: list[list[float]]  # per seed, the running average of (z/J)^2 at each end
    growth: float  # geometric mean over the seeds of growth()


def label(sc: Scenario) -> str:
    """The loss law in words, for a legend."""
    loss = sc.channel.loss
    if isinstance(loss, GilbertLoss):
        return f"Gilbert-Elliott p {loss.p:g}, r {loss.r:g}, k {loss.k:g}, h {loss.h:g} (mean loss {loss.rate:.3g})"
    return f"independent p {loss:g}"


def measure(sc: Scenario, seeds: Sequence[int]) -> Moment:
    """`sc` run once per seed (its seed replaced), each measured at `ends`."""
    at = ends(sc.ticks)
    running = [running_second_moment(sc.model_copy(update={"seed": seed}), at) for seed in seeds]
    cm = design_for(sc).channel_modes[0]
    return Moment(label=label(sc), rate=streak_rate(sc), limit=recovery.loss_limit(cm.A, sc.max_delay_ticks, sc.dt),
                  times=[e * sc.dt for e in at], running=running,
                  growth=geometric_mean([growth(r, at) for r in running]))


def words(m: Moment) -> str:
    """What one loss law measured, against p*."""
    side = "below" if m.rate < m.limit else "above"
    return (f"{m.label}: rate {m.rate:.3g}, {side} p* = {m.limit:.3g}; the running average of |z|^2/J^2 at "
            f"{m.times[-1]:g} s over at {m.times[-1] / EARLY:g} s: {m.growth:.3g} (geometric mean of {len(m.running)} "
            f"seeds; at {m.times[-1]:g} s {min(r[-1] for r in m.running):.3g} to {max(r[-1] for r in m.running):.3g})")


def draw(moments: Sequence[Moment], stem: Path, formats: Sequence[str]) -> tuple[str, list[Path], list[str]]:
    """The figure `loss-moment`: (its title, its files, what the runs measured)."""
    curves = [MomentCurve(label=m.label, rate=m.rate, limit=m.limit, gilbert=m.label.startswith("Gilbert"),
                          times=m.times, running=[geometric_mean(col) for col in zip(*m.running)], growth=m.growth)
              for m in moments]
    title = ("Recovery under loss: the measured second moment of z against the mean-square condition "
             "(loss streak rate < p*)")
    first = moments[0]
    notes = [f"{PLANT} scenario, its own channel (D from gamma, uniform delays) and disturbance; "
             f"{len(first.running)} seed(s) x {first.times[-1]:g} s per loss law; scheme.recovery = true; "
             "z of the channel mode at every tick (docs/channel.md, 'Recovery').",
             "Below p* the running average levels off (growth ~ 1); above it, it grows with the horizon."]
    return title, moment_figure(title, curves, notes, stem, formats), [words(m) for m in moments]
