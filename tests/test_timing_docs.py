"""The table of docs/distributed.md that says how long a run waits for what gives the code's values."""

from __future__ import annotations

import math

from ncs.runtime import timing
from ncs.transport import zenoh

from support import ROOT


def test_the_docs_give_every_timing_constant_its_value() -> None:
    lines = (ROOT / "docs" / "distributed.md").read_text().splitlines()
    start = lines.index("| constant | s | what it bounds |") + 2  # past the header and its rule
    rows = {}
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        name, seconds, _ = (c.strip() for c in line.strip("|").split("|"))
        rows[name.strip("`")] = float(seconds)
    constants = {name: getattr(timing, name) for name in dir(timing) if name.isupper()}
    constants["CONNECT_TIMEOUT"] = zenoh.CONNECT_TIMEOUT
    constants["ACCEPT_TIMEOUT"] = zenoh.ACCEPT_TIMEOUT
    assert set(rows) == set(constants), "the table and ncs/runtime/timing.py name different constants"
    for name, value in constants.items():
        assert math.isclose(rows[name], value), f"{name}: the docs say {rows[name]:g} s, the code {value:g} s"
