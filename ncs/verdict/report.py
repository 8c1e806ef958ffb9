"""A run's summary and a scenario's theory, from the design and the monitor, and their text form.

`checks` is the one list of the guarantees a run is held to (the rows of ncs.verdict.guarantees),
each with the monitor's counts; every command that runs or replays a run prints it and exits on
it (`RunSummary.broken`).
"""

from __future__ import annotations

import hashlib
import math
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace
from typing import Any

from ncs.network import fixed_point
from ncs.network.base import DelayBound
from ncs.paper import cite
from ncs.plants.model import loop_designs
from ncs.roles.network import LoopPort, NetworkRole
from ncs.scenario import Channel, GilbertLoss, Network, PluginLaw, Scenario, UniformDelay
from ncs.scheme import schemes, theory
from ncs.scheme.design import ChannelMode, Design
from ncs.scheme.mode_kinds import Limits
from ncs.scheme.no_return import loss_bounds
from ncs.verdict.counts import ModeStats, Subject
from ncs.verdict.guarantees import (
    DELAY,
    DIVERGED,
    ERROR,
    ERROR_PERIODIC,
    INTER_EVENT,
    JUMP,
    NETWORK_DELAY,
    QUANTIZER_RANGE,
    Guarantee,
    for_kind,
    rate_bounds,
)
from ncs.verdict.monitor import Monitor, NetworkStats
from ncs.verdict.summary import (
    Check,
    DelayModel,
    InputDisturbance,
    LoopOnNetwork,
    LoopsSummary,
    LossModel,
    ModeDesign,
    ModeSummary,
    ModeTheory,
    NetworkSummary,
    NetworkTheory,
    RealtimeSummary,
    RunSummary,
    StateSummary,
    TheoryReport,
)


def _mode_header(cm: ChannelMode) -> dict[str, Any]:
    return {"slot": cm.slot, "mode": cm.mode.index + 1, "kind": cm.kind, "eigenvalue": cm.eigenvalue, "M": cm.M,
            "M_true": cm.M_true, "phase_bits": cm.phase_bits,
            "J": cm.J, "J_floor": cm.J_floor, "g": cm.g, "g_paper": cm.g_paper, "rho0": cm.rho0, "b": cm.b,
            "gamma": cm.gamma, "label": cm.label}


def theory_report(design: Design) -> TheoryReport:
    sc = design.scenario
    return TheoryReport(scenario=sc.name, scheme=schemes.name_of(sc), eigenvalues=tuple(m.eigenvalue for m in design.modal.modes),
                        modes=tuple(ModeTheory(**_mode_header(cm), bounds=(*cm.bounds(), *_loss_bounds(design, cm)))
                                    for cm in design.channel_modes),
                        disturbance_through_u=input_disturbance_bound(design) if design.scenario.plant.w_through_u
                        else None,
                        network=None if sc.network.kind == "ideal" else network_theory(design),
                        warnings=tuple(design.warnings))


def network_theory(design: Design) -> NetworkTheory:
    """Every flow's bound on the network at each loop's design, and the gamma fixed point of copies
    of the loop (none for [[loop]] tables of different loops: each keeps its own gamma)."""
    sc, net = design.scenario, design.scenario.network
    found = loop_bounds(net, loop_designs(design))
    if sc.loop:
        return NetworkTheory(kind=net.kind, loops=net.loops, capacity=net.capacity or 0.0, dt=sc.dt,
                             gamma=sc.channel.gamma, D=sc.max_delay_ticks, bounds=tuple(found), fixed_point=None,
                             fixed_point_D=None, fixed_point_bound=None,
                             why="not sought for [[loop]] tables: the fixed point is one gamma for copies of one loop")
    point = fixed_point.fixed_point(sc)
    return NetworkTheory(kind=net.kind, loops=net.loops, capacity=net.capacity or 0.0, dt=sc.dt, gamma=sc.channel.gamma,
                         D=sc.max_delay_ticks, bounds=tuple(found), fixed_point=point.gamma, fixed_point_D=point.D,
                         fixed_point_bound=point.worst if point.found else None, why=point.why)


