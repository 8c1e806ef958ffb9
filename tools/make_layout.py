"""Writes ncs/record/layouts/pendulum.json, the Foxglove layout for a pendulum recording.

    python tools/make_layout.py

Fig. 6 (a)-(c) as Foxglove plots, and the event log: (a) |z| of the unstable mode (mode 1) with
+-J, +-rho0 J and the bound of Lemma 1 (lem:uperboundz); (b) the mode's coordinate s and the
controller's estimate; (c) the four states. tests/test_layout.py checks that the shipped file is
this script's output and that every path it plots exists in a pendulum recording.
"""

from __future__ import annotations

from pathlib import Path

import foxglove.layouts as fl

from ncs.paper import ref
from ncs.record.layout import column, plot

OUT = Path(__file__).resolve().parent.parent / "ncs" / "record" / "layouts" / "pendulum.json"
MODE = "/sensor/error.modes[0]"


def layout() -> fl.Layout:
    error = plot(f"(a) |z| of the unstable mode 1, +-J, rho0 J, {ref('lem:uperboundz')}'s bound", [
        ("/sensor/error.z[0].@abs", "|z|"), ("/sensor/error.z[0]", "z"),
        (f"{MODE}.J", "J"), (f"{MODE}.J.@negative", "-J"), (f"{MODE}.rho0J", "rho0 J"),
        (f"{MODE}.bound", f"{ref('lem:uperboundz')}: bound on |z|"), (f"{MODE}.bound.@negative", "-bound")])
    mode = plot("(b) unstable mode 1: s and its estimate", [(f"{MODE}.s", "s"), (f"{MODE}.s_hat", "s estimate")])
    states = plot("(c) states", [("/plant/state.y", "y [m]"), ("/plant/state.ydot", "y' [m/s]"),
                                 ("/plant/state.phi", "phi [rad]"), ("/plant/state.phidot", "phi' [rad/s]")])
    log = fl.LogPanel(title="events", config=fl.LogConfig(topic_to_render="/events", min_log_level=1))
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=2, content=column([error, mode, states])), fl.SplitItem(proportion=1, content=log)]))


def text() -> str:
    return layout().to_json() + "\n"


if __name__ == "__main__":
    OUT.write_text(text())
