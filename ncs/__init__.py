"""ncs: a networked-control emulator for event-triggered stabilization over a delayed channel.

The Python interface (ncs.api), for notebooks and scripts:

    import ncs
    sc = ncs.load("pendulum", {"channel.gamma": 0.05})
    run = ncs.simulate(sc, trace=True)       # or ncs.up(sc): every role its own process, same digest
    run.summary.R_s, run.summary.digest, [c.name for c in run.checks if not c.held]
    run.to_pandas()                          # one row per tick (pip install 'ncs[pandas]')
    ncs.sweep(sc, {"channel.gamma": [0.01, 0.05, 0.1]}, seeds=3).to_pandas()
    ncs.compare(sc, {"channel.gamma": [0.01, 0.05, 0.1]}, seeds=2).rows   # timing, no-timing, periodic
    ncs.open_recording("run.mcap").summary   # what `ncs analyze` reads
    ncs.theory(sc).modes[0].bounds
    ncs.save(sc, "mine.toml")                # its TOML, which ncs.load reads back to the same digest
    ncs.simulate_network(ncs.load("pendulum-8-link")).summary.network.delay_max   # 8 loops, one link
    ncs.capacity(ncs.load("pendulum-8-link")).rows    # how many loops the link carries, per scheme

Every result (Run, Sweep, Comparison, TheoryReport) shows itself in a notebook as a compact table,
prints as the text `ncs` prints, and has .to_pandas() and .plot() (a matplotlib Figure). A scheme of
one's own subclasses ncs.Scheme and ncs.ChannelMode and states its bounds with ncs.Bound and the
paper's helpers exported here (ncs.inter_event_lower, ncs.error_bound, ...; examples/own_scheme.py).

Nothing is imported until a name is used: `import ncs` stays instant, and zenoh, fmpy and
matplotlib are loaded only by what needs them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ncs.version import __version__

if TYPE_CHECKING:
    from ncs.api import (
        LoopsRun,
        Run,
        Sweep,
        TheoryReport,
        capacity,
        compare,
        load,
        open_recording,
        save,
        simulate,
        simulate_network,
        sweep,
        theory,
        up,
        with_overrides,
    )
    from ncs.errors import RunError, ScenarioError
    from ncs.network.delay import DelayLaw
    from ncs.network.laws import Fate, Sent
    from ncs.network.loss import LossLaw
    from ncs.network.models import NetworkModel
    from ncs.plants.disturbance import DisturbanceLaw
    from ncs.plugins import Params
    from ncs.scenario import Scenario
    from ncs.scheme.mode_kinds import ChannelMode, Limits
    from ncs.scheme.schemes import ModeContext, Scheme
    from ncs.scheme.theory import (
        Bound,
        Condition,
        data_rate_complex,
        data_rate_real,
        error_bound,
        growth,
        inter_event_lower,
        trigger_rate_upper,
    )
    from ncs.studies.capacity import CapacityReport, CapacityRow
    from ncs.studies.compare import CompareRow, Comparison
    from ncs.verdict.summary import Check, DelayModel, LossModel, ModeSummary, ModeTheory, RunSummary, StateSummary, Transport

_FROM = {
    "ncs.api": ("LoopsRun", "Run", "Sweep", "TheoryReport", "capacity", "compare", "load", "open_recording", "save", "simulate",
                "simulate_network", "sweep", "theory", "up", "with_overrides"),
    "ncs.errors": ("RunError", "ScenarioError"),
    "ncs.verdict.summary": ("Check", "DelayModel", "LossModel", "ModeSummary", "ModeTheory", "RunSummary", "StateSummary",
                            "Transport"),
    "ncs.scenario": ("Scenario",),
    "ncs.scheme.schemes": ("ModeContext", "Scheme"),  # a user's own scheme: scheme.kind = "module:Class"
    "ncs.scheme.mode_kinds": ("ChannelMode", "Limits"),
    # the paper's bounds a scheme's ChannelMode.bounds states its own with
    "ncs.scheme.theory": ("Bound", "Condition", "data_rate_complex", "data_rate_real", "error_bound", "growth",
                          "inter_event_lower", "trigger_rate_upper"),
    "ncs.studies.compare": ("CompareRow", "Comparison"),
    "ncs.studies.capacity": ("CapacityReport", "CapacityRow"),
    # a user's own laws (docs/plugins.md): channel.delay, channel.loss, plant.disturbance = "module:Class"
    "ncs.network.delay": ("DelayLaw",),
    "ncs.network.loss": ("LossLaw",),
    "ncs.network.laws": ("Fate", "Sent"),
    "ncs.network.models": ("NetworkModel",),  # network.kind = "module:Class"
    "ncs.plants.disturbance": ("DisturbanceLaw",),
    "ncs.plugins": ("Params",),
}
_WHERE = {name: module for module, names in _FROM.items() for name in names}
# the names of _FROM, spelled out for readers and linters
__all__ = ["Bound", "CapacityReport", "CapacityRow", "ChannelMode", "Check", "CompareRow", "Comparison", "Condition",
           "DelayLaw", "DelayModel", "DisturbanceLaw", "Fate", "Limits", "LoopsRun", "LossLaw", "LossModel",
           "ModeContext", "ModeSummary", "ModeTheory", "NetworkModel", "Params", "Run", "RunError", "RunSummary",
           "Scenario", "ScenarioError", "Scheme", "Sent", "StateSummary", "Sweep", "TheoryReport", "Transport",
           "__version__", "capacity", "compare", "data_rate_complex", "data_rate_real", "error_bound", "growth",
           "inter_event_lower", "load", "open_recording", "save", "simulate", "simulate_network", "sweep", "theory",
           "trigger_rate_upper", "up", "with_overrides"]


def __getattr__(name: str) -> Any:
    """The public names, imported on first use (PEP 562)."""
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'ncs' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # once found, an ordinary attribute
    return value


def __dir__() -> list[str]:
    """The public names (`__all__`), which tab completion and help(ncs) offer: the lazy ones
    are not in the module's namespace until first used."""
    return sorted(__all__)
