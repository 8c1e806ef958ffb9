"""Disturbance laws: w(t), piecewise constant over each tick, |w_j| <= M for every element.

w acts on the state (n elements, x' = A x + B u + w), or, for an FMU plant with
plant.fmu.w = "input", on its control inputs (m elements, x' = A x + B (u + w)); `on_state` is
what a draw amounts to on the state either way, which is what a run records.

Seeded from the scenario's seed, so a run is reproducible; uniform draws use Python's Mersenne
Twister `random()`, whose stream is the same on every platform and Python version.

A draw is called once per tick with what the plant role knows then: the tick k, x(t_k) and the
role's inputs of that tick (the controller's frame of tick k - 1). Each kind is a class of the
registry `DISTURBANCES` (`plant.disturbance.kind`: a built-in name or a user's "module:Class",
docs/plugins.md), which declares what the sensor's promises may rest on: `known_ahead` (w follows
from the tick and the seed alone, so the sensor may replay it: ncs.roles.promises) and `mode_bound`
(the largest |(P^-1 w)_i| it produces). The closed-loop adversary (`kind = "adversarial"`) runs
shadow copies of the roles and is built by them (ncs.roles.adversary): it declares `shadows_roles`.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Mapping
from typing import ClassVar

from ncs import plugins
from ncs.numeric import exact
from ncs.scenario import DISTURBANCE_KINDS
from ncs.scheme.design import ChannelMode, Design, disturbance_row, worst_vertex

Vector = tuple[float, ...]
Draw = Callable[[int, Vector, Mapping[str, object]], Vector]  # (k, x(t_k), inputs) -> w over [t_k, t_{k+1})


class DisturbanceLaw(plugins.PlugIn):
    """A disturbance law: subclass it, give it a `Params` model (ncs.Params) if it takes parameters,
    and define `draw`. `self.M` is plant.disturbance.bound, which every |w_j| must keep within (the
    design's J and g assume it); `self.size` the elements of w; `self.rng` its random stream."""

    # w depends on the tick and the seed alone, not on x or the inputs: the sensor may draw it
    # ahead from the same seed and promise quiet ticks on it (ncs.roles.promises); False for a law
    # that watches the loop
    known_ahead: ClassVar[bool] = True
    shadows_roles: ClassVar[bool] = False  # w chosen by shadow copies of the loop's roles (ncs.roles.adversary)

    def __init__(self, design: Design, params: plugins.Params, rng: random.Random) -> None:
        plant = design.scenario.plant
        self.design = design
        self.params = params
        self.rng = rng
        self.M = plant.disturbance.bound
        self.size = plant.m if plant.w_through_u else plant.n  # how many elements w has

    def draw(self, tick: int, x: Vector, inputs: Mapping[str, object]) -> Vector:
        """w over [t_k, t_{k+1}) for k = `tick`, knowing `x` = x(t_k) and the plant role's `inputs`."""
        raise NotImplementedError

    def mode_bound(self, cm: ChannelMode) -> float:
        """The largest |(P^-1 w)_i| the law can produce for channel mode `cm`: M_true (never the
        design's M, which disturbance_bound = "paper" makes smaller) unless the law knows better."""
        return cm.M_true


class Steady(DisturbanceLaw):
    """A law whose w is the same every tick: `value`, worked out once."""

    def __init__(self, design: Design, params: plugins.Params, rng: random.Random) -> None:
        super().__init__(design, params, rng)
        self._value = self.value()

    def value(self) -> Vector:
        raise NotImplementedError

    def draw(self, tick: int, x: Vector, inputs: Mapping[str, object]) -> Vector:
        return self._value


class NoDisturbance(Steady):
    """w = 0 (kind = "none", or bound = 0 whatever the kind)."""

    def value(self) -> Vector:
        return (0.0,) * self.size

    def mode_bound(self, cm: ChannelMode) -> float:
        return 0.0


class Uniform(DisturbanceLaw):
    """Every element uniform in [-M, M], drawn afresh each tick."""

    def draw(self, tick: int, x: Vector, inputs: Mapping[str, object]) -> Vector:
        M, draw = self.M, self.rng.random
        return tuple([M * (2 * draw() - 1) for _ in range(self.size)])


class Constant(Steady):
    """plant.disturbance.value every tick (default: every element M)."""

    def value(self) -> Vector:
        value = self.design.scenario.plant.disturbance.value
        return tuple(value) if value is not None else (self.M,) * self.size

    def mode_bound(self, cm: ChannelMode) -> float:
        """The actual row product of the constant w when its value is given."""
        plant = self.design.scenario.plant
        value = plant.disturbance.value
        if value is None:
            return cm.M_true
        row = disturbance_row(cm.row, self.design.B, plant.w_through_u)
        return float(exact.modulus(complex(sum(r * v for r, v in zip(row, value)))))


class Worst(Steady):
    """The corner of the box |w_j| <= M that pushes the first channel mode hardest: its disturbance
    (P^-1 w)_i then reaches the largest modulus the mode can see."""

    def value(self) -> Vector:
        design = self.design
        row = (disturbance_row(design.channel_modes[0].row, design.B, design.scenario.plant.w_through_u)
               if design.channel_modes else (1.0,) * self.size)
        return tuple(self.M * c for c in worst_vertex(row))


class Sine(DisturbanceLaw):
    """M sin(2 pi f t_k) on every element, f = plant.disturbance.frequency."""

    def draw(self, tick: int, x: Vector, inputs: Mapping[str, object]) -> Vector:
        omega = 2 * math.pi * self.design.scenario.plant.disturbance.frequency
        return (self.M * exact.sin(omega * tick * self.design.dt),) * self.size


class Adversarial(DisturbanceLaw):
    """The closed-loop adversary: built by the roles it shadows (ncs.roles.adversary), not here."""

    known_ahead = False
    shadows_roles = True

    def draw(self, tick: int, x: Vector, inputs: Mapping[str, object]) -> Vector:
        raise NotImplementedError("ncs.roles.adversary.Adversary draws this disturbance")


DISTURBANCES = plugins.Registry("plant.disturbance.kind", DisturbanceLaw, plugins.DISTURBANCES, DISTURBANCE_KINDS, {
    "none": NoDisturbance, "uniform": Uniform, "constant": Constant, "worst": Worst, "sine": Sine,
    "adversarial": Adversarial})


def law(design: Design) -> DisturbanceLaw:
    """The scenario's disturbance law, found (a plug-in imported only when allowed) and its params
    validated, with a fresh stream from the scenario's seed (a second call draws the same w again);
    `NoDisturbance` for bound = 0, whatever the kind."""
    sc = design.scenario
    d = sc.plant.disturbance
    cls, params = DISTURBANCES.resolve(d.kind, d.params)
    return (cls if d.bound > 0 else NoDisturbance)(design, params, random.Random(f"{sc.seed}:disturbance"))


def on_state(design: Design) -> Callable[[Vector], Vector]:
    """w as the state sees it: itself, or B w when it enters with u (plant.fmu.w = "input")."""
    if not design.scenario.plant.w_through_u:
        return lambda w: w
    B = design.B
    return lambda w: tuple(sum(b * v for b, v in zip(row, w)) for row in B)
