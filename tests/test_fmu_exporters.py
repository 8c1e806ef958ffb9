"""FMUs that ncs does not build: a plant exported with pythonfmu (FMI 2.0 co-simulation, a C++
wrapper around an embedded interpreter) and the same plant exported with pythonfmu3 (FMI 3.0) run
through `ncs sim` and `ncs up` as reliably as the shipped ones, with the same digest run by run
and the same digest as each other; an FMU without disturbance inputs runs with the disturbance
off; and a role that crashes after it reported "done" fails the run, named.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from support import PENDULUM, ROOT, leftovers, new_run_id, started, up_args

pytest.importorskip("pythonfmu")
pytest.importorskip("pythonfmu3")

# the issue this guards against aborted 3 of 12 `ncs up` runs: 6 runs would miss it 18 % of the
# time, 20 runs 0.3 %; CI runs 6 of each (2 x 20 runs took 230 s of a loaded CI), NCS_FULL=1 all 20
RUNS = 20 if os.environ.get("NCS_FULL") == "1" else 6

SLAVE = '''
import math

{imports}


class {name}({base}):
    """dx/dt = 2 x + u{plus_w}: an unstable scalar plant, integrated exactly over each step."""

    author = "ncs tests"
    description = "scalar unstable plant"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.w = 0.0
        self.x = 0.0
        self.x_start = 0.0
        {register_time}
        self.register_variable(Real("u", causality=Causality.input, start=0.0))
        {register_w}
        self.register_variable(Real("x", causality=Causality.output))
        self.register_variable(Real("x_start", causality=Causality.parameter,
                                    variability=Variability.tunable, start=0.0))

    def exit_initialization_mode(self):
        self.x = self.x_start

    def do_step(self, current_time, step_size):
        e = math.exp(2 * step_size)
        self.x = e * self.x + (e - 1) / 2 * (self.u + self.w)
        return True
'''

SCENARIO = '''
name = "{name}"
duration = 2.0
dt = 0.005
seed = 1

[plant]
kind = "fmu"
x0 = [{x0}]  # off the estimate x^(0) = 0, so z moves without a disturbance too
xhat0 = [0.0]
disturbance = {{ kind = "{disturbance}", bound = 0.1 }}

[plant.fmu]
path = "{fmu}"
u = ["u"]
w = {w}
x = ["x"]
x_start = ["x_start"]

[controller]
K = [[4.0]]

[channel]
gamma = 0.05
'''


# one class for both exporters (each finds it by its base class's name): FMI 3.0 names its types
# and enums differently, and asks for the independent variable, time
IMPORTS = {"pythonfmu": "from pythonfmu import Fmi2Causality as Causality, Fmi2Slave, Fmi2Variability as Variability, Real",
           "pythonfmu3": "from pythonfmu3 import Fmi3Causality as Causality, Fmi3Slave, Fmi3Variability as Variability, "
                         "Float64 as Real"}
FMI3_TIME = 'self.time = 0.0; self.register_variable(Real("time", causality=Causality.independent))'


def _export(folder: Path, name: str, with_w: bool, exporter: str = "pythonfmu") -> Path:
    script = folder / f"{name}.py"
    fmi3 = exporter == "pythonfmu3"
    script.write_text(SLAVE.format(
        name=name, plus_w=" + w" if with_w else "", imports=IMPORTS[exporter], base="Fmi3Slave" if fmi3 else "Fmi2Slave",
        register_time=FMI3_TIME if fmi3 else "",
        register_w='self.register_variable(Real("w", causality=Causality.input, start=0.0))' if with_w else ""))
    done = subprocess.run([sys.executable, "-m", exporter, "build", "-f", str(script), "-d", str(folder)],
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    return folder / f"{name}.fmu"


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Scenarios over pythonfmu FMUs: with a disturbance input, and without any; and the first
    exported by pythonfmu3 as FMI 3.0."""
    folder = tmp_path_factory.mktemp("pythonfmu")
    with_w, without_w = _export(folder, "Scalar", True), _export(folder, "ScalarNoW", False)
    fmi3 = _export(folder, "Scalar3", True, exporter="pythonfmu3")
    files = {}
    for key, fmu, w, disturbance in (("with_w", with_w, '["w"]', "uniform"), ("no_w", without_w, "[]", "none"),
                                     ("fmi3", fmi3, '["w"]', "uniform")):
        files[key] = folder / f"{key}.toml"
        files[key].write_text(SCENARIO.format(name=f"pythonfmu-{key}", fmu=fmu, w=w, disturbance=disturbance, x0=0.001))
    return files


def _sim(scenario: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "ncs", "sim", str(scenario), "--json", *extra], capture_output=True,
                          text=True, timeout=120, cwd=ROOT, check=False)


def _up(scenario: Path | str, *extra: str, env: dict[str, str] | None = None) -> tuple[int, str, str]:
    run_id = new_run_id("fmux")
    with started(up_args(run_id, "--json", *extra, scenario=str(scenario)), env=env) as proc:
        out, err = proc.communicate(timeout=180)
    assert leftovers(run_id) == []
    return proc.returncode, out, err


