"""FMU plants: an FMI 2.0 or FMI 3.0 co-simulation FMU stepped once per tick through FMPy.

A scenario's `[plant.fmu]` table names the FMU and maps its variables onto the model: `u` and `w`
to FMU inputs, `x` to FMU outputs, `x_start` to the parameters that set the initial state. The
scheme works in deviation coordinates around the operating point: x = (FMU outputs) - x_op, and
the FMU's inputs receive u_op + u and w. So x0, xhat0, A and B are all deviations.

Opening an FMU checks, in this order, that the file is an FMU, for FMI 2.0 or 3.0 co-simulation,
with a binary for this platform, and that every mapped variable exists with the causality its role
needs; each failure is an `FmuError` naming the scenario key. Every FMI call then goes through one
chokepoint, `Instance._call`, which turns a bad status into an `FmuCallError` carrying the FMU's
own log messages; the two versions differ only in the calls their `Instance` subclass makes
(fmpy.fmi2, fmpy.fmi3). fmpy is imported inside functions: importing ncs never loads it.

An FMU's binary is foreign code in this process, and some exporters' binaries do not survive the
process's ordinary exit: a pythonfmu FMU (a C++ wrapper around an embedded interpreter) corrupts
the heap during interpreter teardown once Zenoh's runtime threads are in the same process, even
after its instance was freed and its library unloaded; glibc then aborts at the next allocation
(seen in 3 of 12 `ncs up` runs with such an FMU). So ncs loads a plant's FMU only in the processes
that run it or must inspect it (the plant role, `ncs sim`, a short-lived linearization child of
`ncs up`; see ncs.plants.model), and `loaded_in_this_process()` tells the CLI to end such a
process with os._exit once every instance is freed, every session closed and every file flushed.
"""

from __future__ import annotations

import os
import shutil
import zipfile
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from ctypes import byref, c_bool, c_double, c_uint
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from ncs.errors import RunError, ScenarioError

if TYPE_CHECKING:
    from ncs.plants.fmu_linearize import Linearization
    from ncs.scenario import FmuMapping
    from ncs.scenario import Plant as PlantSection

T = TypeVar("T")
Vector = tuple[float, ...]

_loaded = False  # an FMU binary was loaded in this process (it may still be mapped after unloading)


def loaded_in_this_process() -> bool:
    """Whether some FMU's binary has been loaded into this process (see the module docstring)."""
    return _loaded

# Long enough that finite differences sit far above round-off, short enough that the principal
# matrix logarithm recovers A for any |Im lambda| < pi / step (3,000 rad/s) and that fast stable
# modes (e^(lambda step)) stay well away from zero.
LINEARIZE_STEP = 1e-3
# The FMU must be at rest at the operating point: |x'| below this, scaled by max(1, |x_op|).
EQUILIBRIUM_TOLERANCE = 1e-6


class FmuError(ScenarioError):
    """An FMU does not fit the scenario; the message starts with the key it concerns (fmu.path, fmu.u ...)."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}")
        self.key = key
        self.message = message


class FmuCallError(RunError):
    """An FMI call returned an error status; the message names the FMU, the call and the FMU's log."""


# ---- opening: file, model description, mapping ------------------------------------------------


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    type: str
    causality: str
    variability: str
    initial: str | None


@dataclass(frozen=True)
class Model:
    """An FMU file that passed the checks: FMI 2.0 or 3.0, co-simulation, a binary for this platform."""

    path: Path
    label: str  # how messages name it (the scenario's fmu.path)
    version: str  # "2.0" or "3.0"
    name: str
    guid: str
    identifier: str
    variables: dict[str, Variable]

    def names(self, causality: str) -> list[str]:
        return [v.name for v in self.variables.values() if v.causality == causality]


def resolve(path: str) -> Path:
    """fmu.path -> an .fmu file: a shipped model `fmus/<name>` (built when needed) or a file ending in .fmu."""
    from ncs.plants import fmu_build

    if path.endswith(".fmu"):
        file = Path(path).expanduser()
        if not file.is_file():
            raise FmuError("fmu.path", f"no such file (a user FMU is a path to a .fmu file; the shipped "
                                       f"models are {_shipped_names()})")
        return file
    parts = Path(path).parts
    if len(parts) == 2 and parts[0] == "fmus" and parts[1] in fmu_build.shipped():
        return fmu_build.build(parts[1]).path
    raise FmuError("fmu.path", f"not a shipped model ({_shipped_names()}) and not a .fmu file")