def format_network_theory(n: NetworkTheory) -> list[str]:
    """The bound with its terms, whether it is within gamma, and the fixed point."""
    worst = n.worst
    verdict = (f"d = {worst.ticks(n.dt)} ticks {'<=' if n.covered else '>'} D = {n.D}: "
               f"{'within' if n.covered else 'PAST'} gamma" if worst.finite else f"none: {worst.why}")
    lines = [f"network {n.kind}, {n.loops} loops, capacity {n.capacity:g} bit/s ({worst.analysis})",
             f"  delay bound at gamma = {n.gamma:g} s: "
             f"{f'{worst.seconds:.6g} s' if worst.finite else 'no finite one'}, loop {worst.loop} ({verdict})"]
    lines += [f"    {t.name:<44} {float(t.seconds):.6g} s" for t in worst.terms]
    others = sorted({round(b.seconds, 12) for b in n.bounds})
    if len(others) > 1:
        lines.append(f"  the loops' bounds range from {others[0]:.6g} s to {others[-1]:.6g} s")
    if n.fixed_point is None:
        lines.append(f"  fixed point: none ({n.why})")
    else:
        b = n.fixed_point_bound
        assert b is not None
        lines.append(f"  fixed point: gamma* = {n.fixed_point:g} s (bound there {b.seconds:.6g} s, d = {b.ticks(n.dt)} "
                     f"ticks <= D = {n.fixed_point_D})")
    return lines


def _loss_bounds(design: Design, cm: ChannelMode) -> list[theory.Bound]:
    sc = design.scenario
    return loss_bounds(cm, sc.dt, sc.scheme.localize, sc.max_delay_ticks, sc.channel.loss, len(design.channel_modes))


def input_disturbance_bound(design: Design) -> InputDisturbance:
    """plant.fmu.w = "input": w enters with u, |w_k| <= M, so the state sees B w with
    |(B w)_j| <= M sum_k |B_jk| (each mode's M_true is the exact max of |(P^-1 B w)_i|)."""
    M = design.scenario.plant.disturbance.bound
    return InputDisturbance(M=M, state_bound=tuple(M * sum(abs(b) for b in row) for row in design.B))


def _mode_check(g: Guarantee, m: Subject, st: ModeStats, T: float, assumed_all_run: bool) -> Check:
    """Row `g` of the table held against one mode's counts: its violations (those while every
    assumption held apart; a "run" row's, such as the rate, only when they held all run), cases and numbers."""
    kind, scope = m.cm.guarantee_kind, f"mode {m.cm.mode.index + 1}"
    if g.judge is not None:
        over, detail = g.judge(m, st, T)
        return Check.of_guarantee(g, kind, scope, over, 1, detail, assumed=over if assumed_all_run else 0)
    t = st.rows[g.key]
    assert g.detail is not None  # every row the monitor counts says its numbers
    if t.off:
        return Check.of_guarantee(g, kind, scope, 0, 0, f"not checked: {t.off} ({g.detail(m, t)})", skipped=t.off)
    return Check.of_guarantee(g, kind, scope, t.violations, t.cases, g.detail(m, t), assumed=t.assumed)


def checks(design: Design, monitor: Monitor) -> list[Check]:
    """Every guarantee a run is held to, with the monitor's counts: per channel mode the rows of
    the table (ncs.verdict.guarantees) for its kind, then the plant's state. The one list `ncs sim`,
    `ncs up`, `ncs analyze` and `ncs sweep` print and exit on."""
    T = monitor.ticks * design.dt
    held = monitor.broken_at is None
    out = [_mode_check(g, Subject(cm, lim), st, T, held)
           for cm, st, lim in zip(design.channel_modes, monitor.stats, monitor.limits)
           for g in for_kind(cm.guarantee_kind)]
    out.append(_divergence(design, monitor))
    if monitor.shared is not None:
        out.append(_network_check(monitor, monitor.shared))
    return out


