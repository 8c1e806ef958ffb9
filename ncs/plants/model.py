"""The plant's linear model, and the design made for it.

A linear plant's model is the scenario's A and B. An FMU plant's comes from its FMU: the FMU is
built if needed, its variables checked against the mapping, and A and B linearized at the
operating point when the scenario does not give them. That is file and FMU work, so it happens
here, once per command, and never while a scenario is validated.

A process that does not run the plant never loads its FMU (ncs.plants.fmu says why): `ncs up`'s
launcher has the FMU checked and linearized by a short-lived child process (`python -P -m
ncs.plants.model`, the scenario on stdin, A and B back as JSON) and hands A and B to every role;
a role other than the plant takes them as given.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace

from ncs.errors import RunError, ScenarioError
from ncs.network import channel
from ncs.plants import disturbance
from ncs.scenario import Scenario, keyed_error, loop_scenarios
from ncs.scheme import design
from ncs.scheme.design import Design

Model = tuple[list[list[float]], list[list[float]]]
CHILD_TIMEOUT = 300.0  # s for the child to build (gcc), open, check and linearize the FMU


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
    """The design every role of a run uses, its plant's model taken from the plant itself, its laws checked."""
    return laws_checked(design.build(sc, linear_model(sc)))


def laws_checked(d: Design) -> Design:
    """`d`, once the laws its scenario names (the channel's delay and loss, the disturbance) are
    found and their parameters validated: a plug-in not allowed (nothing of it imported) or a wrong
    parameter is refused here, before any role runs (ncs.plugins)."""
    channel.laws(d)
    disturbance.law(d)
    return d


def loop_designs(d: Design) -> list[Design]:
    """The design of each loop on the network of `d`'s scenario (ncs.scenario.loop_scenarios):
    copies of its loop share `d`'s modes (a seed draws the disturbance, never the design); each
    [[loop]] table's loop is designed on its own."""
    loops = loop_scenarios(d.scenario)
    if not d.scenario.loop:
        return [replace(d, scenario=sc) for sc in loops]
    return [design_for(sc) for sc in loops]


def linear_model_elsewhere(sc: Scenario, check: bool) -> Model:
    """(A, B) without loading the plant's FMU in this process: as the scenario gives them unless
    `check`; otherwise (or when it gives none) from a child process that builds, checks and
    linearizes the FMU, and exits. The child's ScenarioError is raised here, word for word."""
    if sc.plant.fmu is None or (not check and sc.plant.A is not None and sc.plant.B is not None):
        return linear_model(sc)
    try:
        done = subprocess.run([sys.executable, "-P", "-m", "ncs.plants.model"], input=sc.model_dump_json(),
                              capture_output=True, text=True, timeout=CHILD_TIMEOUT, check=False)
    except subprocess.TimeoutExpired:
        raise RunError(f"plant.fmu.path = {sc.plant.fmu.path}: checking the FMU took over {CHILD_TIMEOUT:g} s") from None
    try:
        reply = json.loads(done.stdout)
    except json.JSONDecodeError:
        tail = " | ".join(done.stderr.strip().splitlines()[-5:]) or "nothing on stderr"
        raise RunError(f"plant.fmu.path = {sc.plant.fmu.path}: the process that checks the FMU ended with exit "
                       f"code {done.returncode} ({tail})") from None
    if "error" in reply:
        raise ScenarioError(reply["error"])
    return reply["A"], reply["B"]


def model_overrides(sc: Scenario, model: Model) -> list[str]:
    """`--set` lines that give a scenario its plant's A and B, exactly (JSON floats round-trip)."""
    if sc.plant.A is not None and sc.plant.B is not None:
        return []
    A, B = model
    return [f"plant.A={json.dumps(A)}", f"plant.B={json.dumps(B)}"]


def _child() -> None:
    """`python -P -m ncs.plants.model`: the scenario (JSON) on stdin, {"A", "B"} or {"error"} out."""
    sc = Scenario.model_validate_json(sys.stdin.read())
    try:
        A, B = linear_model(sc)
        reply: dict[str, object] = {"A": A, "B": B}
    except ScenarioError as exc:
        reply = {"error": str(exc)}
    sys.stdout.write(json.dumps(reply))
    sys.stdout.flush()
    os._exit(0)  # the FMU was loaded here: end without the interpreter's teardown (ncs.plants.fmu)


if __name__ == "__main__":
    _child()