def _shipped_names() -> str:
    from ncs.plants import fmu_build

    return ", ".join(f"fmus/{n}" for n in fmu_build.shipped()) or "none"


FMI_VERSIONS = ("2.0", "3.0")
REAL_TYPES = {"2.0": "Real", "3.0": "Float64"}  # what each version calls the one type ncs exchanges


def open_model(path: str) -> Model:
    """Check that fmu.path is an FMI 2.0 or 3.0 co-simulation FMU with a binary for this platform."""
    import fmpy
    from fmpy import read_model_description

    file = resolve(path)
    if not zipfile.is_zipfile(file):
        raise FmuError("fmu.path", "not an FMU: not a zip archive")
    with zipfile.ZipFile(file) as zf:
        names = set(zf.namelist())
    if "modelDescription.xml" not in names:
        raise FmuError("fmu.path", "not an FMU: the archive has no modelDescription.xml")
    try:
        md = read_model_description(str(file), validate=False)
    except Exception as exc:  # noqa: BLE001 - FMPy raises bare Exceptions for unreadable model descriptions
        raise FmuError("fmu.path", f"its modelDescription.xml cannot be read ({exc})") from None
    if md.fmiVersion not in FMI_VERSIONS:
        raise FmuError("fmu.path", f"an FMI {md.fmiVersion} FMU; ncs runs FMI 2.0 and 3.0 co-simulation FMUs")
    if md.coSimulation is None:
        raise FmuError("fmu.path", "a model-exchange FMU only; ncs steps a plant by co-simulation "
                                   "and needs an FMU exported for co-simulation (<CoSimulation>)")
    identifier = md.coSimulation.modelIdentifier
    platform = fmpy.platform_tuple if md.fmiVersion == "3.0" else fmpy.platform  # FMI 3.0 names it x86_64-linux
    binary = f"binaries/{platform}/{identifier}{fmpy.sharedLibraryExtension}"
    if binary not in names:
        present = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})
        has = f"it has binaries for {', '.join(present)}" if present else "it has no binaries at all"
        raise FmuError("fmu.path", f"no binary for this platform ({platform}: {binary} is missing); "
                                   f"{has}. Export it for {platform}, or compile a source FMU with "
                                   "`fmpy compile`")
    real = REAL_TYPES[md.fmiVersion]
    variables = {v.name: Variable(v.name, v.valueReference, "Real" if v.type == real else v.type, v.causality,
                                  v.variability, v.initial)
                 for v in md.modelVariables}
    return Model(file, path, md.fmiVersion, md.modelName, md.guid, identifier, variables)


@dataclass(frozen=True)
class Binding:
    """The mapping resolved to value references, checked against the model."""

    u: tuple[int, ...]
    w: tuple[int, ...]
    x: tuple[int, ...]
    x_start: tuple[int, ...]
    start: dict[int, float]
    w_through_u: bool = False  # fmu.w = "input": w is added to u on the control inputs


_ROLES = {  # key -> (causalities allowed, what the role needs, in words)
    "u": ({"input"}, "inputs (causality = input)"),
    "w": ({"input"}, "inputs (causality = input)"),
    "x": ({"output"}, "outputs (causality = output)"),
    "x_start": ({"parameter"}, "parameters (causality = parameter) that set the initial state"),
    "start": ({"parameter", "input"}, "parameters or inputs"),
}


