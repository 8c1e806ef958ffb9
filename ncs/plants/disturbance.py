"""Disturbance realizations w(t), piecewise constant over each tick, |w_j| <= M for every element.

Seeded from the scenario's seed, so a run is reproducible; uniform draws use Python's Mersenne
Twister `random()`, whose stream is the same on every platform and Python version.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable

from ncs.numeric import exact
from ncs.scheme.design import Design, worst_vertex

Draw = Callable[[int], tuple[float, ...]]


def make(design: Design, seed: int) -> Draw:
    """The function tick -> w over [t_k, t_{k+1}) for the scenario's disturbance kind."""
    d = design.scenario.plant.disturbance
    n = design.scenario.plant.n
    M = d.bound
    if d.kind == "none" or M == 0:
        zero = (0.0,) * n
        return lambda tick: zero
    if d.kind == "uniform":
        draw = random.Random(f"{seed}:disturbance").random
        elements = range(n)
        return lambda tick: tuple([M * (2 * draw() - 1) for _ in elements])
    if d.kind == "constant":
        value = tuple(d.value) if d.value is not None else (M,) * n
        return lambda tick: value
    if d.kind == "worst":
        # the corner of the box |w_j| <= M that pushes the first channel mode hardest: its
        # disturbance (P^-1 w)_i then reaches the largest modulus the mode can see
        row = design.channel_modes[0].row if design.channel_modes else (1.0,) * n
        value = tuple(M * c for c in worst_vertex(row))
        return lambda tick: value
    omega = 2 * math.pi * d.frequency
    dt = design.dt
    return lambda tick: (M * exact.sin(omega * tick * dt),) * n
