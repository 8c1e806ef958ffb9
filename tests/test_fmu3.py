"""FMI 3.0 plants: the shipped models built as FMI 3.0 FMUs from the same model.c run through FMPy's
fmi3 module to the same bits as their FMI 2.0 builds; `ncs fmu check` and `ncs fmu linearize` say
which version they read; an FMU that asks to terminate, returns early or asks for event handling
is an error naming the tick. (That fmu3-pendulum prints fmu-pendulum's digest in `ncs sim` and
`ncs up` under every BLAS and libm setting is held in test_machine_independence.py.)"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from ncs import scenario
from ncs.plants import fmu_build
from ncs.plants.fmu import FmuCallError, FmuPlant, open_model

from support import SCENARIOS, ncs


@pytest.mark.parametrize("name", ["pendulum", "maglev"])
def test_each_model_builds_as_a_valid_fmi3_fmu_with_the_same_variables(name: str) -> None:
    built = fmu_build.build(name + fmu_build.FMI3_SUFFIX).path
    assert validate_fmu(str(built)) == []
    three, two = read_model_description(str(built)), read_model_description(str(fmu_build.build(name).path))
    assert (three.fmiVersion, two.fmiVersion) == ("3.0", "2.0")
    assert three.guid == two.guid  # the instantiation token is the 2.0 GUID
    same = [(v.name, v.valueReference, v.causality, v.start) for v in two.modelVariables]
    assert [(v.name, v.valueReference, v.causality, v.start) for v in three.modelVariables
            if v.causality != "independent"] == same
    assert all(v.type == "Float64" for v in three.modelVariables)


def _trajectory(path: str, ticks: int = 200) -> list[tuple[float, ...]]:
    """States from fmu-pendulum's x0 under a changing input and disturbance, through the FMU at path."""
    sc, _ = scenario.load(SCENARIOS / "fmu-pendulum.toml", [f'plant.fmu.path="{path}"'])
    plant = FmuPlant.from_scenario(sc.plant, sc.dt)
    try:
        xs = [plant.reset()]
        for k in range(ticks):
            xs.append(plant.advance((0.3 * (k % 7 - 3),), (0.01, -0.02 * (k % 3), 0.0, 0.05)))
        xs.append(plant.reset())  # and back to t = 0 through fmi3Reset
        return xs
    finally:
        plant.close()


def test_the_fmi3_pendulum_integrates_to_the_bits_of_the_fmi2_one() -> None:
    assert open_model("fmus/pendulum-fmi3").version == "3.0" and open_model("fmus/pendulum").version == "2.0"
    three, two = _trajectory("fmus/pendulum-fmi3"), _trajectory("fmus/pendulum")
    assert three == two
    assert three[-1] == three[0] and max(abs(x[2]) for x in three) > 0.05  # it moved, and reset brought it back


@pytest.mark.parametrize(("fmu", "version"), [("fmus/pendulum", "2.0"), ("fmus/pendulum-fmi3", "3.0")])
def test_check_and_linearize_say_which_version_they_read(fmu: str, version: str) -> None:
    scenario_file = str(SCENARIOS / "fmu-pendulum.toml")
    assert f"(model pendulum, FMI {version} co-simulation) fits" in ncs("fmu", "check", fmu, scenario_file).stdout
    linearized = ncs("fmu", "linearize", fmu, scenario_file).stdout
    assert linearized.startswith(f"{fmu} (FMI {version} co-simulation) at x_op")
    as_json = json.loads(ncs("fmu", "linearize", fmu, scenario_file, "--json").stdout)
    assert as_json["fmi_version"] == version
    assert json.loads(ncs("fmu", "check", fmu, scenario_file, "--json").stdout)["fmi_version"] == version


@pytest.fixture
def patched(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A private copy of fmus/ and an empty FMU cache, so a test may build an altered FMI 3.0 wrapper."""
    monkeypatch.setenv(fmu_build.CACHE_VARIABLE, str(tmp_path / "cache"))
    copy = tmp_path / "fmus"
    shutil.copytree(fmu_build.SOURCES, copy)
    monkeypatch.setattr(fmu_build, "SOURCES", copy)
    monkeypatch.setattr(fmu_build, "COMMON", copy / "common")
    return copy


@pytest.mark.parametrize(("flag", "says"), [
    ("terminateSimulation", r"fmi3DoStep asked to terminate the simulation"),
    ("earlyReturn", r"fmi3DoStep returned early, at t = 0\.05 s instead of 0\.055 s"),
    ("eventHandlingNeeded", r"fmi3DoStep asked for event handling, and ncs instantiates FMI 3\.0 FMUs without"),
])
def test_an_fmi3_step_that_ends_the_run_or_the_step_early_names_the_tick(patched: Path, flag: str, says: str) -> None:
    # the shipped wrapper, changed to raise the flag from t = 0.05 s on: tick 10 of 5 ms
    wrapper = patched / "common" / "fmi3.c"
    text = wrapper.read_text()
    assert f"*{flag} = fmi3False;" in text
    wrapper.write_text(text.replace(f"*{flag} = fmi3False;", f"*{flag} = c->time > 0.0525;"))
    if flag == "earlyReturn":  # an early return ends the step before its end
        wrapper.write_text(wrapper.read_text().replace("*lastSuccessfulTime = c->time;",
                                                       "*lastSuccessfulTime = *earlyReturn ? t : c->time;"))
    sc, _ = scenario.load(SCENARIOS / "fmu3-pendulum.toml")
    plant = FmuPlant.from_scenario(sc.plant, sc.dt)
    try:
        plant.reset()
        for _ in range(10):
            plant.advance((0.0,), (0.0,) * 4)
        with pytest.raises(FmuCallError, match=rf"^fmus/pendulum-fmi3: at tick 10 \(t = 0\.05 s\) {says}"):
            plant.advance((0.0,), (0.0,) * 4)
    finally:
        plant.close()
