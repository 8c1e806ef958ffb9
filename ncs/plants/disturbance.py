"""Disturbance realizations w(t), piecewise constant over each tick, |w_j| <= M for every element.

Seeded from the scenario's seed, so a run is reproducible; uniform draws use Python's Mersenne
Twister `random()`, whose stream is the same on every platform and Python version.

A draw is called once per tick with what the plant role knows then: the tick k, x(t_k) and the
role's inputs of that tick (the controller's frame of tick k - 1). The kinds here are open loop
and look at the tick alone; the closed-loop adversary (`plant.disturbance.kind = "adversarial"`)
watches the loop through the same view and lives with the roles (ncs.roles.adversary), since it
runs shadow copies of them.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Mapping

from ncs.numeric import exact
from ncs.scheme.design import Design, worst_vertex

Vector = tuple[float, ...]
Draw = Callable[[int, Vector, Mapping[str, object]], Vector]  # (k, x(t_k), inputs) -> w over [t_k, t_{k+1})


def make(design: Design, seed: int) -> Draw:
    """The draw of w over [t_k, t_{k+1}) for the scenario's open-loop disturbance kind."""
    d = design.scenario.plant.disturbance
    n = design.scenario.plant.n
    M = d.bound
    if d.kind == "none" or M == 0:
        zero = (0.0,) * n
        return lambda tick, x, inputs: zero
    if d.kind == "uniform":
        draw = random.Random(f"{seed}:disturbance").random
        elements = range(n)
        return lambda tick, x, inputs: tuple([M * (2 * draw() - 1) for _ in elements])
    if d.kind == "constant":
        value = tuple(d.value) if d.value is not None else (M,) * n
        return lambda tick, x, inputs: value
    if d.kind == "worst":
        # the corner of the box |w_j| <= M that pushes the first channel mode hardest: its
        # disturbance (P^-1 w)_i then reaches the largest modulus the mode can see
        row = design.channel_modes[0].row if design.channel_modes else (1.0,) * n
        value = tuple(M * c for c in worst_vertex(row))
        return lambda tick, x, inputs: value
    if d.kind == "sine":
        omega = 2 * math.pi * d.frequency
        dt = design.dt
        return lambda tick, x, inputs: (M * exact.sin(omega * tick * dt),) * n
    raise ValueError(f'plant.disturbance.kind = "{d.kind}" watches the loop: ncs.roles.adversary builds it, '
                     "not ncs.plants.disturbance.make")
