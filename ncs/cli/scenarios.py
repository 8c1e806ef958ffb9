"""`ncs list` and `ncs show`: the scenarios ncs ships, and any scenario as the TOML it resolves to."""

from __future__ import annotations

import json

import click

from ncs.cli import options
from ncs.cli.errors import fail, located
from ncs.errors import ScenarioError


@click.command(name="list")
@options.as_json
def list_scenarios(as_json: bool) -> None:
    """The scenarios ncs ships, each with what it is in one line; run one by name (`ncs sim pendulum`)."""
    from ncs import shipped

    found = [(name, shipped.description(name)) for name in shipped.scenario_names()]
    if as_json:
        click.echo(json.dumps([{"name": n, "description": d} for n, d in found], indent=2))
        return
    width = max(len(n) for n, _ in found)
    for name, text in found:
        click.echo(f"{name:<{width}}  {text}")


@click.command()
@options.scenario_file
@options.overrides
def show(scenario_file: str, overrides: tuple[str, ...]) -> None:
    """A scenario (a file, or the name of one ncs ships) as TOML with every key resolved: the
    defaults filled in and the --set overrides applied; `ncs.load` reads it back to the same scenario."""
    from ncs import api

    try:
        click.echo(api.load(scenario_file, list(overrides)).to_toml(), nl=False)
    except ScenarioError as exc:
        fail(located(scenario_file, exc))