def _network_check(monitor: Monitor, port: LoopPort) -> Check:
    """Every delivered packet's exact delay against the bound the network's analysis derives for its
    flow, as fixed at its offer (ncs.roles.network.RunBounds); those with no finite bound are counted apart."""
    net = monitor.network
    bound = max(port.bounds, key=lambda b: b.seconds)
    held = net.delivered - net.unbounded
    if held == 0 and (net.unbounded or not bound.finite):
        why = bound.why or "after a give-up"
        return Check.of_guarantee(NETWORK_DELAY, "network", "network", 0, 0, f"not checked: no finite bound "
                                  f"({why}); longest {net.delay_max:.6g} s", skipped=why)
    detail = f"longest {net.delay_max:.6g} s, derived bound {bound.seconds:.6g} s ({bound.analysis})"
    if net.bound_max > bound.seconds:
        detail += f", up to {net.bound_max:.6g} s for the packets offered after longer ones or a give-up"
    if net.unbounded:
        detail += f"; {net.unbounded} delivered after a give-up with no finite bound, not held to one"
    return Check.of_guarantee(NETWORK_DELAY, "network", "network", net.over_bound, held, detail,
                              assumed=net.assumed)


def _divergence(design: Design, monitor: Monitor) -> Check:
    """The plant has diverged when a state leaves the bound its design implies (or plant.state_bound)
    or stops being finite; a NaN state can hide from the |z| checks (NaN compares false), never from this one."""
    bound, gone = monitor.state_bound.describe(), monitor.diverged
    if gone is None:
        detail = f"largest |x| {max(monitor.max_abs_x, default=0.0):.6g}, {bound}"
    else:
        detail = f"diverged at tick {gone.tick} (t = {gone.tick * design.dt:g} s): {gone.what}, beyond {gone.beyond}"
    return Check.of_guarantee(DIVERGED, "plant", "plant", monitor.diverged_ticks, monitor.ticks, detail,
                              assumed=monitor.diverged_assumed)


def _cited(labels: tuple[str | None, str | None, str]) -> tuple[str | None, str | None, str]:
    """A kind's rate labels as the paper numbers them: the keys of a summary's `theory`."""
    sufficient, necessary, data_rate = labels
    return (None if sufficient is None else cite(sufficient), None if necessary is None else cite(necessary),
            cite(data_rate))


def _mode(cm: ChannelMode, st: ModeStats, lim: Limits, T: float) -> ModeSummary:
    """One channel mode's figures in the summary (its checks are in `checks`)."""
    common = {
        **_mode_header(cm),
        "packets": st.packets, "bits": st.bits, "R_s": st.bits / T, "R_tr": st.packets / T,
        "g_min": st.g_min, "g_mean": st.bits / st.packets if st.packets else 0.0, "g_max": st.g_max,
        "max_abs_z": st.worst(ERROR.key, st.worst(ERROR_PERIODIC.key, 0.0)), "z_bound": lim.z,
        "receptions": st.receptions, "max_delay": st.worst(DELAY.key, 0.0), "delay_ticks": dict(sorted(st.delay_ticks.items())),
        "theory": {b.equation: b for b in cm.bounds()},
        "lost": st.lost, "delays_over_gamma": st.delays_over_gamma, "retransmissions": st.retransmissions,
        "rate_labels": _cited(cm.rate_labels),
    }
    bound_run, finite = rate_bounds(cm, st, lim, T)
    if not cm.event_triggered:
        return ModeSummary(**common, overflows=st.violations(QUANTIZER_RANGE.key), period=cm.sample_period(),
                           R_s_bound_run=bound_run, R_s_bound_finite=finite)
    return ModeSummary(**common, max_post_ratio=st.worst(JUMP.key, 0.0) / lim.post, post_over=st.violations(JUMP.key),
                       min_inter_event=st.worst(INTER_EVENT.key, math.inf) if st.packets > 1 else None,
                       inter_event_bound=lim.inter_event, R_s_bound_run=bound_run, R_s_bound_finite=finite)


