"""`ncs fmu check` and `ncs fmu linearize`: real FMUs, built from source, bent into each bad case."""

from __future__ import annotations

import tomllib
import zipfile
from pathlib import Path

import fmpy
import pytest

from ncs import scenario
from ncs.errors import ScenarioError
from ncs.plants import fmu_build
from ncs.plants.fmu import FmuCallError, instantiate, open_model
from ncs.plants.model import design_for

from support import SCENARIOS, ncs

PENDULUM = str(SCENARIOS / "fmu-pendulum.toml")


@pytest.fixture(scope="module")
def pendulum_fmu() -> Path:
    return fmu_build.build("pendulum").path


def _rewrite(source: Path, target: Path, keep=lambda name: True, edit=lambda name, data: data,
             extra: dict[str, bytes] | None = None) -> Path:
    """A copy of the FMU at `target`, with some members dropped, edited or added."""
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for name in src.namelist():
            if keep(name):
                dst.writestr(name, edit(name, src.read(name)))
        for name, data in (extra or {}).items():
            dst.writestr(name, data)
    return target


def _check_fails(fmu: str, *sets: str) -> str:
    args = ["fmu", "check", fmu, PENDULUM]
    for s in sets:
        args += ["--set", s]
    result = ncs(*args, check=False)
    assert result.returncode == 2, result.stdout
    assert "Traceback" not in result.stderr
    return result.stderr


def test_a_good_fmu_checks_out(pendulum_fmu: Path) -> None:
    result = ncs("fmu", "check", pendulum_fmu, PENDULUM)
    assert result.stdout.startswith(f"ok: {pendulum_fmu} (model pendulum, FMI 2.0 co-simulation)")
    assert "u        F (input)" in result.stdout and "A (linearized)" in result.stdout


def test_not_an_fmu(tmp_path: Path) -> None:
    text = tmp_path / "notes.fmu"
    text.write_text("just text\n")
    assert "plant.fmu.path = " in (err := _check_fails(str(text))) and "not an FMU: not a zip archive" in err
    empty = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as zf:
        zf.writestr("readme.txt", "no model here")
    assert "not an FMU: the archive has no modelDescription.xml" in _check_fails(str(empty))


def test_missing_file_and_unknown_model() -> None:
    assert "plant.fmu.path = nowhere.fmu: no such file" in _check_fails("nowhere.fmu")
    err = _check_fails("fmus/motor")
    assert "not a shipped model (fmus/maglev, fmus/maglev-fmi3, fmus/pendulum, fmus/pendulum-fmi3) and not a .fmu file" in err


def test_model_exchange_only(pendulum_fmu: Path, tmp_path: Path) -> None:
    def to_model_exchange(name: str, data: bytes) -> bytes:
        if name != "modelDescription.xml":
            return data
        return data.replace(b"<CoSimulation", b"<ModelExchange").replace(
            b'canHandleVariableCommunicationStepSize="true"', b"")

    me = _rewrite(pendulum_fmu, tmp_path / "me.fmu", edit=to_model_exchange)
    assert "a model-exchange FMU only; ncs steps a plant by co-simulation" in _check_fails(str(me))


def test_no_binary_for_this_platform(pendulum_fmu: Path, tmp_path: Path) -> None:
    other = "win64" if fmpy.platform != "win64" else "linux64"
    foreign = _rewrite(pendulum_fmu, tmp_path / "foreign.fmu", keep=lambda n: not n.startswith("binaries/"),
                       extra={f"binaries/{other}/pendulum.dll": b"MZ"})
    err = _check_fails(str(foreign))
    assert f"no binary for this platform ({fmpy.platform}" in err and f"it has binaries for {other}" in err
    bare = _rewrite(pendulum_fmu, tmp_path / "bare.fmu", keep=lambda n: not n.startswith("binaries/"))
    assert "it has no binaries at all" in _check_fails(str(bare))


def test_binary_that_does_not_load(pendulum_fmu: Path, tmp_path: Path) -> None:
    binary = f"binaries/{fmpy.platform}/pendulum{fmpy.sharedLibraryExtension}"
    broken = _rewrite(pendulum_fmu, tmp_path / "broken.fmu",
                      edit=lambda name, data: b"not a shared library" if name == binary else data)
    assert "its binary does not load" in _check_fails(str(broken))
    cwd = Path.cwd()
    with pytest.raises(FmuCallError, match="its binary does not load"):
        instantiate(open_model(str(broken)))
    assert Path.cwd() == cwd, "FMPy's change into the binary's folder is undone"


