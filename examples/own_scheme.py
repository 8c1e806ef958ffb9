# %% [markdown]
# # Bring your own scheme
#
# A sign-only event-triggered scheme, written as an `ncs.Scheme`, run, recorded, analyzed and
# held to its guarantees like the built-in ones. A notebook in Jupytext's percent format: open it
# as a notebook (Jupyter with Jupytext, VS Code) or run it as a script.
#
#     python examples/own_scheme.py             # 5 s runs
#     NCS_FULL=1 python examples/own_scheme.py  # 50 s runs
#
# The scheme: the paper's trigger |z| = J, but every packet is the sign bit alone, and the decoder
# takes the packet as sent half-way through the delay window, zbar = sign J e^{A gamma/2}. Then
# z(t_c+) = sign J (e^{A Delta} - e^{A gamma/2}) + (what w added over Delta), so for every delay
# Delta <= gamma, |z(t_c+)| <= J (e^{A gamma} - e^{A gamma/2}) + M (e^{A gamma} - 1)/A, which is at most
# rho0 J when J >= M (e^{A gamma} - 1)/A / (rho0 - e^{A gamma} + e^{A gamma/2}): that is its design rule.
# Since |z(t_c+)| <= rho0 J, the mode is held to the real modes' rows of the guarantee table
# (held_as = "real"): the error bound of Lemma 1, the jump bound, Lemma 2's
# inter-event time, the delay and the rate g (1/tau + 1/T).
#
# Writes own_scheme.mcap into the working folder.

# %% The scheme: a Scheme designs each channel mode; the mode is its trigger, coding and theory
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import ClassVar

import ncs


@dataclass(frozen=True, kw_only=True)
class SignOnlyMode(ncs.ChannelMode):
    kind: ClassVar[str] = "sign-only"
    held_as: ClassVar[str | None] = "real"  # its guarantees: the real modes' rows of the table
    rate_labels: ClassVar[tuple[str | None, str | None, str]] = ("sign-only R_s", None, "A/ln2")

    def encode(self, z_s: complex, t_s: float, tick: int) -> str:
        return "0" if z_s.real >= 0 else "1"

    def decoded_time(self, bits: str, t_c: float) -> float:
        return t_c - self.gamma / 2

    def zbar(self, bits: str, tick: int, dt: float) -> float:
        sign = -1.0 if bits == "1" else 1.0
        return sign * self.J * math.exp(self.A * self.gamma / 2)

    def bounds(self) -> list[ncs.Bound]:
        A, J, M, rho0, gamma = self.A, self.J, self.M, self.rho0, self.gamma
        tau = ncs.inter_event_lower(A, J, M, rho0)
        return [tau, ncs.error_bound(A, J, M, gamma),
                ncs.Bound(name="sign-only sufficient R_s", equation="sign-only R_s", value=1 / tau.value,
                             unit="bit/s"),
                ncs.data_rate_real(A)]


class SignOnly(ncs.Scheme):
    name = "sign-only"

    def design(self, ctx: ncs.ModeContext) -> tuple[ncs.ChannelMode, list[str]]:
        if not ctx.mode.is_real:
            raise ncs.ScenarioError("scheme.kind: the sign-only scheme takes real modes")
        s, gamma, A = ctx.scenario.scheme, ctx.scenario.channel.gamma, ctx.A
        room = s.rho0 - (math.exp(A * gamma) - math.exp(A * gamma / 2))
        if room <= 0:
            raise ncs.ScenarioError(f"channel.gamma = {gamma:g}: too long for the sign bit alone "
                                    f"(e^(A gamma) - e^(A gamma/2) must be below rho0 = {s.rho0:g})")
        floor = ctx.M * ncs.growth(A, gamma) / room
        J = floor + s.J_margin
        return SignOnlyMode(**ctx.common(), phase_bits=0, J=J, J_floor=floor, g=1, g_paper=1), []


# %% [markdown]
# ## A run of it on the scalar plant, recorded, and the recording analyzed
#
# The classes above live in this notebook's namespace, the module `__main__`. Given as the class
# itself, `{"scheme.kind": SignOnly}`, the scenario names it `"__main__:SignOnly"` and allows exactly
# that module to run (a scenario is data: ncs imports a scheme's module only when it is installed
# as a plug-in, entry-point group ncs.schemes, or allowed). `ncs.simulate` and `ncs.open_recording`
# run in this process, so they find it here; the results call it by its own `name`, "sign-only".
#
# `ncs up` runs every role in a process of its own, which imports the scheme by its module name:
# a class of `__main__` is refused before any process starts, saying so. Put the classes in a
# module beside the notebook (this file is one: `from own_scheme import SignOnly`), and `ncs.up`
# gives its folder to the roles and runs it with the digest of `ncs.simulate` (docs/schemes.md).
# Importing the module defines the classes and runs nothing else: the cell below runs only as the
# notebook or script itself (`__name__ == "__main__"`).

# %%
if __name__ == "__main__":
    duration = 50.0 if os.environ.get("NCS_FULL") == "1" else 5.0
    # record.overwrite: a second run of this notebook replaces its own file (ncs overwrites none unless told to)
    sc = ncs.load("scalar", {"scheme.kind": SignOnly, "channel.gamma": 0.01, "duration": duration,
                             "record.overwrite": True})
    run = ncs.simulate(sc, record="own_scheme.mcap")
    assert run.summary.scheme == "sign-only"  # its own name, not "__main__:SignOnly"
    print(f"sign-only: R_s {run.summary.R_s:.3f} bit/s, {run.summary.packets} packets of 1 bit, "
          f"digest {run.summary.digest}")
    for check in run.checks:
        print(f"  {check.name}: {'holds' if check.held else 'BROKEN'} ({check.violations} of {check.of})")
    assert run.ok
    replayed = ncs.open_recording("own_scheme.mcap")
    assert replayed.summary.digest == run.summary.digest and replayed.ok
    timing = ncs.simulate(ncs.load("scalar", {"channel.gamma": 0.01, "duration": duration}))
    print(f"the paper's timing scheme on the same plant: R_s {timing.summary.R_s:.3f} bit/s")