def run_summary(design: Design, monitor: Monitor) -> RunSummary:
    sc = design.scenario
    T = monitor.ticks * sc.dt
    bits = sum(st.bits for st in monitor.stats)
    packets = sum(st.packets for st in monitor.stats)
    return RunSummary(
        scenario=sc.name, seed=sc.seed, ticks=monitor.ticks, duration=T, dt=sc.dt,
        gamma=sc.channel.gamma, delay=delay_model(sc.channel), disturbance=sc.plant.disturbance.kind,
        M=sc.plant.disturbance.bound, localize=sc.scheme.localize,
        packets=packets, delivered=monitor.delivered, payload_bits=bits, header_bits=design.header_bits,
        R_s=bits / T, R_tr=packets / T,
        modes=tuple(_mode(cm, st, lim, T) for cm, st, lim in zip(design.channel_modes, monitor.stats, monitor.limits)),
        states=tuple(StateSummary(name=n, max_abs=m, final=f)
                     for n, m, f in zip(sc.plant.names, monitor.max_abs_x, monitor.final_x)),
        checks=tuple(checks(design, monitor)), digest=monitor.digest, warnings=tuple(design.warnings),
        loss=loss_model(sc.channel.loss), scheme=schemes.name_of(sc),
        assumptions_broken_at=None if monitor.broken_at is None else monitor.broken_at * sc.dt,
        diverged_at=None if monitor.diverged is None else monitor.diverged.tick * sc.dt)


def loop_bounds(net: Network, designs: Sequence[Design]) -> list[DelayBound]:
    """Every flow's derived bound on the network, loop by loop and mode by mode, at each loop's design."""
    traffics = [fixed_point.traffic_of(d.scenario, d.channel_modes, d.header_bits) for d in designs]
    return fixed_point.bounds(net, fixed_point.loop_flows(net, traffics, designs[0].dt))


def held_to(design: float, net: NetworkStats) -> float:
    """The largest bound a loop's deliveries were held to: at least the design's, inf when some were
    held to none."""
    return math.inf if net.unbounded else max(design, net.bound_max)


def network_summary(sc: Scenario, role: NetworkRole, designs: Sequence[Design], monitors: list[Monitor],
                    bounds: list[DelayBound]) -> NetworkSummary:
    """The shared network of a run: measured delays against each loop's gamma and derived bound."""
    T = (monitors[0].ticks if monitors else 0) * sc.dt
    per_loop = []
    for n, (d, m, port) in enumerate(zip(designs, monitors, role.ports)):
        design = max(b.seconds for b in port.bounds)
        per_loop.append(LoopOnNetwork(loop=n, seed=d.scenario.seed, gamma=d.scenario.channel.gamma,
                                      delivered=m.network.delivered,
                                      delay_max=m.network.delay_max, delay_bound=held_to(design, m.network),
                                      design_bound=design, unbounded=m.network.unbounded,
                                      over_bound=m.network.over_bound,
                                      delays_past_gamma=sum(st.delays_over_gamma for st in m.stats),
                                      dropped=dict(sorted(port.drops.items())),
                                      utilization=float(port.airtime) / T if T else 0.0))
    at_design = max(bounds, key=lambda b: b.seconds)
    final = max(role.bounds.now, key=lambda b: b.seconds) if role.bounds is not None else at_design
    dropped: Counter[str] = Counter()
    for p in per_loop:
        dropped.update(p.dropped)
    return NetworkSummary(kind=sc.network.kind, loops=len(per_loop), capacity=sc.network.capacity or 0.0,
                          analysis=at_design.analysis, delay_max=max(p.delay_max for p in per_loop),
                          delay_bound=max(p.delay_bound for p in per_loop), design_bound=at_design.seconds,
                          bound=(final if final.finite else at_design).to_dict(),
                          unbounded=sum(p.unbounded for p in per_loop),
                          delays_past_gamma=sum(p.delays_past_gamma for p in per_loop),
                          dropped=dict(sorted(dropped.items())), utilization=sum(p.utilization for p in per_loop),
                          queue_max=role.queue_max, per_loop=tuple(per_loop))


def shared_summary(sc: Scenario, designs: Sequence[Design], monitors: list[Monitor], role: NetworkRole,
                   bounds: list[DelayBound]) -> tuple[list[RunSummary], LoopsSummary]:
    """Many loops' run on a shared network (or its replay from a recording): each loop's summary,
    its delay named for the network, and the run's with the network's."""
    shared = DelayModel("shared", {"network": sc.network.kind})
    runs = [replace(run_summary(d, m), delay=shared) for d, m in zip(designs, monitors)]
    return runs, loops_summary(sc, runs, network_summary(sc, role, designs, monitors, bounds))


