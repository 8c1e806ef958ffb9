"""A wheel is all a user needs: built from the checkout, installed into a fresh venv outside it,
it runs the shipped scenarios by name from any folder and builds the shipped FMUs from the
sources it carries, with the checkout's digests.

The venv gets its dependencies from the registry, pinned by constraints.txt; nothing of the
checkout is on its path. With pip's cache warm the module takes 80 to 100 s on 2 cores (the wheel
8 s, the venv 6 s, installing it with its dependencies 60 s; 418 MB, removed afterwards), so it
is marked slow: CI runs it, `pytest -m "not slow"` leaves it out.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from ncs.plants import fmu_build

from support import ROOT, SCENARIOS

pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]

# what a copy of the checkout leaves out: the build needs none of it, and a venv is large
NOT_SOURCES = shutil.ignore_patterns(".git", ".venv", "build", "dist", "runs", "*.egg-info", "__pycache__",
                                     ".pytest_cache", ".hypothesis", ".mypy_cache", ".ruff_cache")


@dataclass(frozen=True)
class Installed:
    wheel: Path
    venv: Path
    work: Path  # an empty working folder, outside the checkout
    env: dict[str, str]

    def run(self, *args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
        return _run([str(self.venv / "bin" / args[0]), *args[1:]], self.work, self.env, timeout)

    def ncs_json(self, *args: str) -> dict[str, Any]:
        done = self.run("ncs", *args, "--json", timeout=180)
        assert done.returncode == 0, f"ncs {' '.join(args)} exited {done.returncode}:\n{done.stderr}"
        return json.loads(done.stdout)


def _run(args: list[str], cwd: Path, env: dict[str, str], timeout: float) -> subprocess.CompletedProcess[str]:
    return subprocess.run(check=False, args=args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def _checked(done: subprocess.CompletedProcess[str]) -> subprocess.CompletedProcess[str]:
    assert done.returncode == 0, f"{' '.join(done.args)} exited {done.returncode}:\n{done.stdout}\n{done.stderr}"
    return done


def _clean_env(**extra: str) -> dict[str, str]:
    """The environment less anything that would put the checkout or another venv on the path."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    return {**env, **extra}


@pytest.fixture(scope="module")
def installed() -> Iterator[Installed]:
    with tempfile.TemporaryDirectory(prefix="ncs-wheel-", ignore_cleanup_errors=True) as tmp:
        top = Path(tmp)
        source, dist, venv, work = top / "source", top / "dist", top / "venv", top / "work"
        # built from a copy, so the build leaves nothing in the checkout; symlinks kept as
        # symlinks, as a clone has them
        shutil.copytree(ROOT, source, symlinks=True, ignore=NOT_SOURCES)
        env = _clean_env(NCS_FMU_CACHE=str(top / "fmu-cache"))
        _checked(_run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(source)],
                      top, env, 600))
        (wheel,) = dist.glob("ncs-*.whl")
        _checked(_run([sys.executable, "-m", "venv", str(venv)], top, env, 120))
        # --no-compile: the bytecode of every dependency (418 MB of packages) is not what this
        # module tests; Python compiles what a command imports as it runs
        _checked(_run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--no-compile", "-c",
                       str(ROOT / "constraints.txt"), str(wheel)], top, env, 600))
        work.mkdir()
        yield Installed(wheel, venv, work, env)


def test_the_wheel_holds_every_fmu_source_and_scenario(installed: Installed) -> None:
    expected = {f"ncs/shipped/{p.relative_to(ROOT)}" for p in (ROOT / "fmus").rglob("*") if p.is_file()}
    expected |= {f"ncs/shipped/scenarios/{p.name}" for p in SCENARIOS.glob("*.toml")}
    with zipfile.ZipFile(installed.wheel) as zf:
        assert expected - set(zf.namelist()) == set()


def test_the_installed_package_reads_its_own_files_not_the_checkout(installed: Installed) -> None:
    done = _checked(installed.run("python", "-c", "from ncs import shipped; print(shipped.folder('fmus'))"))
    fmus = Path(done.stdout.strip())
    assert fmus.is_relative_to(installed.venv), fmus
    assert (fmus / "pendulum" / "model.c").is_file() and not fmus.is_symlink(), "real files in site-packages"


def test_shipped_scenarios_run_by_name_from_any_folder(installed: Installed) -> None:
    assert installed.ncs_json("sim", "pendulum", "--set", "duration=2")["digest"]
    assert installed.ncs_json("theory", "scalar")


def test_a_shipped_scenario_by_name_has_the_checkouts_digest(installed: Installed) -> None:
    checkout = _checked(_run([sys.executable, "-m", "ncs", "sim", "scenarios/pendulum.toml", "--json"],
                             ROOT, _clean_env(), 180))
    assert installed.ncs_json("sim", "pendulum")["digest"] == json.loads(checkout.stdout)["digest"]


def test_a_shipped_trace_is_in_the_wheel_and_replays_as_in_the_checkout(installed: Installed) -> None:
    args = ["sim", "scalar-trace", "--set", "duration=5", "--allow-violations"]
    checkout = _checked(_run([sys.executable, "-m", "ncs", *args, "--json"], ROOT, _clean_env(), 180))
    assert installed.ncs_json(*args)["digest"] == json.loads(checkout.stdout)["digest"]


def test_an_unknown_name_lists_the_shipped_ones(installed: Installed) -> None:
    done = installed.run("ncs", "sim", "pendulm", timeout=60)
    assert done.returncode == 2
    assert "pendulm: cannot read the scenario" in done.stderr
    assert all(name in done.stderr for name in ("pendulum", "scalar", "fmu-pendulum"))


def test_the_fmu_pendulum_builds_from_the_shipped_sources_and_runs_by_name(installed: Installed) -> None:
    installed_run = installed.ncs_json("sim", "fmu-pendulum", "--set", "duration=2")
    built = sorted(p.name for p in Path(installed.env["NCS_FMU_CACHE"]).glob("*.fmu"))
    # the same sources, byte for byte, under the same names: the checkout's hash
    assert built == [f"pendulum-{fmu_build.source_hash('pendulum')[:16]}.fmu"]
    checkout = _checked(_run([sys.executable, "-m", "ncs", "sim", "scenarios/fmu-pendulum.toml", "--set", "duration=2",
                              "--json"], ROOT, _clean_env(), 180))
    assert installed_run["digest"] == json.loads(checkout.stdout)["digest"]
