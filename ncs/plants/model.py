"""The plant's linear model, and the design made for it.

A linear plant's model is the scenario's A and B. An FMU plant's comes from its FMU: the FMU is
built if needed, its variables checked against the mapping, and A and B linearized at the
operating point when the scenario does not give them. That is file and FMU work, so it happens
here, once per command, and never while a scenario is validated.
"""

from __future__ import annotations

from ncs.scenario import Scenario, keyed_error
from ncs.scheme import design
from ncs.scheme.design import Design

Model = tuple[list[list[float]], list[list[float]]]


def linear_model(sc: Scenario) -> Model:
    """(A, B) of x' = A x + B u + w for the scenario's plant."""
    if sc.plant.fmu is not None:
        from ncs.plants import fmu  # lazy: fmpy is imported for FMU plants only

        try:
            return fmu.model_of(sc.plant)
        except fmu.FmuError as exc:
            raise keyed_error(sc, f"plant.{exc.key}", exc.message) from None
    assert sc.plant.A is not None and sc.plant.B is not None  # validation requires both for a linear plant
    return sc.plant.A, sc.plant.B


def design_for(sc: Scenario) -> Design:
    """The design every role of a run uses, its plant's model taken from the plant itself."""
    return design.build(sc, linear_model(sc))