NOT_STARTED = ("never joined", "not ready within")  # the run never began: no role ran a tick


def _up_started(scenario: Path, *extra: str) -> tuple[int, str, str]:
    """`ncs up`, tried again (twice at most) when its roles never all joined. What this test holds
    is what happens once a run starts (no abort at exit, sim's digest); a run that did not start is
    a rare start-up race of its own (seen about once in 40 runs, not yet understood), printed here
    so it stays visible rather than failing this test."""
    for attempt in range(3):
        code, out, err = _up(scenario, *extra)
        if code != 1 or not any(text in err for text in NOT_STARTED) or attempt == 2:
            return code, out, err
        print(f"ncs up {' '.join(extra)} did not start (attempt {attempt + 1}): {err.strip()}")
    raise AssertionError("unreachable")


@pytest.mark.slow
@pytest.mark.timeout(1500)
@pytest.mark.parametrize("key", ["with_w", "fmi3"])
def test_a_pythonfmu_plant_gives_the_same_digest_in_sim_and_up_every_run(exported: dict[str, Path], key: str) -> None:
    for seed in range(1, RUNS + 1):
        sim = _sim(exported[key], "--set", f"seed={seed}")
        assert sim.returncode == 0, f"seed {seed}: ncs sim exited {sim.returncode}\n{sim.stderr}"
        code, out, err = _up_started(exported[key], "--set", f"seed={seed}")
        assert code == 0, f"seed {seed}: ncs up exited {code}\n{err}"
        assert json.loads(out)["digest"] == json.loads(sim.stdout)["digest"], f"seed {seed}"


@pytest.mark.timeout(300)
def test_the_plant_exported_as_fmi3_gives_the_digest_of_its_fmi2_export(exported: dict[str, Path]) -> None:
    check = subprocess.run([sys.executable, "-m", "ncs", "fmu", "check", str(_fmu_of(exported["fmi3"])),
                            str(exported["fmi3"])], capture_output=True, text=True, timeout=120, cwd=ROOT, check=True)
    assert "(model Scalar3, FMI 3.0 co-simulation) fits" in check.stdout
    for seed in (1, 2, 3):
        runs = {key: _sim(exported[key], "--set", f"seed={seed}") for key in ("with_w", "fmi3")}
        assert all(r.returncode == 0 for r in runs.values()), {k: r.stderr for k, r in runs.items()}
        digests = {key: json.loads(r.stdout)["digest"] for key, r in runs.items()}
        assert digests["fmi3"] == digests["with_w"], f"seed {seed}: {digests}"


def _fmu_of(scenario: Path) -> Path:
    return scenario.parent / "Scalar3.fmu"


@pytest.mark.timeout(300)
def test_an_fmu_without_disturbance_inputs_runs_with_the_disturbance_off(exported: dict[str, Path]) -> None:
    sim = _sim(exported["no_w"])
    assert sim.returncode == 0, sim.stderr
    summary = json.loads(sim.stdout)
    assert summary["disturbance"] == "none" and summary["packets"] >= 1
    refused = _sim(exported["no_w"], "--set", "plant.disturbance.kind=uniform")
    assert refused.returncode == 2
    assert "plant.fmu.w = [] names none" in refused.stderr and "Traceback" not in refused.stderr


@pytest.mark.timeout(300)
@pytest.mark.parametrize("key", ["with_w", "fmi3"])
def test_the_launcher_never_loads_the_plants_fmu(exported: dict[str, Path], key: str) -> None:
    # `ncs up` in this child process, then: was an FMU binary (or FMPy at all) loaded in it?
    probe = (
        "import sys\n"
        "from ncs.cli.main import main\n"
        "try:\n"
        f"    main(['up', {str(exported[key])!r}, '--json', '--set', 'duration=0.5'])\n"
        "except SystemExit as exc:\n"
        "    code = exc.code\n"
        "import ncs.plants.fmu as fmu\n"
        "print('RESULT', code, fmu.loaded_in_this_process(), 'fmpy' in sys.modules)\n")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=180, cwd=ROOT,
                          start_new_session=True, check=False)
    result = next(line for line in done.stdout.splitlines() if line.startswith("RESULT"))
    assert result == "RESULT 0 False False", done.stderr


@pytest.mark.timeout(300)
def test_a_role_that_crashes_after_done_fails_the_run_naming_it(tmp_path: Path) -> None:
    # a library that aborts as the plant's process ends, after the run: Python runs this at exit
    (tmp_path / "sitecustomize.py").write_text(
        "import atexit, os, sys\n"
        "if sys.argv[1:3] == ['role', 'plant']:\n"
        "    atexit.register(os.abort)\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    code, _, err = _up(PENDULUM, "--set", "duration=0.5", env=env)
    assert code == 1, err
    assert "role plant reported done but then ended with killed by SIGABRT" in err
