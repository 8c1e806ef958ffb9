"""The shipped FMUs in an importer that is not FMPy: libcosim (DNV's co-simulation library, through
libcosimpy; it loads FMUs with the FMI Library) reads each FMI 2.0 build, lists its variables, and
steps it under a changing input to the trajectory FMPy steps it to.

libcosim runs in a child process: it loads the FMU's binary with its own loader, and the rule that
only a process running a plant loads its FMU holds for the test process too.

The FMI 3.0 builds are not checked here: libcosim 0.0.6 refuses every FMI 3.0 FMU ("Unsupported
feature: Unsupported FMI version", for the shipped ones and one exported by pythonfmu3 alike), and
libcosimpy then passes the null slave on, so adding it ends the process with SIGSEGV; the last
test holds that this is still so, so a release that can load them is noticed."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from ncs import scenario
from ncs.plants import fmu_build
from ncs.plants.fmu import FmuPlant, bind, open_model

from support import SCENARIOS

pytest.importorskip("libcosimpy")

TICKS = 200

# argv: FMU, dt, {value reference: start value}, [x value references], [u value references], inputs per tick
LIBCOSIM = """
import json, sys
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

log_output_level(CosimLogLevel.ERROR)
path, dt = sys.argv[1], float(sys.argv[2])
start, xs, us, inputs = (json.loads(a) for a in sys.argv[3:7])
execution = CosimExecution.from_step_size(round(dt * 1e9))  # libcosim counts time in nanoseconds
slave = execution.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name="plant"))
names = {v.reference: v.name.decode() for v in execution.slave_variables(slave)}
for ref, value in start.items():
    assert execution.real_initial_value(slave, int(ref), value), ref
observer, override = CosimObserver.create_last_value(), CosimManipulator.create_override()
execution.add_observer(observer)
execution.add_manipulator(override)
trajectory = []
for u in inputs:
    assert override.slave_real_values(slave, us, u)
    assert execution.step()
    trajectory.append(observer.last_real_values(slave, xs))
print(json.dumps({"names": names, "trajectory": trajectory}))
"""


def _inputs(m: int, size: float) -> list[list[float]]:
    """A changing input of the given size: a 7-tick sawtooth on each input."""
    return [[size / 3 * ((k + j) % 7 - 3) for j in range(m)] for k in range(TICKS)]


def _libcosim(sc: scenario.Scenario, path: str, inputs: list[list[float]]) -> subprocess.CompletedProcess[str]:
    mapping = sc.plant.fmu
    assert mapping is not None
    model = open_model(path)
    binding = bind(model, mapping)
    start = {**binding.start, **{vr: o + v for vr, o, v in zip(binding.x_start, mapping.x_operating, sc.plant.x0)}}
    u_op = mapping.u_operating
    absolute = [[o + v for o, v in zip(u_op, u)] for u in inputs]
    args = [str(model.path), repr(sc.dt), json.dumps(start), json.dumps(list(binding.x)), json.dumps(list(binding.u)),
            json.dumps(absolute)]
    return subprocess.run([sys.executable, "-c", LIBCOSIM, *args], capture_output=True, text=True, timeout=120,
                          check=False)


def _fmpy(sc: scenario.Scenario, inputs: list[list[float]]) -> np.ndarray:
    plant = FmuPlant.from_scenario(sc.plant, sc.dt)
    try:
        plant.reset()
        return np.array([plant.advance(tuple(u), (0.0,) * sc.plant.n) for u in inputs])
    finally:
        plant.close()


@pytest.mark.timeout(300)
@pytest.mark.parametrize(("name", "size"), [("fmu-pendulum.toml", 0.9), ("fmu-maglev.toml", 0.02)])  # N, A
def test_libcosim_steps_each_shipped_fmi2_fmu_to_fmpys_trajectory(name: str, size: float) -> None:
    sc, _ = scenario.load(SCENARIOS / name)
    mapping = sc.plant.fmu
    assert mapping is not None
    inputs = _inputs(sc.plant.m, size)
    done = _libcosim(sc, mapping.path, inputs)
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    # libcosim read the model description on its own: every variable FMPy reads, by reference
    assert {int(ref): n for ref, n in result["names"].items()} == \
        {v.vr: v.name for v in open_model(mapping.path).variables.values()}
    theirs = np.array(result["trajectory"]) - np.array(mapping.x_operating)
    ours = _fmpy(sc, inputs)
    assert np.ptp(ours, axis=0).min() > 0  # every state moved
    # the same binary and fixed-step RK4 on both sides, but libcosim keeps time in whole nanoseconds
    # and hands the FMU its own double of the step: equal to round-off (measured: at most 5.3e-15
    # for the pendulum, 6.7e-16 for maglev, over 200 ticks)
    np.testing.assert_allclose(theirs, ours, rtol=1e-12, atol=1e-15)


REFUSED = """
import sys
from libcosimpy._internal import get_last_error_message
from libcosimpy.CosimSlave import CosimLocalSlave
slave = CosimLocalSlave(fmu_path=sys.argv[1], instance_name="plant")
print("created" if slave.ptr() else get_last_error_message())
"""


@pytest.mark.timeout(120)
def test_libcosim_still_refuses_fmi3_fmus() -> None:
    path = fmu_build.build("pendulum-fmi3").path
    done = subprocess.run([sys.executable, "-c", REFUSED, str(path)], capture_output=True, text=True, timeout=60,
                          check=False)
    assert done.returncode == 0, done.stderr[-500:]
    assert done.stdout.strip().splitlines()[-1] == f"Unsupported feature: Unsupported FMI version for FMU '{path}'"
