"""Foxglove layouts: the plots of a recording as panels Foxglove opens (Layouts: Import from file).

`loops_layout` is the layout of a recording of many loops, written beside it by `ncs sim --record`
(`write_beside`: out.mcap gets out.layout.json, unless that file exists and --force is not given):
|z| of each loop's first channel mode with its threshold J, each loop's first state, and on a
shared network every packet's delay against its flow's derived bound and its loop's gamma, with
the queue and the utilization. The pendulum's layout of one loop (ncs/record/layouts/pendulum.json)
is tools/make_layout.py's, from `plot`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import foxglove.layouts as fl

from ncs.files import open_regular
from ncs.record.mcap import NETWORK_PACKET, NETWORK_QUEUE, fields_for, loop_prefix
from ncs.scheme.design import Design


def plot(title: str, series: list[tuple[str, str]]) -> fl.PlotPanel:
    """A plot of message paths (path, label) against the log time, synced with the others."""
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=path, label=label, enabled=True) for path, label in series],
        show_legend=True, legend_display="floating", is_synced=True, x_axis_val="timestamp"))


def column(panels: Sequence[fl.PlotPanel]) -> fl.SplitContainer:
    return fl.SplitContainer(direction="column", items=[fl.SplitItem(content=p) for p in panels])


def loops_layout(designs: Sequence[Design], shared: bool) -> fl.Layout:
    """The layout of a recording of `designs`' loops (loop i's topics under /loop/<i>); `shared`:
    the loops shared a network (its /network topics are plotted)."""
    prefixes = [loop_prefix(i) for i in range(len(designs))]
    error = plot("|z| of each loop's mode 1 and its threshold J",
                 [s for i, p in enumerate(prefixes) for s in ((f"{p}/sensor/error.z[0].@abs", f"loop {i} |z|"),
                                                              (f"{p}/sensor/error.modes[0].J", f"loop {i} J"))])
    states = plot("each loop's first state", [
        (f"{p}/plant/state.{fields_for(d.scenario).state[0]}", f"loop {i} {d.scenario.plant.names[0]}")
        for i, (p, d) in enumerate(zip(prefixes, designs))])
    panels = [error, states]
    if shared:
        panels += [plot("network: each packet's delay against its derived bound and its loop's gamma [s]", [
                        (f"{NETWORK_PACKET}.delay", "delay"), (f"{NETWORK_PACKET}.bound", "derived bound"),
                        (f"{NETWORK_PACKET}.gamma", "gamma")]),
                   plot("network: packets in it, and its utilization so far", [
                        (f"{NETWORK_QUEUE}.queue", "queue [packets]"), (f"{NETWORK_QUEUE}.utilization", "utilization")])]
    log = fl.LogPanel(title="loop 0 events", config=fl.LogConfig(topic_to_render=f"{prefixes[0]}/events",
                                                                 min_log_level=1))
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=2, content=column(panels)), fl.SplitItem(proportion=1, content=log)]))


def beside(recording: Path) -> Path:
    """Where the layout of `recording` goes: out.mcap's is out.layout.json."""
    return recording.with_name(f"{recording.stem}.layout.json")


def write_beside(recording: Path, designs: Sequence[Design], shared: bool, overwrite: bool) -> Path | None:
    """Write the layout of a recording of many loops beside it (`beside`); returns its path, or None
    when a file is there already and `overwrite` (record.overwrite, --force) is not given: it is kept."""
    target = beside(recording)
    try:
        with open_regular(target, write=True, exclusive=not overwrite) as f:
            f.write((loops_layout(designs, shared).to_json() + "\n").encode())
    except FileExistsError:
        return None
    return target
