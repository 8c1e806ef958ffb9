"""Plant role: outputs x(t_k); consumes u_{k-1} (held over the previous tick) to get there."""

from __future__ import annotations

from collections.abc import Callable, Mapping

from ncs.plants import Plant, disturbance
from ncs.plants.disturbance import Draw
from ncs.roles.adversary import Adversary
from ncs.roles.dataflow import Plain
from ncs.roles.frames import ControllerFrame, PlantFrame
from ncs.scheme.design import Design


def disturbance_for(design: Design) -> Draw:
    """The scenario's disturbance: its law's draw, or the closed-loop adversary for a law that
    declares it shadows the roles (kind = "adversarial")."""
    law = disturbance.law(design)
    return Adversary(design) if law.shadows_roles else law.draw


class PlantRole(Plain):
    name = "plant"

    def __init__(self, plant: Plant, disturbance: Draw,
                 on_state: Callable[[tuple[float, ...]], tuple[float, ...]] = lambda w: w) -> None:
        self._plant = plant
        self._disturbance = disturbance
        self._on_state = on_state  # what the frame carries: w as the state sees it (B w when w enters with u)
        self._w: tuple[float, ...] = ()

    def step(self, tick: int, inputs: Mapping[str, object]) -> PlantFrame:
        if tick == 0:
            x = self._plant.reset()
        else:
            ctrl = inputs["controller"]
            assert isinstance(ctrl, ControllerFrame)
            x = self._plant.advance(ctrl.u, self._w)
        self._w = self._disturbance(tick, x, inputs)  # w over [t_k, t_{k+1}), chosen knowing x(t_k)
        return PlantFrame(x, self._on_state(self._w))

    def close(self) -> None:
        self._plant.close()
