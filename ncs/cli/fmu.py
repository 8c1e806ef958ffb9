"""`ncs fmu ...`: build the shipped FMUs, check a user's FMU against a scenario, linearize one."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from ncs.cli import options
from ncs.cli.errors import fail
from ncs.errors import RunError, ScenarioError


def _scenario_with_fmu(scenario_file: str, fmu_path: str, overrides: tuple[str, ...],
                       drop_model: bool = False) -> tuple[Any, bool]:
    """The scenario validated with plant.fmu.path = fmu_path (and without A, B when drop_model),
    and whether A and B were given rather than linearized."""
    from ncs import scenario

    path = Path(scenario_file)
    data, _ = scenario.read_file(path)
    data = scenario.apply_overrides(data, list(overrides))
    plant = data.get("plant")
    if not isinstance(plant, dict) or not isinstance(plant.get("fmu"), dict):
        raise ScenarioError(f"{path}: plant.fmu: the scenario maps no FMU (its plant is of kind "
                            f"\"{(plant or {}).get('kind', 'linear')}\"); add a [plant.fmu] table with "
                            "path, u, w, x and x_start")
    plant["fmu"]["path"] = fmu_path
    if drop_model:
        plant.pop("A", None)
        plant.pop("B", None)
    return scenario.from_dict(data, str(path)), "A" in plant


def _matrix(M: list[list[float]]) -> str:
    return "[" + ", ".join("[" + ", ".join(f"{v:.6g}" for v in row) + "]" for row in M) + "]"


def _significant(M: list[list[float]], digits: int = 7) -> list[list[float]]:
    """Written values: finite-difference noise past `digits` significant digits dropped."""
    return [[float(f"{v:.{digits}g}") for v in row] for row in M]


@click.group()
def fmu() -> None:
    """FMU plants: build the shipped ones, check and linearize any."""


@fmu.command()
@click.argument("names", nargs=-1)
@options.as_json
def build(names: tuple[str, ...], as_json: bool) -> None:
    """Build the FMUs in fmus/ (all, or NAMES) into the cache; unchanged sources are not rebuilt."""
    from ncs.plants import fmu_build

    results = []
    try:
        for name in names or tuple(fmu_build.shipped()):
            built = fmu_build.build(name)
            results.append({"name": f"fmus/{name}", "rebuilt": built.rebuilt, "path": str(built.path)})
            if not as_json:
                click.echo(f"fmus/{name}: {'built' if built.rebuilt else 'up to date'} {built.path}")
    except RunError as exc:
        fail(str(exc))
    if as_json:
        click.echo(json.dumps({"fmus": results}, indent=2))


@fmu.command()
@click.argument("fmu_file")
@options.scenario
def check(fmu_file: str, scenario_file: str, overrides: tuple[str, ...], as_json: bool) -> None:
    """Check that FMU_FILE fits SCENARIO_FILE's [plant.fmu] mapping, and take one step with it.

    FMU_FILE is a .fmu file or a shipped model (fmus/NAME)."""
    from ncs.plants.fmu import FmuPlant, open_model
    from ncs.plants.model import linear_model

    try:
        sc, given = _scenario_with_fmu(scenario_file, fmu_file, overrides)
        A, B = linear_model(sc)  # the mapping checked, and A, B linearized unless given
        model = open_model(fmu_file)
        plant = FmuPlant.from_scenario(sc.plant, sc.dt)
        try:
            plant.reset()
            plant.advance((0.0,) * sc.plant.m, (0.0,) * sc.plant.n)
        finally:
            plant.close()
    except (ScenarioError, RunError) as exc:
        fail(str(exc))
    mapping = sc.plant.fmu
    v = model.variables
    source = "given" if given else "linearized"
    if as_json:
        click.echo(json.dumps({
            "ok": True, "fmu": fmu_file, "model": model.name, "fmi_version": model.version, "scenario": scenario_file,
            "mapping": {**{key: [{"name": n, "causality": v[n].causality} for n in getattr(mapping, key)]
                           for key in ("u", "x", "x_start")},
                        "w": "input" if mapping.w_through_u else
                        [{"name": n, "causality": v[n].causality} for n in mapping.w_names]},
            "model_source": source, "A": A, "B": B, "dt": sc.dt}, indent=2))
        return
    click.echo(f"ok: {fmu_file} (model {model.name}, FMI {model.version} co-simulation) fits {scenario_file}")
    for key in ("u", "w", "x", "x_start"):
        names = mapping.w_names if key == "w" else getattr(mapping, key)
        listed = ", ".join(f"{n} ({v[n].causality})" for n in names)
        click.echo(f"  {key:<8} " + ("input (w is added to u on the inputs above)" if key == "w" and mapping.w_through_u
                                     else listed))
    click.echo(f"  A ({source}) = {_matrix(A)}")
    click.echo(f"  B ({source}) = {_matrix(B)}")
    click.echo(f"  one tick of {sc.dt:g} s stepped")


@fmu.command()
@click.argument("fmu_file")
@click.option("--write", is_flag=True, help="Store A and B in SCENARIO_FILE's [plant] table (comments kept).")
@options.scenario
def linearize(fmu_file: str, scenario_file: str, write: bool, overrides: tuple[str, ...], as_json: bool) -> None:
    """A and B of FMU_FILE at SCENARIO_FILE's operating point (plant.fmu.x_op, u_op), numerically."""
    from ncs import scenario
    from ncs.numeric import exact
    from ncs.plants import fmu as fmu_plant

    try:
        sc, _ = _scenario_with_fmu(scenario_file, fmu_file, overrides, drop_model=True)
        if write and not Path(scenario_file).is_file():  # never edit the installed package
            raise ScenarioError(f"{scenario_file}: --write edits a scenario file, and this names a shipped scenario; "
                                f"copy {scenario.locate(scenario_file)} and give the copy's path")
        lin = fmu_plant.linearize(sc.plant)
        version = fmu_plant.open_model(fmu_file).version
    except (ScenarioError, RunError) as exc:
        fail(str(exc))
    A, B = _significant(lin.A), _significant(lin.B)
    eigenvalues = exact.eigenvalues(A)
    result = {"fmu": fmu_file, "fmi_version": version, "x_op": sc.plant.fmu.x_operating, "u_op": sc.plant.fmu.u_operating,
              "A": A, "B": B, "eigenvalues": [[e.real, e.imag] for e in eigenvalues],
              "rest_rate": lin.rest_rate, "step": fmu_plant.LINEARIZE_STEP}
    if write:
        _write_model(Path(scenario_file), A, B)
    if as_json:
        click.echo(json.dumps(result, indent=2))
        return
    click.echo(f"{fmu_file} (FMI {version} co-simulation) at x_op = {result['x_op']}, u_op = {result['u_op']} "
               f"(|x'| there {lin.rest_rate:.3g}; central differences over one {fmu_plant.LINEARIZE_STEP:g} s step):")
    click.echo(f"A = {_matrix(A)}")
    click.echo(f"B = {_matrix(B)}")
    click.echo("eigenvalues " + ", ".join(f"{e.real:.6g}" if e.imag == 0 else f"{e:.6g}" for e in eigenvalues))
    if write:
        click.echo(f"wrote plant.A and plant.B to {scenario_file}")


def _write_model(path: Path, A: list[list[float]], B: list[list[float]]) -> None:
    import tomlkit

    doc = tomlkit.parse(path.read_text())
    plant = doc["plant"]
    plant["A"] = A
    plant["B"] = B
    path.write_text(tomlkit.dumps(doc))