def test_missing_variable(pendulum_fmu: Path) -> None:
    err = _check_fails(str(pendulum_fmu), 'plant.fmu.u=["force"]')
    assert "plant.fmu.u = ['force']: 'force' is not a variable of" in err
    assert "u maps to inputs (causality = input): F, w_y, w_ydot, w_phi, w_phidot" in err
    assert "'mass' is not a variable" in _check_fails(str(pendulum_fmu), "plant.fmu.start={mass = 1.0}")


@pytest.mark.parametrize("key, value, name, causality", [
    ("x", '["y", "ydot", "phi", "F"]', "F", "input"),
    ("u", '["phi"]', "phi", "output"),
    ("w", '["w_y", "w_ydot", "w_phi", "m1"]', "m1", "parameter"),
    ("x_start", '["y", "ydot_start", "phi_start", "phidot_start"]', "y", "output"),
])
def test_wrong_causality(pendulum_fmu: Path, key: str, value: str, name: str, causality: str) -> None:
    err = _check_fails(str(pendulum_fmu), f"plant.fmu.{key}={value}")
    assert f"plant.fmu.{key} = " in err and f"'{name}' has causality {causality}" in err


def test_mapped_twice(pendulum_fmu: Path) -> None:
    err = _check_fails(str(pendulum_fmu), 'plant.fmu.w=["F", "w_ydot", "w_phi", "w_phidot"]')
    assert "'F' is mapped twice (also in fmu.u)" in err


def test_scenario_without_fmu_table() -> None:
    result = ncs("fmu", "check", "fmus/pendulum", SCENARIOS / "pendulum.toml", check=False)
    assert result.returncode == 2 and "plant.fmu: the scenario maps no FMU" in result.stderr


def test_scenario_rules_for_the_fmu_kind() -> None:
    data = tomllib.loads((SCENARIOS / "fmu-pendulum.toml").read_text())
    with pytest.raises(ScenarioError, match=r"plant\.fmu\.w = .*one element per state, n = len\(x\) = 4"):
        scenario.from_dict({**data, "plant": {**data["plant"], "fmu": {**data["plant"]["fmu"], "w": ["w_y"]}}})
    with pytest.raises(ScenarioError, match=r'plant\.fmu = .*kind = "fmu" needs a \[plant\.fmu\] table'):
        scenario.from_dict({**data, "plant": {k: v for k, v in data["plant"].items() if k != "fmu"}})
    with pytest.raises(ScenarioError, match=r"plant\.B = .*give both A and B, or neither"):
        scenario.from_dict({**data, "plant": {**data["plant"], "A": [[0.0] * 4] * 4}})
    with pytest.raises(ScenarioError, match=r"plant\.fmu\.typo: unknown key"):
        scenario.from_dict({**data, "plant": {**data["plant"], "fmu": {**data["plant"]["fmu"], "typo": 1}}})


def test_operating_point_must_be_an_equilibrium() -> None:
    sc, _ = scenario.load(SCENARIOS / "fmu-maglev.toml", ["plant.fmu.u_op=[1.1]"])
    with pytest.raises(ScenarioError, match=r"plant\.fmu\.x_op = .*not at rest at the operating point"):
        design_for(sc)


def test_linearize_prints_and_writes(tmp_path: Path) -> None:
    copy = tmp_path / "maglev.toml"
    copy.write_text((SCENARIOS / "fmu-maglev.toml").read_text())
    result = ncs("fmu", "linearize", "fmus/maglev", copy, "--write")
    assert "A = [[0, 1], [392.4, 0]]" in result.stdout and "B = [[0], [-19.62]]" in result.stdout
    written = copy.read_text()
    assert "# A second FMU plant" in written, "comments are kept"
    plant = tomllib.loads(written)["plant"]
    assert plant["A"] == [[0.0, 1.0], [392.4, 0.0]] and plant["B"] == [[0.0], [-19.62]]
    sc, _ = scenario.load(copy)  # the written model is used as given
    assert sc.plant.A == plant["A"]
