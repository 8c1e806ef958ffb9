"""From a validated scenario to the numbers every role runs on: modes, J, g, the discrete model.

Which modes use the channel: the strictly unstable ones (Re lambda > 0), as in the paper, plus the
marginal ones (Re lambda = 0) when `scheme.modes = "unstable+marginal"`. The others are
estimated open loop. Each channel mode is designed as the scalar plant of Sections III-IV with
its own eigenvalue and its own disturbance bound.

The mode's disturbance is (P^-1 w)_i, bounded by M ||row_i(P^-1)||_1 when |w_j| <= M for every
element j. That is the bound used by default; `scheme.disturbance_bound = "paper"` designs with M
as printed, which is smaller, and warns that the paper's guarantees then no longer hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ncs import theory
from ncs.errors import ScenarioError
from ncs.modes import Discrete, ModalForm, Mode, check_closed_loop, decompose, discretize
from ncs.scenario import Scenario


@dataclass(frozen=True)
class ChannelMode:
    """One mode that uses the channel, designed as the paper's scalar plant."""

    slot: int  # position among the channel modes (the packet's mode id)
    mode: Mode
    A: float  # its eigenvalue (real modes)
    vector: tuple[float, ...]  # column of P: a jump zbar moves x^ by vector * zbar
    row: tuple[float, ...]  # row of P^-1: s_i = row . x
    M: float  # the disturbance bound the design uses
    M_true: float  # M ||row_i(P^-1)||_1, what the mode can actually see
    J: float
    J_floor: float  # the paper's lower bound on J
    g: int  # bits per packet
    g_paper: int  # eq. efkfek!!!45hgree
    rho0: float
    b: float
    gamma: float


@dataclass(frozen=True)
class Design:
    scenario: Scenario
    modal: ModalForm
    channel_modes: tuple[ChannelMode, ...]
    model: Discrete
    K: tuple[tuple[float, ...], ...]
    header_bits: int  # bits naming the mode, when several modes share the channel
    warnings: tuple[str, ...]

    @property
    def dt(self) -> float:
        return self.scenario.dt


def _channel_mode(slot: int, mode: Mode, sc: Scenario, M: float) -> tuple[ChannelMode, list[str]]:
    s = sc.scheme
    gamma = sc.channel.gamma
    warnings: list[str] = []
    if not mode.is_real:
        raise ScenarioError(
            f"plant.A: mode {mode.index + 1} (lambda = {mode.eigenvalue:.5g}) is complex; complex modes "
            "use the channel through the Section V design, which this version does not provide")
    A = mode.eigenvalue.real
    row = tuple(c.real for c in mode.row)
    M_true = M * sum(abs(c) for c in row)
    M_design = M_true if s.disturbance_bound == "mode" else M
    if s.disturbance_bound == "paper" and M_true > M:
        warnings.append(
            f"scheme.disturbance_bound = \"paper\": mode {mode.index + 1} is designed for M = {M:g}, but its "
            f"disturbance (P^-1 w)_{mode.index + 1} can reach {M_true:.4g}; the bounds of Lemmas "
            "lem:uperboundz and le:mine are no longer guaranteed")
    floor = theory.j_lower_bound(A, M_design, s.rho0, gamma)
    if s.J == "auto":
        J = floor + s.J_margin
    else:
        J = float(s.J)
        if not J > floor:
            raise ScenarioError(
                f"scheme.J = {J:g}: must exceed M (e^(A gamma) - 1)/(A rho0) = {floor:.6g} for mode "
                f"{mode.index + 1} (lambda = {A:.5g}, M = {M_design:.4g}, gamma = {gamma:g}); "
                "Theorem thm:suf-cond-ET")
    g_paper_bound = theory.packet_size_integer(A, J, M_design, s.rho0, s.b, gamma)
    if not math.isfinite(g_paper_bound.value):
        raise ScenarioError(f"scheme: no finite packet size meets eq. efkfek!!!45hgree for mode {mode.index + 1}")
    g_paper = int(g_paper_bound.value)
    g = g_paper if s.packet == "paper" else int(s.packet)
    if g < g_paper:
        warnings.append(
            f"scheme.packet = {g}: fewer bits than eq. efkfek!!!45hgree asks for mode {mode.index + 1} "
            f"({g_paper}); |z(t_c+)| <= rho0 J is no longer guaranteed")
    return ChannelMode(slot, mode, A, tuple(c.real for c in mode.vector), row, M_design, M_true, J, floor, g,
                       g_paper, s.rho0, s.b, gamma), warnings


def build(sc: Scenario) -> Design:
    """All design numbers for a scenario; raises ScenarioError naming the key that makes it invalid."""
    A = np.array(sc.plant.A, dtype=float)
    B = np.array(sc.plant.B, dtype=float)
    K = np.array(sc.controller.K, dtype=float)
    check_closed_loop(A, B, K)
    modal = decompose(A)
    wanted = {"unstable"} | ({"marginal"} if sc.scheme.modes == "unstable+marginal" else set())
    M = sc.plant.disturbance.bound
    channel_modes: list[ChannelMode] = []
    warnings: list[str] = []
    for mode in modal.modes:
        if mode.kind in wanted:
            cm, w = _channel_mode(len(channel_modes), mode, sc, M)
            channel_modes.append(cm)
            warnings += w
    x0 = np.array(sc.plant.x0)
    xhat0 = np.array(sc.plant.xhat_initial)
    for cm in channel_modes:
        z0 = float(np.dot(cm.row, x0 - xhat0))
        if not abs(z0) < cm.J:
            raise ScenarioError(
                f"plant.xhat0: the initial estimation error of mode {cm.mode.index + 1} is |z(0)| = {abs(z0):.4g}, "
                f"which must be below J = {cm.J:.4g} (Lemma lem:uperboundz assumes |z(0)| < J)")
    if not channel_modes:
        warnings.append("no mode uses the channel (no mode is unstable): nothing will be sent")
    header = math.ceil(math.log2(len(channel_modes))) if len(channel_modes) > 1 else 0
    return Design(sc, modal, tuple(channel_modes), discretize(A, B, sc.dt),
                  tuple(tuple(float(v) for v in row) for row in K), header, tuple(warnings))
