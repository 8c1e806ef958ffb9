"""`ncs layout`: the Foxglove layout of a scenario's recording, for any plant."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

from ncs.cli import options
from ncs.cli.errors import fail, reported

if TYPE_CHECKING:
    import foxglove.layouts

    from ncs.scheme.design import Design


def scenario_layout(design: Design) -> foxglove.layouts.Layout:
    """The layout of a recording of `design`'s run: `loop_layout` of its loop, or on a shared
    network the `loops_layout` that `ncs sim --record` writes beside the recording of its loops."""
    from ncs.record import layout as fl

    if not design.scenario.network.shared:
        return fl.loop_layout(design)
    from ncs.runtime.local import loops_of

    loops = loops_of(design)
    return fl.loops_layout(loops.designs, bool(loops.bounds))


@click.command()
@options.scenario_file
@options.overrides
@click.option("-o", "--out", metavar="FILE", default=None,
              help="Write the layout to FILE (Foxglove: Layouts, Import from file); without it, print it.")
@click.option("--force", is_flag=True, help="Replace a file already at FILE; without it one there is kept.")
def layout(scenario_file: str, overrides: tuple[str, ...], out: str | None, force: bool) -> None:
    """The Foxglove layout of a recording of SCENARIO_FILE, for any plant.

    For one loop: |z| of each channel mode with its bounds, its s and estimate, every state and
    input (named, with units), the event log; for loops on a shared network, the layout `ncs sim
    --record` writes beside their recording (docs/foxglove.md)."""
    from ncs import api
    from ncs.record import layout as fl

    with reported(scenario_file):
        found = scenario_layout(api.design(api.load(scenario_file, list(overrides))))
    if out is None:
        click.echo(fl.text(found), nl=False)
        return
    try:
        written = fl.write(Path(out), found, force)
    except OSError as exc:  # a folder there, a missing folder, no permission: the file is not written
        fail(f"{out}: cannot write the layout there ({exc.strerror or exc}); give another FILE")
    if not written:
        fail(f"{out}: a file is there already, kept; --force replaces it")