def bind(model: Model, mapping: FmuMapping) -> Binding:
    """Value references for every mapped name; FmuError for the first name missing or of the wrong kind."""
    refs: dict[str, list[int]] = {}
    seen: dict[str, str] = {}
    for key, names in (("u", mapping.u), ("w", mapping.w_names), ("x", mapping.x), ("x_start", mapping.x_start),
                       ("start", list(mapping.start))):
        allowed, needs = _ROLES[key]
        fitting = [n for n, v in model.variables.items() if v.causality in allowed and v.type == "Real"]
        refs[key] = []
        for name in names:
            var = model.variables.get(name)
            if var is None:
                raise FmuError(f"fmu.{key}", f"{name!r} is not a variable of {model.label} "
                                             f"(model {model.name}); {key} maps to {needs}: {', '.join(fitting)}")
            if var.causality not in allowed:
                raise FmuError(f"fmu.{key}", f"{name!r} has causality {var.causality} in {model.label}; {key} "
                                             f"maps to {needs}: {', '.join(fitting)}")
            if var.type != "Real":
                raise FmuError(f"fmu.{key}", f"{name!r} is a {var.type} variable; ncs exchanges Real values only")
            if key != "start" and name in seen:
                raise FmuError(f"fmu.{key}", f"{name!r} is mapped twice (also in fmu.{seen[name]})")
            seen[name] = key
            refs[key].append(var.vr)
    start = {vr: float(mapping.start[name]) for vr, name in zip(refs["start"], mapping.start)}
    return Binding(tuple(refs["u"]), tuple(refs["w"]), tuple(refs["x"]), tuple(refs["x_start"]), start,
                   mapping.w_through_u)


# ---- the chokepoint ---------------------------------------------------------------------------


class _Port:
    """A fixed list of value references with its C buffer, built once so a tick allocates nothing."""

    def __init__(self, refs: Sequence[int]) -> None:
        self.n = len(refs)
        self.refs = (c_uint * self.n)(*refs)
        self.values = (c_double * self.n)()


class Instance(ABC):
    """One instantiated FMU. Every FMI call goes through `_call`; the calls of one FMI version are
    in its subclass (`instantiate` picks it), the lifecycle around them is here."""

    def __init__(self, model: Model, instance_name: str = "plant") -> None:
        from fmpy import extract
        from fmpy.fmi1 import FMICallException

        self._call_exception = FMICallException  # what FMPy raises for a status above warning
        self._model = model
        self._log: list[str] = []
        self._component: Any = None
        self._initialized = False
        self._dir = Path(extract(str(model.path)))
        cwd = os.getcwd()
        global _loaded
        _loaded = True  # from here on the binary may be in the process, whether it loads or not
        try:
            self._slave: Any = self._slave_class()(guid=model.guid, unzipDirectory=str(self._dir),
                                                   modelIdentifier=model.identifier, instanceName=instance_name)
        except Exception as exc:  # noqa: BLE001 - FMPy raises bare Exceptions when the library does not load
            os.chdir(cwd)  # FMPy loads from inside the library's folder and does not return on failure
            shutil.rmtree(self._dir, ignore_errors=True)
            raise FmuCallError(f"{model.label}: its binary does not load ({exc})") from None
        component = self._instantiate(instance_name)
        if not component:
            self.close()
            raise FmuCallError(f"{model.label}: {self._instantiate_call} returned no instance{self._log_text()}")
        self._component = component
        self._slave.component = component

    # -- the FMI version's calls (each subclass defines them) --
    _instantiate_call = ""

    @staticmethod
    @abstractmethod
    def _slave_class() -> Any:
        """FMPy's class for the version (imported when asked: importing ncs never loads fmpy)."""

    @abstractmethod
    def _instantiate(self, instance_name: str) -> Any:
        ...

    @abstractmethod
    def _reset(self) -> None:
        ...

    @abstractmethod
    def _enter_initialization(self) -> None:
        ...

    @abstractmethod
    def _exit_initialization(self) -> None:
        ...

    @abstractmethod
    def set(self, port: _Port, values: Sequence[float]) -> None:
        ...

    @abstractmethod
    def get(self, port: _Port) -> Vector:
        ...

    @abstractmethod
    def step(self, tick: int, dt: float) -> None:
        """Step from t = tick dt over dt."""

    @abstractmethod
    def _terminate(self) -> None:
        ...

    @abstractmethod
    def _free(self) -> None:
        ...

    # -- shared --
    def _on_message(self, message: bytes) -> None:
        self._log.append(message.decode(errors="replace"))

    def _log_text(self) -> str:
        return "; the FMU logged: " + " | ".join(self._log[-5:]) if self._log else ""

    def _call(self, what: str, function: Callable[..., T], *args: Any) -> T:
        try:
            return function(*args)
        except self._call_exception as exc:
            label = ["ok", "warning", "discard", "error", "fatal", "pending"][exc.status] \
                if 0 <= exc.status <= 5 else "illegal status"
            raise FmuCallError(f"{self._model.label}: {what} returned {label}{self._log_text()}") from None

    def initialize(self, start: _Port, start_values: Sequence[float], inputs: _Port,
                   input_values: Sequence[float]) -> None:
        """Back to t = 0: start values set, initialization run, inputs at their first values."""
        if self._initialized:
            self._reset()
        self._log.clear()
        self.set(start, start_values)
        self._enter_initialization()
        self.set(inputs, input_values)
        self._exit_initialization()
        self._initialized = True

    def close(self) -> None:
        """Terminate and free the instance, unload it, remove its unpacked files; twice is harmless."""
        if self._component is not None:
            if self._initialized:
                try:  # an FMU may flush or release things at terminate; a failure there changes nothing
                    self._terminate()
                except FmuCallError:
                    pass
            self._free()
            self._component = None
        if self._slave is not None:
            self._slave.freeLibrary()
            self._slave = None
        shutil.rmtree(self._dir, ignore_errors=True)


