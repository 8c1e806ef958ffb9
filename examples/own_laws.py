# %% [markdown]
# # Bring your own channel laws and disturbance
#
# A delay law, a loss law and a disturbance of one's own, each a class with its own parameters,
# named in a scenario as "module:Class" (docs/plugins.md) and run like the built-in ones. A notebook
# in Jupytext's percent format: open it as a notebook or run it as a script.
#
#     python examples/own_laws.py             # a 5 s run
#     NCS_FULL=1 python examples/own_laws.py  # a 50 s run
#
# From the command line, examples/own_laws.toml names the same classes as `own_laws:...`; its
# module is imported only when allowed, and the roles of `ncs up` import it too:
#
#     PYTHONPATH=examples ncs sim examples/own_laws.toml --allow-plugin own_laws
#     PYTHONPATH=examples ncs up examples/own_laws.toml --allow-plugin own_laws   # the same digest
#
# - `TwoLevel` (a delay law): a link that is usually fast and now and then slow, each packet
#   `short` seconds late, or with probability `p_slow` the longest delay gamma allows;
# - `Deadline` (a loss law): a receiver that drops what comes later than `deadline` seconds, and
#   loses each packet with probability `p` besides; it comes after the delay law in
#   `channel.order`, so it sees each packet's delay;
# - `Gust` (a disturbance): w = M on every element for `length` s of every `period` s, else 0.
#
# Writes own_laws.mcap into the working folder.

# %% The laws: each subclasses ncs's base of its kind, with a Params model of its own parameters
from __future__ import annotations

import math
import os
from collections.abc import Mapping

from pydantic import Field, model_validator

import ncs


class TwoLevel(ncs.DelayLaw):
    """Each packet `short` s late, or, with probability `p_slow`, the longest delay gamma allows."""

    class Params(ncs.Params):
        short: float = Field(gt=0, description="s, the fast link's delay (whole ticks, at least one)")
        p_slow: float = Field(0.2, ge=0, le=1, description="probability a packet takes the slow path")

    def delay(self, tick: int, packet: ncs.Sent) -> int:
        sc = self.design.scenario
        slow = self.rng.random() < self.params.p_slow  # one draw a packet, whichever path it takes
        return sc.max_delay_ticks if slow else max(1, min(sc.delay_ticks(self.params.short), sc.max_delay_ticks))


class Deadline(ncs.LossLaw):
    """A packet later than `deadline` s is dropped as stale; any other is lost with probability `p`."""

    class Params(ncs.Params):
        deadline: float = Field(gt=0, description="s, the latest a packet is taken")
        p: float = Field(0.0, ge=0, le=1, description="probability a packet in time is lost anyway")

    def lost(self, packet: ncs.Sent, fate: ncs.Fate) -> bool:
        dropped = self.rng.random() < self.params.p  # drawn for every packet: the stream hangs on no delay
        return fate.delay * self.design.scenario.dt > self.params.deadline or dropped


class Gust(ncs.DisturbanceLaw):
    """w = M on every element during the first `length` s of every `period` s, else 0 (known ahead:
    it depends on the tick alone, so the sensor's promises may replay it)."""

    class Params(ncs.Params):
        period: float = Field(gt=0, description="s between the starts of two gusts")
        length: float = Field(gt=0, description="s a gust lasts, at most period")

        @model_validator(mode="after")
        def _fits(self) -> Gust.Params:
            if self.length > self.period:
                raise ValueError(f"length = {self.length:g} s must be at most period = {self.period:g} s")
            return self

    def draw(self, tick: int, x: tuple[float, ...], inputs: Mapping[str, object]) -> tuple[float, ...]:
        t = tick * self.design.dt
        on = math.fmod(t, self.params.period) < self.params.length
        return (self.M if on else 0.0,) * self.size


# %% A run of the scalar plant with all three. `plugins=["__main__"]` allows this notebook's own
# classes (a scenario is data: a "module:Class" in one is imported only when allowed); the scalar
# scenario's `channel.delay` is a word, so the tables go in as a scenario built in Python
if __name__ == "__main__":
    duration = 50.0 if os.environ.get("NCS_FULL") else 5.0
    tables = ncs.load("scalar", {"duration": duration, "record.overwrite": True}, plugins=["__main__"]).model_dump()
    tables["channel"] |= {"delay": {"kind": "__main__:TwoLevel", "params": {"short": 0.01, "p_slow": 0.2}},
                          "loss": {"kind": "__main__:Deadline", "params": {"deadline": 0.04, "p": 0.02}},
                          "order": ["delay", "loss"]}
    tables["plant"]["disturbance"] = {"kind": "__main__:Gust", "bound": 0.4, "params": {"period": 0.5, "length": 0.1}}
    sc = ncs.Scenario.model_validate(tables)
    run = ncs.simulate(sc, record="own_laws.mcap")
    print(run)
    assert run.summary.packets > 0 and sum(m.lost for m in run.summary.modes) > 0  # the deadline dropped the slow ones
    assert ncs.open_recording("own_laws.mcap").summary.digest == run.summary.digest