def loops_summary(sc: Scenario, loops: list[RunSummary], network: NetworkSummary | None) -> LoopsSummary:
    """Many loops' run: the digest hashes every loop's digest in loop order."""
    digest = hashlib.sha256("".join(f"{s.digest}\n" for s in loops).encode()).hexdigest()[:16]
    return LoopsSummary(scenario=sc.name, loops=tuple(loops), network=network, digest=digest)


def format_loops(s: LoopsSummary) -> str:
    """Many loops' run: a line per loop, the network, every broken check, the digest."""
    first = s.loops[0]
    where = "each on its own channel" if s.network is None else f"on one shared {s.network.kind} network"
    lines = [f"{s.scenario}: {len(s.loops)} loops {where}, {first.ticks} ticks, {first.duration:g} s, "
             f"dt {first.dt:g} s, gamma {first.gamma:g} s"]
    for n, r in enumerate(s.loops):
        past = sum(m.delays_over_gamma for m in r.modes)
        lost = sum(m.lost for m in r.modes)
        state = "assumptions held" if r.assumptions_held else \
            f"assumptions BROKEN from t = {r.assumptions_broken_at:g} s ({past} delays past gamma, {lost} lost)"
        verdict = "all hold" if r.ok else f"{len(r.broken)} broken"
        lines.append(f"  loop {n} (seed {r.seed}): R_s {r.R_s:.4g} bit/s, {r.packets} packets "
                     f"({r.delivered} delivered); {state}; guarantees {verdict} ({len(r.all_checks)} checks)")
    if (net := s.network) is not None:
        drops = ", ".join(f"{k} {v}" for k, v in net.dropped.items()) or "none"
        grown = "" if net.delay_bound == net.design_bound else \
            f" (at the design {net.design_bound:.6g} s; past it for the packets offered after longer ones or a give-up)"
        unheld = f", {net.unbounded} delivered held to no finite bound" if net.unbounded else ""
        lines += [f"network {net.kind}, capacity {net.capacity:g} bit/s: delay max {net.delay_max:.6g} s, derived "
                  f"bound {net.delay_bound:.6g} s{grown} ({net.analysis}){unheld}; {net.delays_past_gamma} delays past gamma; "
                  f"dropped: {drops}; utilization {net.utilization:.4g}; at most {net.queue_max} packets queued",
                  "  bound = " + (" + ".join(f"{t['name']} {t['seconds']:.6g} s" for t in net.bound["terms"])
                                  or f"none: {net.bound.get('why', '')}")]
    for n, r in enumerate(s.loops):
        for c in r.broken:
            lines.append(f"loop {n}:{format_check(c)[1:]}")
    after = "" if any(c.violations_assumed for c in s.broken) else ", only after an assumption broke"
    lines.append(f"guarantees: all hold in every loop ({sum(len(r.all_checks) for r in s.loops)} checks)" if s.ok
                 else f"guarantees VIOLATED in {sum(not r.ok for r in s.loops)} of {len(s.loops)} loops{after}")
    lines.append(f"digest {s.digest}")
    return "\n".join(lines)


def loss_model(loss: float | GilbertLoss | PluginLaw) -> LossModel:
    """`channel.loss` as a summary holds it: its kind and parameters."""
    if isinstance(loss, (GilbertLoss, PluginLaw)):
        return LossModel(loss.kind, loss.model_dump(exclude={"kind"}) if isinstance(loss, GilbertLoss) else loss.params)
    return LossModel("none") if loss == 0 else LossModel("independent", {"p": loss})


def delay_model(channel: Channel) -> DelayModel:
    """`channel.delay` as a summary holds it: its kind and parameters."""
    delay = channel.delay
    if isinstance(delay, str):
        return DelayModel(delay)
    return DelayModel(delay.kind, {"max": delay.max} if isinstance(delay, UniformDelay) else delay.params)