class _Fmi2(Instance):
    """FMI 2.0 co-simulation through fmpy.fmi2."""

    _instantiate_call = "fmi2Instantiate"

    @staticmethod
    def _slave_class() -> Any:
        from fmpy.fmi2 import FMU2Slave

        return FMU2Slave

    def _instantiate(self, instance_name: str) -> Any:
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            fmi2CoSimulation,
            fmi2False,
        )
        from fmpy.logging import addLoggerProxy

        # the callbacks must outlive the instance: keep them on self
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._on_log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self._callbacks))  # formats the FMU's printf-style messages in C
        resources = (self._dir / "resources").as_uri().encode()
        return self._call("fmi2Instantiate", self._slave.fmi2Instantiate, instance_name.encode(),
                          fmi2CoSimulation, self._model.guid.encode(), resources, byref(self._callbacks),
                          fmi2False, fmi2False)

    def _on_log(self, env: object, name: bytes, status: int, category: bytes, message: bytes) -> None:
        self._on_message(message)

    def _reset(self) -> None:
        self._call("fmi2Reset", self._slave.fmi2Reset, self._component)

    def _enter_initialization(self) -> None:
        s, c = self._slave, self._component
        self._call("fmi2SetupExperiment", s.fmi2SetupExperiment, c, 0, 0.0, 0.0, 0, 0.0)
        self._call("fmi2EnterInitializationMode", s.fmi2EnterInitializationMode, c)

    def _exit_initialization(self) -> None:
        self._call("fmi2ExitInitializationMode", self._slave.fmi2ExitInitializationMode, self._component)

    def set(self, port: _Port, values: Sequence[float]) -> None:
        port.values[:] = list(values)
        self._call("fmi2SetReal", self._slave.fmi2SetReal, self._component, port.refs, port.n, port.values)

    def get(self, port: _Port) -> Vector:
        self._call("fmi2GetReal", self._slave.fmi2GetReal, self._component, port.refs, port.n, port.values)
        return tuple(port.values)

    def step(self, tick: int, dt: float) -> None:
        self._call("fmi2DoStep", self._slave.fmi2DoStep, self._component, tick * dt, dt, 1)

    def _terminate(self) -> None:
        self._call("fmi2Terminate", self._slave.fmi2Terminate, self._component)

    def _free(self) -> None:
        self._slave.fmi2FreeInstance(self._component)


