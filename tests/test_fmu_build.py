"""Building the shipped FMUs from source: valid FMUs, cached by source hash, built on first use."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu

from ncs import scenario
from ncs.plants import fmu_build
from ncs.plants.model import design_for

from support import SCENARIOS, ncs


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty FMU cache of the test's own, for this process and the ncs commands it runs."""
    monkeypatch.setenv(fmu_build.CACHE_VARIABLE, str(tmp_path / "cache"))
    return tmp_path / "cache"


@pytest.fixture
def sources(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, cache: Path) -> Path:
    """A private copy of fmus/ (and an empty cache), so a test may edit sources and watch rebuilds."""
    copy = tmp_path / "fmus"
    shutil.copytree(fmu_build.SOURCES, copy)
    monkeypatch.setattr(fmu_build, "SOURCES", copy)
    monkeypatch.setattr(fmu_build, "COMMON", copy / "common")
    return copy


def test_shipped_models() -> None:
    assert fmu_build.models() == ["maglev", "pendulum"]
    assert fmu_build.shipped() == ["maglev", "maglev-fmi3", "pendulum", "pendulum-fmi3"]


@pytest.mark.parametrize("name", ["pendulum", "maglev"])
def test_built_fmu_passes_fmpy_validate(name: str) -> None:
    assert validate_fmu(str(fmu_build.build(name).path)) == []


def test_rebuilt_only_when_sources_change(sources: Path) -> None:
    first = fmu_build.build("pendulum")
    again = fmu_build.build("pendulum")
    assert first.rebuilt and not again.rebuilt and again.path == first.path
    model = sources / "pendulum" / "model.c"
    model.write_text(model.read_text() + "\n/* a change */\n")
    changed = fmu_build.build("pendulum")
    assert changed.rebuilt and changed.path != first.path
    assert first.path.exists(), "another installation of ncs, with the old sources, may still use it"
    common = sources / "common" / "cosim.c"
    common.write_text(common.read_text() + "\n/* shared change */\n")
    assert fmu_build.build("pendulum").rebuilt, "a change to the shared code rebuilds every model"


def test_a_design_builds_its_fmu_on_first_use_and_loading_the_scenario_builds_nothing(sources: Path, cache: Path) -> None:
    assert not cache.exists()
    sc, _ = scenario.load(SCENARIOS / "fmu-pendulum.toml")
    assert sc.plant.n == 4
    assert not list(cache.glob("*.fmu")), "validation touches nothing but the scenario"
    design_for(sc)
    assert len(list(cache.glob("pendulum-*.fmu"))) == 1


def test_compile_error_is_reported_with_gcc_output(sources: Path) -> None:
    (sources / "maglev" / "model.c").write_text("this is not C\n")
    with pytest.raises(fmu_build.BuildError, match=r"(?s)fmus/maglev: gcc failed .*error: unknown type name"):
        fmu_build.build("maglev")


def test_unknown_model_names_the_shipped_ones() -> None:
    with pytest.raises(fmu_build.BuildError, match="shipped models are: maglev, maglev-fmi3, pendulum, pendulum-fmi3"):
        fmu_build.build("motor")


def test_build_command(cache: Path) -> None:
    first = ncs("fmu", "build")
    assert all(f"fmus/{name}: built" in first.stdout for name in ("pendulum", "pendulum-fmi3", "maglev", "maglev-fmi3"))
    assert "fmus/pendulum: up to date" in ncs("fmu", "build", "pendulum").stdout


@pytest.mark.skipif(sys.platform != "linux", reason="XDG_CACHE_HOME is the Linux convention")
def test_builds_go_to_the_users_cache_directory_unless_the_variable_names_another(tmp_path: Path,
                                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(fmu_build.CACHE_VARIABLE, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert fmu_build.cache_dir() == tmp_path / "xdg" / "ncs" / "fmus"
    monkeypatch.setenv(fmu_build.CACHE_VARIABLE, str(tmp_path / "mine"))
    assert fmu_build.cache_dir() == tmp_path / "mine"