def with_realtime(summary: RunSummary, realtime: RealtimeSummary) -> RunSummary:
    """A real-time run's wall-clock figures and checks, beside (not among) the run's checks: they
    are not reproducible, so `checks` stays what `ncs sim` gives for the run. Each that broke is a
    warning too: a run that missed real time says so in its summary, not only in a table."""
    missed = tuple(realtime_warning(c) for c in realtime.checks if not c.held)
    return replace(summary, realtime=realtime, warnings=summary.warnings + missed)


def realtime_warning(c: Check) -> str:
    """The warning of a broken wall-clock check, as the summary and the recording's /events give it."""
    return f"{c.scope}: {c.rule} broken: {c.detail}"


def note_missed(realtime: RealtimeSummary, missed: Callable[[str], None]) -> None:
    """Each wall-clock check of `realtime` that broke, as its warning to `missed` (a recorder's)."""
    for check in realtime.checks:
        if not check.held:
            missed(realtime_warning(check))


def combined(runs: Iterable[Iterable[Check]]) -> list[Check]:
    """The checks of many runs (a sweep), counts summed by scope and row (`Check.row`), in the order first seen."""
    total: dict[tuple[str, str], Check] = {}
    broke: Counter[tuple[str, str]] = Counter()
    seen: Counter[tuple[str, str]] = Counter()
    for run in runs:
        for c in run:
            row = (c.scope, c.row)
            first = total.get(row)
            total[row] = c if first is None else replace(first, violations=first.violations + c.violations,
                                                         of=first.of + c.of,
                                                         assumed=first.violations_assumed + c.violations_assumed)
            seen[row] += 1
            broke[row] += not c.held
    return [replace(c, detail=f"broken in {broke[n]} of {seen[n]} runs") for n, c in total.items()]


def format_check(c: Check) -> str:
    """One check as a table line: verdict, violations / cases, the rule with its label, its numbers,
    and for a broken one how many of its violations came while every assumption held."""
    verdict = "skip" if c.skipped else "ok  " if c.held else "FAIL"
    line = f"  {verdict} {c.violations:>6} / {c.of:<6} {c.unit:<10} {c.name}: {c.detail}"
    return line if c.held else f"{line}; {c.assumption_note}"


def format_channel(s: RunSummary) -> str:
    """The channel against the paper's assumptions: held, or what broke them and from when."""
    if s.assumptions_held:
        return f"channel assumptions: held (no packet lost, every delay within gamma; loss {s.loss})"
    counts = ", ".join(f"mode {m.mode} lost {m.lost}, {m.delays_over_gamma} delays past gamma, "
                       f"{m.retransmissions} retransmissions" for m in s.modes)
    return f"channel assumptions BROKEN from t = {s.assumptions_broken_at:g} s (loss {s.loss}): {counts}"