class _Fmi3(Instance):
    """FMI 3.0 co-simulation through fmpy.fmi3, without event mode and without early return: the
    FMU steps whole ticks and handles nothing between them, as an FMI 2.0 FMU does."""

    _instantiate_call = "fmi3InstantiateCoSimulation"

    @staticmethod
    def _slave_class() -> Any:
        from fmpy.fmi3 import FMU3Slave

        return FMU3Slave

    def _instantiate(self, instance_name: str) -> Any:
        from fmpy.fmi3 import (
            fmi3False,
            fmi3InstanceEnvironment,
            fmi3IntermediateUpdateCallback,
            fmi3LogMessageCallback,
            fmi3ValueReference,
        )

        self._flags = (c_bool(), c_bool(), c_bool(), c_double())  # doStep's four results, allocated once
        # the callbacks must outlive the instance: keep them on self
        self._logger = fmi3LogMessageCallback(self._on_log)
        self._no_update = fmi3IntermediateUpdateCallback()
        resources = (str(self._dir / "resources") + os.sep).encode()
        return self._call("fmi3InstantiateCoSimulation", self._slave.fmi3InstantiateCoSimulation,
                          instance_name.encode(), self._model.guid.encode(), resources, fmi3False, fmi3False,
                          fmi3False, fmi3False, (fmi3ValueReference * 0)(), 0, fmi3InstanceEnvironment(),
                          self._logger, self._no_update)

    def _on_log(self, env: object, status: int, category: bytes, message: bytes) -> None:
        self._on_message(message)

    def _reset(self) -> None:
        self._call("fmi3Reset", self._slave.fmi3Reset, self._component)

    def _enter_initialization(self) -> None:
        from fmpy.fmi3 import fmi3False

        self._call("fmi3EnterInitializationMode", self._slave.fmi3EnterInitializationMode, self._component,
                   fmi3False, 0.0, 0.0, fmi3False, 0.0)

    def _exit_initialization(self) -> None:
        self._call("fmi3ExitInitializationMode", self._slave.fmi3ExitInitializationMode, self._component)

    def set(self, port: _Port, values: Sequence[float]) -> None:
        port.values[:] = list(values)
        self._call("fmi3SetFloat64", self._slave.fmi3SetFloat64, self._component, port.refs, port.n,
                   port.values, port.n)

    def get(self, port: _Port) -> Vector:
        self._call("fmi3GetFloat64", self._slave.fmi3GetFloat64, self._component, port.refs, port.n,
                   port.values, port.n)
        return tuple(port.values)

    def step(self, tick: int, dt: float) -> None:
        """fmi3DoStep over one tick; an FMU that asks for event handling, to terminate, or that
        returns before the tick's end is an error naming the tick: ncs can do none of those."""
        event, terminate, early, last = self._flags
        for flag in (event, terminate, early):
            flag.value = False  # an FMU may leave a flag it never sets untouched
        t = tick * dt
        self._call("fmi3DoStep", self._slave.fmi3DoStep, self._component, t, dt, True, byref(event),
                   byref(terminate), byref(early), byref(last))
        asked = ("asked to terminate the simulation" if terminate.value else
                 f"returned early, at t = {last.value:.9g} s instead of {t + dt:.9g} s" if early.value else
                 "asked for event handling, and ncs instantiates FMI 3.0 FMUs without event mode"
                 if event.value else "")
        if asked:
            raise FmuCallError(f"{self._model.label}: at tick {tick} (t = {t:.9g} s) fmi3DoStep {asked}"
                               f"{self._log_text()}")

    def _terminate(self) -> None:
        self._call("fmi3Terminate", self._slave.fmi3Terminate, self._component)

    def _free(self) -> None:
        self._slave.fmi3FreeInstance(self._component)


def instantiate(model: Model, instance_name: str = "plant") -> Instance:
    """An instance of the model through the FMI version it was exported for."""
    kind = _Fmi3 if model.version == "3.0" else _Fmi2
    return kind(model, instance_name)


# ---- the plant ----------------------------------------------------------------------------------


