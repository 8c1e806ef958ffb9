"""The same digest on every machine: design numbers and event-time functions do not depend on the
CPU's BLAS kernel, its thread count or whether libm may use FMA.

Each setting runs in its own process, since OpenBLAS and glibc pick their kernels at start-up.
`GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA` makes glibc's libm take the kernels of a CPU without
FMA, whose sin, cos and exp differ from the FMA ones in their last bits (on other C libraries the
variable is ignored, and the setting is then the same as the default).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from support import PENDULUM, ROOT, SCENARIOS, leftovers, ncs_command, new_run_id, started, up_args, wait_for

SETTINGS = {
    "default": {},
    "haswell": {"OPENBLAS_CORETYPE": "Haswell"},
    "prescott": {"OPENBLAS_CORETYPE": "Prescott"},
    "one thread": {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
    "no FMA": {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA", "OPENBLAS_CORETYPE": "Prescott"},
}
SHIPPED = sorted(p.name for p in SCENARIOS.glob("*.toml"))

# one process per setting simulates every shipped scenario and prints its digests
_DIGESTS = """
import json, sys
from ncs import scenario
from ncs.plants.model import design_for
from ncs.runtime.local import simulate, simulate_network
out = {}
for name in sys.argv[1:]:
    sc, _ = scenario.load(name, ["duration=20"])
    run = simulate_network if sc.network.shared else simulate
    out[name] = run(design_for(sc)).summary.digest
print(json.dumps(out))
"""


def _env(setting: dict[str, str]) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OPENBLAS_", "OMP_", "GLIBC_TUNABLES"))}
    return env | setting


def _digests(setting: dict[str, str]) -> dict[str, str]:
    done = subprocess.run([sys.executable, "-c", _DIGESTS, *(str(SCENARIOS / n) for n in SHIPPED)],
                          capture_output=True, text=True, timeout=240, cwd=ROOT, env=_env(setting), check=False)
    assert done.returncode == 0, done.stderr
    return {os.path.basename(k): v for k, v in json.loads(done.stdout).items()}


@pytest.mark.timeout(600)
def test_every_shipped_scenario_has_one_digest_under_every_blas_and_libm_setting() -> None:
    assert {"pendulum.toml", "fmu-pendulum.toml", "fmu3-pendulum.toml"} <= set(SHIPPED)
    seen = {label: _digests(setting) for label, setting in SETTINGS.items()}
    for name in SHIPPED:
        per_setting = {label: digests[name] for label, digests in seen.items()}
        assert len(set(per_setting.values())) == 1, f"{name}: {per_setting}"
    # the pendulum built as an FMI 3.0 FMU runs the FMI 2.0 one's arithmetic: the same digest
    assert all(digests["fmu3-pendulum.toml"] == digests["fmu-pendulum.toml"] for digests in seen.values())


@pytest.mark.timeout(240)
@pytest.mark.parametrize(("simulated", "distributed"), [
    (PENDULUM, PENDULUM),
    (SCENARIOS / "fmu-pendulum.toml", SCENARIOS / "fmu3-pendulum.toml"),  # FMI 2.0 in sim, FMI 3.0 in up
])
def test_a_distributed_run_under_one_setting_prints_the_digest_sim_printed_under_another(simulated: Path,
                                                                                         distributed: Path) -> None:
    args = ("--json", "--set", "duration=10")
    sim = subprocess.run(ncs_command("sim", simulated, *args), capture_output=True, text=True,
                         timeout=120, cwd=ROOT, env=_env(SETTINGS["haswell"]), check=False)
    assert sim.returncode == 0, sim.stderr
    run_id = new_run_id("no-fma")
    with started(up_args(run_id, *args, scenario=distributed), env=_env(SETTINGS["no FMA"])) as up:
        out, err = up.communicate(timeout=180)
    assert up.returncode == 0, err
    assert wait_for(lambda: not leftovers(run_id), 2.0), leftovers(run_id)
    assert json.loads(out)["digest"] == json.loads(sim.stdout)["digest"]
