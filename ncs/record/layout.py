"""Foxglove layouts: the plots of a recording as panels Foxglove opens (Layouts: Import from file).

`loop_layout` is the layout of a recording of one loop, for any plant: Fig. 6 (a)-(c) of the
paper for each channel mode and every state, the inputs, and the event log; `ncs layout SCENARIO`
writes it (the pendulum's ships as ncs/record/layouts/pendulum.json). `loops_layout` is the layout
of a recording of many loops, written beside it by `ncs sim --record` (`write_beside`: out.mcap
gets out.layout.json, unless that file exists and --force is not given): |z| of each loop's first
channel mode with its threshold J, each loop's first state, and on a shared network every
packet's delay against its flow's derived bound and its loop's gamma, with the queue and the
utilization.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import foxglove.layouts as fl

from ncs.files import open_regular
from ncs.paper import ref
from ncs.record.mcap import CLOSING_TOPIC, EVENTS, NETWORK_PACKET, NETWORK_QUEUE, fields_for, loop_prefix
from ncs.scheme.design import Design


def plot(title: str, series: list[tuple[str, str]]) -> fl.PlotPanel:
    """A plot of message paths (path, label) against the log time, synced with the others."""
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=path, label=label, enabled=True) for path, label in series],
        show_legend=True, legend_display="floating", is_synced=True, x_axis_val="timestamp"))


def column(panels: Sequence[fl.PlotPanel]) -> fl.SplitContainer:
    return fl.SplitContainer(direction="column", items=[fl.SplitItem(content=p) for p in panels])


def _labelled(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def _events(title: str, topic: str) -> fl.LogPanel:
    return fl.LogPanel(title=title, config=fl.LogConfig(topic_to_render=topic, min_log_level=1))


def _beside_log(panels: Sequence[fl.PlotPanel], log: fl.LogPanel) -> fl.Layout:
    """The plots in a column, two thirds of the width, the event log beside them."""
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=2, content=column(panels)), fl.SplitItem(proportion=1, content=log)]))


def loop_layout(design: Design) -> fl.Layout:
    """The layout of a recording of one loop of `design`, Fig. 6 as Foxglove plots: for each channel
    mode i, (a) |z| with +-J, rho0 J and the bound of Lemma 1 (lem:uperboundz), (b) its coordinate s
    and the controller's estimate; (c) every state and (d) every input, named and with their units
    as the recording's fields (`fields_for`); beside the event log."""
    sc = design.scenario
    fields = fields_for(sc)
    lemma = ref("lem:uperboundz")
    panels = []
    for i, cm in enumerate(design.channel_modes):
        mode, n = f"/sensor/error.modes[{i}]", cm.slot + 1
        panels += [
            plot(f"(a) |z| of channel mode {n}, +-J, rho0 J, {lemma}'s bound", [
                (f"/sensor/error.z[{i}].@abs", "|z|"), (f"/sensor/error.z[{i}]", "z"),
                (f"{mode}.J", "J"), (f"{mode}.J.@negative", "-J"), (f"{mode}.rho0J", "rho0 J"),
                (f"{mode}.bound", f"{lemma}: bound on |z|"), (f"{mode}.bound.@negative", "-bound")]),
            plot(f"(b) channel mode {n}: s and its estimate", [(f"{mode}.s", "s"), (f"{mode}.s_hat", "s estimate")])]
    inputs = sc.plant.input_names or list(fields.inputs)
    panels += [
        plot("(c) states", [(f"/plant/state.{key}", _labelled(name, unit))
                            for key, name, unit in zip(fields.state, sc.plant.names, fields.state_units)]),
        plot("(d) inputs", [(f"{CLOSING_TOPIC}.u.{key}", _labelled(name, unit))
                            for key, name, unit in zip(fields.inputs, inputs, fields.input_units)])]
    return _beside_log(panels, _events("events", EVENTS))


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
    return _beside_log(panels, _events("loop 0 events", f"{prefixes[0]}{EVENTS}"))


def beside(recording: Path) -> Path:
    """Where the layout of `recording` goes: out.mcap's is out.layout.json."""
    return recording.with_name(f"{recording.stem}.layout.json")


def text(layout: fl.Layout) -> str:
    """A layout as the JSON file Foxglove imports."""
    return layout.to_json() + "\n"


def write(target: Path, layout: fl.Layout, overwrite: bool) -> bool:
    """Write `layout` to `target`; False (and the file kept) when one is there and not `overwrite`."""
    try:
        with open_regular(target, write=True, exclusive=not overwrite) as f:
            f.write(text(layout).encode())
    except FileExistsError:
        return False
    return True


def write_beside(recording: Path, designs: Sequence[Design], shared: bool, overwrite: bool) -> Path | None:
    """Write the layout of a recording of many loops beside it (`beside`); returns its path, or None
    when a file is there already and `overwrite` (record.overwrite, --force) is not given: it is kept."""
    target = beside(recording)
    return target if write(target, loops_layout(designs, shared), overwrite) else None