class FmuPlant:
    """The Plant protocol over an FMU: u and w held over each tick, t = k dt from the tick count."""

    def __init__(self, model: Model, binding: Binding, x0: Sequence[float], x_op: Sequence[float],
                 u_op: Sequence[float], dt: float) -> None:
        self._instance = instantiate(model)
        self._binding = binding
        self._x_op = tuple(float(v) for v in x_op)
        self._u_op = tuple(float(v) for v in u_op)
        self._x0 = tuple(float(v) for v in x0)
        self._dt = dt
        self._tick = 0
        self._start = _Port([*binding.start, *binding.x_start])
        self._inputs = _Port([*binding.u, *binding.w])
        self._outputs = _Port(binding.x)

    @classmethod
    def from_scenario(cls, plant: PlantSection, dt: float) -> FmuPlant:
        mapping = _mapping(plant)
        model = open_model(mapping.path)
        return cls(model, bind(model, mapping), plant.x0, mapping.x_operating, mapping.u_operating, dt)

    def start_state(self, x: Sequence[float], u: Sequence[float]) -> Vector:
        """Re-initialize at deviation state x with input deviation u held; returns x read back."""
        b = self._binding
        start = [*b.start.values(), *(o + v for o, v in zip(self._x_op, x))]
        inputs = [*(o + v for o, v in zip(self._u_op, u)), *(0.0,) * len(b.w)]
        self._instance.initialize(self._start, start, self._inputs, inputs)
        self._tick = 0
        return self._read()

    def reset(self) -> Vector:
        return self.start_state(self._x0, (0.0,) * len(self._u_op))

    def advance(self, u: Vector, w: Vector) -> Vector:
        if self._binding.w_through_u:  # fmu.w = "input": the control inputs receive u_op + u + w
            self._instance.set(self._inputs, [o + v + d for o, v, d in zip(self._u_op, u, w)])
        else:  # an FMU without disturbance inputs (fmu.w = []) is only run with the disturbance off: w = 0
            self._instance.set(self._inputs, [*(o + v for o, v in zip(self._u_op, u)), *w[:len(self._binding.w)]])
        self._instance.step(self._tick, self._dt)
        self._tick += 1
        return self._read()

    def _read(self) -> Vector:
        return tuple(v - o for v, o in zip(self._instance.get(self._outputs), self._x_op))

    def close(self) -> None:
        self._instance.close()


def _mapping(plant: PlantSection) -> FmuMapping:
    if plant.fmu is None:
        raise FmuError("kind", f'the plant is of kind "{plant.kind}", not "fmu": it has no [plant.fmu] table')
    return plant.fmu


# ---- the scenario's model (A, B) --------------------------------------------------------------


def linearize(plant: PlantSection, step: float = LINEARIZE_STEP) -> Linearization:
    """A and B of the FMU at the operating point, from its one-step map (see ncs.plants.fmu_linearize)."""
    from ncs.plants.fmu_linearize import linearize_flow

    mapping = _mapping(plant)
    model = open_model(mapping.path)
    n, m = len(mapping.x), len(mapping.u)
    fmu = FmuPlant(model, bind(model, mapping), (0.0,) * n, mapping.x_operating, mapping.u_operating, step)
    try:
        def flow(x: Sequence[float], u: Sequence[float]) -> Vector:
            fmu.start_state(x, u)
            return fmu.advance(tuple(u), (0.0,) * n)

        return linearize_flow(flow, n, m, step, scale=[max(1.0, abs(v)) for v in mapping.x_operating])
    except ArithmeticError as exc:
        raise FmuError("fmu", f"{mapping.path} cannot be linearized at the operating point ({exc}); "
                              "give plant.A and plant.B") from None
    finally:
        fmu.close()


def model_of(plant: PlantSection) -> tuple[list[list[float]], list[list[float]]]:
    """(A, B) for a scenario's FMU plant: as given, else linearized; the FMU is checked either way."""
    mapping = _mapping(plant)
    if plant.A is not None and plant.B is not None:
        model = open_model(mapping.path)
        bind(model, mapping)
        return plant.A, plant.B
    lin = linearize(plant)  # opens and checks the FMU too
    scale = max([1.0, *(abs(v) for v in mapping.x_operating)])
    if lin.rest_rate > EQUILIBRIUM_TOLERANCE * scale:
        raise FmuError("fmu.x_op", f"the FMU is not at rest at the operating point x_op = {list(mapping.x_operating)}, "
                                   f"u_op = {list(mapping.u_operating)} (|x'| = {lin.rest_rate:.3g}); linearize at an "
                                   "equilibrium, or give plant.A and plant.B")
    return lin.A, lin.B