def counted(n: int, noun: str) -> str:
    """'1 check', '3 checks': a count with its noun in the number it takes."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def format_verdict(all_checks: Iterable[Check], subject: str = "guarantees") -> list[str]:
    """'guarantees: all hold', or every broken check, one line each."""
    all_checks = list(all_checks)
    bad = [c for c in all_checks if not c.held]
    if not bad:
        return [f"{subject}: all hold ({counted(len(all_checks), 'check')})"]
    return [f"{subject} VIOLATED (violations / cases):", *map(format_check, bad)]


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, complex):
        return _fmt(v.real) if v.imag == 0 else f"{v.real:.6g}{v.imag:+.6g}i"
    if isinstance(v, float):
        return f"{v:.6g}" if math.isfinite(v) else str(v)
    return str(v)


def _labelled(m: ModeDesign) -> str:
    """', no-timing-stamp (stamp over H = 20 s)' for a kind whose numbers need their conditions beside them."""
    return f", {m.kind} ({m.label})" if m.label else ""


def _format_mode(m: ModeSummary, header: str) -> list[str]:
    if m.period is not None:
        return [
            f"mode {m.mode} (lambda {_fmt(m.eigenvalue)}): periodic, {m.g} bits every {m.period:g} s"
            f"{header} ({m.label}): R_s {m.R_s:.4g} bit/s (data-rate A/ln2 {m.data_rate.value:.4g})",
            f"  max |z| {m.max_abs_z:.5g} <= {m.z_bound:.5g}; {m.overflows} of {m.packets} samples "
            f"outside the quantizer range",
        ]
    sufficient, nec = m.sufficient_rate, m.necessary_rate
    rates = "" if sufficient is None else f"{sufficient.equation} {_fmt(sufficient.value)}"
    if nec is not None:
        rates += f"; necessary {nec.equation} {_fmt(nec.value)} ({'valid' if nec.valid else 'hypotheses fail'})"
    elif m.phase_bits:
        rates += f" (lambda = {m.phase_bits} phase bits)"
    rates += f"; data-rate {m.data_rate.equation} {m.data_rate.value:.4g}"
    return [
        f"mode {m.mode} (lambda {_fmt(m.eigenvalue)}){_labelled(m)}: M {m.M:.4g}, J {m.J:.6g}, g {m.g}{header} "
        f"(min/mean/max sent {m.g_min}/{m.g_mean:.3g}/{m.g_max})",
        f"  R_s {m.R_s:.4g} bit/s <= {m.R_s_bound_run:.4g} (integer g, {cite('uppertrig1234 x g')}); {rates}",
        f"  max |z| {m.max_abs_z:.5g} <= {m.z_bound:.5g}; max |z(t_c+)|/(rho0 J) "
        f"{m.max_post_ratio:.4g} ({m.post_over} of {m.receptions} above 1); "
        f"shortest inter-event {_fmt(m.min_inter_event)} s >= {m.inter_event_bound:.4g} s",
    ]


def format_summary(s: RunSummary) -> str:
    lines = [
        f"{s.scenario}: {s.ticks} ticks, {s.duration:g} s, dt {s.dt:g} s, seed {s.seed}, "
        f"gamma {s.gamma:g} s ({s.delay} delays), disturbance {s.disturbance} (M = {s.M:g}), scheme {s.scheme}",
        f"packets {s.packets} ({s.delivered} delivered), payload {s.payload_bits} bits, "
        f"R_s {s.R_s:.4g} bit/s, R_tr {s.R_tr:.4g} 1/s",
    ]
    header = f" + {s.header_bits} mode bit(s)" if s.header_bits else ""
    for m in s.modes:
        lines += _format_mode(m, header)
    lines.append("states: " + ", ".join(f"{x.name} max|.| {x.max_abs:.4g} final {x.final:.4g}" for x in s.states))
    lines.append(format_channel(s))
    lines += format_verdict(s.all_checks)
    for w in s.warnings:
        lines.append(f"warning: {w}")
    lines.append(f"digest {s.digest}")
    return "\n".join(lines)


def format_theory(t: TheoryReport) -> str:
    lines = [f"{t.scenario}: eigenvalues " + ", ".join(_fmt(e) for e in t.eigenvalues) + f"; scheme {t.scheme}"]
    for m in t.modes:
        lines.append(f"mode {m.mode} (lambda {_fmt(m.eigenvalue)}){_labelled(m)}, M {m.M:.4g} (true {m.M_true:.4g}), "
                     f"J {m.J:.6g} (> {m.J_floor:.6g}), rho0 {m.rho0:g}, b {m.b:g}, gamma {m.gamma:g}")
        for b in m.bounds:
            flag = "" if b.valid else "   [not valid: " + "; ".join(c.text for c in b.conditions if not c.holds) + "]"
            lines.append(f"  {b.name:<34} {_fmt(b.value):>12} {b.unit:<6} {b.equation}{flag}")
            if b.note:
                lines.append(f"  {'':<34} {'':>12} {'':<6} ({b.note})")
    if (d := t.disturbance_through_u) is not None:
        lines.append(f'disturbance through u (plant.fmu.w = "input"): |w_k| <= M = {d.M:g} on each input, so '
                     f"|(B w)_j| <= M sum_k |B_jk| = [{', '.join(f'{v:.4g}' for v in d.state_bound)}] on the state; "
                     "each mode's true M is max |(P^-1 B w)_i|")
    if t.network is not None:
        lines += format_network_theory(t.network)
    for w in t.warnings:
        lines.append(f"warning: {w}")
    return "\n".join(lines)
