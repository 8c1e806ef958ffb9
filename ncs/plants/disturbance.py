"""Disturbance realizations w(t), piecewise constant over each tick, |w_j| <= M for every element.

w acts on the state (n elements, x' = A x + B u + w), or, for an FMU plant with
plant.fmu.w = "input", on its control inputs (m elements, x' = A x + B (u + w)); `on_state` is
what a draw amounts to on the state either way, which is what a run records.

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
from ncs.scheme.design import Design, disturbance_row, worst_vertex

Vector = tuple[float, ...]
Draw = Callable[[int, Vector, Mapping[str, object]], Vector]  # (k, x(t_k), inputs) -> w over [t_k, t_{k+1})


def make(design: Design, seed: int) -> Draw:
    """The draw of w over [t_k, t_{k+1}) for the scenario's open-loop disturbance kind."""
    plant = design.scenario.plant
    d = plant.disturbance
    n = plant.m if plant.w_through_u else plant.n  # how many elements w has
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
        row = (disturbance_row(design.channel_modes[0].row, design.B, plant.w_through_u)
               if design.channel_modes else (1.0,) * n)
        value = tuple(M * c for c in worst_vertex(row))
        return lambda tick, x, inputs: value
    if d.kind == "sine":
        omega = 2 * math.pi * d.frequency
        dt = design.dt
        return lambda tick, x, inputs: (M * exact.sin(omega * tick * dt),) * n
    raise ValueError(f'plant.disturbance.kind = "{d.kind}" watches the loop: ncs.roles.adversary builds it, '
                     "not ncs.plants.disturbance.make")


def on_state(design: Design) -> Callable[[Vector], Vector]:
    """w as the state sees it: itself, or B w when it enters with u (plant.fmu.w = "input")."""
    if not design.scenario.plant.w_through_u:
        return lambda w: w
    B = design.B
    return lambda w: tuple(sum(b * v for b, v in zip(row, w)) for row in B)
