"""`ncs design`: the design parameters the paper leaves open, chosen to minimize the rate bound.

For one real channel mode the bound a run obeys is R_tr <= A/ln((JA + M)/(rho0 JA + M)) (eq.
uppertrig1234) times the integer g of eq. efkfek!!!45hgree. Both fall as J grows, so J alone
would be pushed up without limit; what J buys is a looser estimation error, |z| <= J e^{A gamma}
+ (M/A)(e^{A gamma} - 1) (Lemma lem:uperboundz). The search therefore holds that error bound
at the scenario's (or a given) value, takes the largest J it allows, and searches rho0 and b.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ncs import scenario
from ncs.errors import ScenarioError
from ncs.paper import cite
from ncs.plants.model import design_for
from ncs.runtime.local import simulate
from ncs.scenario import Scenario
from ncs.scheme import theory
from ncs.scheme.design import ChannelMode, build, single_event_mode


@dataclass(frozen=True)
class Choice:
    rho0: float
    b: float
    J: float
    g: int
    rate_bound: float  # eq. uppertrig1234 x integer g


def rate_bound(A: float, J: float, M: float, rho0: float, b: float, gamma: float) -> tuple[int, float]:
    """(g, the bound a run obeys) for one design; inf where the design is not admissible."""
    if not J > theory.j_lower_bound(A, M, rho0, gamma):
        return 0, math.inf
    g = theory.packet_size_integer(A, J, M, rho0, b, gamma).value
    return int(g), theory.trigger_rate_upper(A, J, M, rho0).value * g


def largest_J(A: float, M: float, gamma: float, error_limit: float) -> float:
    """The J whose Lemma lem:uperboundz bound equals error_limit."""
    return (error_limit - M * theory.growth(A, gamma)) * math.exp(-A * gamma)


def search(cm: ChannelMode, error_limit: float, rho0s: np.ndarray, bs: tuple[float, ...]) -> Choice | None:
    J = largest_J(cm.A, cm.M, cm.gamma, error_limit)
    best: Choice | None = None
    for rho0 in rho0s:
        for b in bs:
            g, bound = rate_bound(cm.A, J, cm.M, float(rho0), b, cm.gamma)
            if best is None or bound < best.rate_bound:
                best = Choice(float(rho0), b, J, g, bound)
    return best if best is not None and math.isfinite(best.rate_bound) else None


def design_report(sc: Scenario, error_limit: float | None = None, run: bool = True) -> dict[str, Any]:
    design = design_for(sc)
    cm = single_event_mode(design, "ncs design")
    limit = error_limit if error_limit is not None else theory.error_bound(cm.A, cm.J, cm.M, cm.gamma).value
    paper = Choice(cm.rho0, cm.b, cm.J, *rate_bound(cm.A, cm.J, cm.M, cm.rho0, cm.b, cm.gamma))
    best = search(cm, limit, np.round(np.arange(0.01, 0.995, 0.005), 3), (1.0001, 1.001, 1.01, 1.1))
    if best is None:
        raise ScenarioError(f"--max-error {limit:g}: no admissible J, rho0, b keeps |z| within it")
    report: dict[str, Any] = {"scenario": sc.name, "error_limit": limit, "eigenvalue": cm.A, "M": cm.M,
                              "gamma": cm.gamma, "paper": paper.__dict__, "designed": best.__dict__}
    if run:
        designed = scenario.with_scheme(sc, f"{sc.name} (designed)", rho0=best.rho0, b=best.b, J=best.J, packet="paper")
        report["paper"]["R_s"] = simulate(design).summary.R_s
        report["designed"]["R_s"] = simulate(build(designed, (design.A, design.B))).summary.R_s
    return report


def format_design(r: dict[str, Any]) -> str:
    lines = [f"{r['scenario']}: mode lambda {r['eigenvalue']:.6g}, M {r['M']:.4g}, gamma {r['gamma']:g}; "
             f"holding |z| <= {r['error_limit']:.5g} ({cite('lem:uperboundz')})"]
    for label in ("paper", "designed"):
        c = r[label]
        measured = f", measured R_s {c['R_s']:.4g} bit/s" if "R_s" in c else ""
        lines.append(f"  {label:<9} rho0 {c['rho0']:<6g} b {c['b']:<7g} J {c['J']:.6g}  g {c['g']}  "
                     f"bound {c['rate_bound']:.5g} bit/s{measured}")
    return "\n".join(lines)
