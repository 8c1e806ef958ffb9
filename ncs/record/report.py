"""What a run and a scenario's theory look like to a person: summary dicts and their text form.

`checks` is the one list of the guarantees a run is held to, each with the monitor's counts;
every command that runs or replays a run prints it and exits on it (`broken_guarantees`).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable
from dataclasses import asdict, dataclass, replace
from typing import Any

from ncs.roles.monitor import Limits, ModeStats, Monitor
from ncs.scheme import periodic, theory
from ncs.scheme.design import ChannelMode, Design


def mode_theory(cm: ChannelMode) -> list[theory.Bound]:
    """Every bound of the paper for one channel mode, with its validity."""
    A, J, M, rho0, b, gamma = cm.A, cm.J, cm.M, cm.rho0, cm.b, cm.gamma
    if cm.quantizer is not None:
        q = cm.quantizer
        L_star = periodic.stationary_range(A, M, q.T, q.R)
        return [
            theory.Bound("stationary range L*", "periodic L*", L_star, ""),
            theory.Bound("estimation error |z|, upper", "periodic |z|", periodic.worst_error(q, gamma), ""),
            theory.Bound("rate R/T", "periodic R/T", q.R / q.T, "bit/s",
                         (theory.Condition("R/T > A/ln 2 (e^(AT) < 2^R)", math.exp(A * q.T) < 2**q.R),)),
            theory.data_rate_real(A),
        ]
    if cm.is_complex:  # Section V: Remark akhar12 carries the triggering bounds over with Re(A)
        zeta = theory.zeta_for(cm.omega, b, gamma, cm.g, cm.phase_bits)
        g_bar = theory.packet_size_complex(A, J, M, rho0, b, gamma, cm.phase_bits, zeta)
        return [
            theory.inter_event_lower(A, J, M, rho0),
            theory.trigger_rate_upper(A, J, M, rho0),
            g_bar,
            theory.packet_size_complex_integer(A, cm.omega, J, M, rho0, b, gamma, cm.phase_bits),
            theory.sufficient_rate_complex(A, J, M, rho0, g_bar.value),
            theory.sufficient_rate_integer(A, J, M, rho0, cm.g),
            theory.error_bound(A, J, M, gamma),
            theory.data_rate_complex(A),
        ]
    return [
        theory.inter_event_lower(A, J, M, rho0),
        theory.trigger_rate_upper(A, J, M, rho0),
        theory.packet_size_real(A, J, M, rho0, b, gamma),
        theory.packet_size_integer(A, J, M, rho0, b, gamma),
        theory.sufficient_rate(A, J, M, rho0, b, gamma),
        theory.sufficient_rate_integer(A, J, M, rho0, cm.g),
        theory.error_bound(A, J, M, gamma),
        theory.necessary_packet_size(A, J, M, gamma),
        theory.necessary_trigger_rate(A, J, M, gamma),
        theory.necessary_rate(A, J, M, gamma),
        theory.necessary_rate_any_policy(A, J, M, gamma),
        theory.data_rate_real(A),
    ]


def _mode_header(cm: ChannelMode) -> dict[str, Any]:
    return {"slot": cm.slot, "mode": cm.mode.index + 1, "eigenvalue": _complex(cm.eigenvalue), "M": cm.M,
            "M_true": cm.M_true, "phase_bits": cm.phase_bits,
            "J": cm.J, "J_floor": cm.J_floor, "g": cm.g, "g_paper": cm.g_paper, "rho0": cm.rho0, "b": cm.b,
            "gamma": cm.gamma}


def theory_report(design: Design) -> dict[str, Any]:
    sc = design.scenario
    return {
        "scenario": sc.name,
        "eigenvalues": [_complex(m.eigenvalue) for m in design.modal.modes],
        "modes": [{**_mode_header(cm), "bounds": [b.to_dict() for b in mode_theory(cm)]}
                  for cm in design.channel_modes],
        **({"disturbance_through_u": input_disturbance_bound(design)} if sc.plant.w_through_u else {}),
        "warnings": list(design.warnings),
    }


def input_disturbance_bound(design: Design) -> dict[str, Any]:
    """plant.fmu.w = "input": w enters with u, |w_k| <= M, so the state sees B w with
    |(B w)_j| <= M sum_k |B_jk| (each mode's M_true is the exact max of |(P^-1 B w)_i|)."""
    M = design.scenario.plant.disturbance.bound
    return {"M": M, "state_bound": [M * sum(abs(b) for b in row) for row in design.B]}


def _complex(z: complex) -> float | list[float]:
    return z.real if z.imag == 0 else [z.real, z.imag]


@dataclass(frozen=True)
class Check:
    """One guarantee held against a run: how many of its cases broke it, out of how many.

    `scope` is what it is about ("mode 1", "plant", "real time"), `rule` what must hold, in the
    paper's symbols, `equation` the paper's label for it ("" for a rule of ncs's own, such as the
    periodic baseline's), `of` how many cases were counted, in `unit`s. Held when no case broke it."""

    scope: str
    rule: str
    equation: str
    violations: int
    of: int
    unit: str
    detail: str

    @property
    def ok(self) -> bool:
        return self.violations == 0

    @property
    def name(self) -> str:
        """The same in `ncs sim`, `ncs up` and `ncs analyze`: 'mode 1: |z(t_c+)| <= rho0 J (eq:jump-upp-suffpart)'."""
        return f"{self.scope}: {self.rule}" + (f" ({_cite(self.equation)})" if self.equation else "")

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "ok": self.ok, **asdict(self)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Check:
        return cls(d["scope"], d["rule"], d["equation"], int(d["violations"]), int(d["of"]), d["unit"], d["detail"])


def _cite(label: str) -> str:
    """A label as the paper cites it: 'Lemma le:mine', 'eq:jump-upp-suffpart', 'eq. gammma'."""
    if label.startswith(("lem:", "le:")):
        return f"Lemma {label}"
    return label if label.startswith("eq:") else f"eq. {label}"


def _rate_bounds(cm: ChannelMode, st: ModeStats, lim: Limits, T: float) -> tuple[float, float]:
    """(the rate bound the run obeys, the same over a run of length T): eq. uppertrig1234 x the
    largest g sent, and g (1/tau + 1/T), since N packets span N - 1 inter-event times."""
    g_sent = st.g_max or cm.g
    return (theory.sufficient_rate_integer(cm.A, cm.J, cm.M, cm.rho0, g_sent).value,
            g_sent * (1 / lim.inter_event + 1 / T))


def checks(design: Design, monitor: Monitor) -> list[Check]:
    """Every guarantee a run is held to, with the monitor's counts: per channel mode (the
    trigger's bounds, or the periodic baseline's ranges), then the plant's state. The one list
    `ncs sim`, `ncs up`, `ncs analyze` and `ncs sweep` print and exit on."""
    T = monitor.ticks * design.dt
    out: list[Check] = []
    for cm, st, lim in zip(design.channel_modes, monitor.stats, monitor.limits):
        scope = f"mode {cm.mode.index + 1}"
        delay = Check(scope, "t_c - t_s <= gamma", "gammma", st.late, st.delivered, "packets",
                      f"longest {st.max_delay:.6g} s, gamma {cm.gamma:g} s")
        if cm.quantizer is not None:
            out += [
                Check(scope, "z(t_s) inside the quantizer range", "", st.overflows, st.packets, "samples",
                      f"{st.overflows} outside"),
                Check(scope, "|z| <= e^(A gamma) L + (M/A)(e^(A gamma) - 1)", "", st.z_over, monitor.ticks, "ticks",
                      f"max |z| {st.max_abs_z:.6g}, bound {lim.z:.6g}"),
                delay,
            ]
            continue
        R_s = st.bits / T
        bound_run, finite = _rate_bounds(cm, st, lim, T)
        min_gap = f"{st.min_inter_event:.6g}" if st.intervals else "-"
        out += [
            Check(scope, "|z| <= J e^(A gamma) + (M/A)(e^(A gamma) - 1)", "lem:uperboundz", st.z_over, monitor.ticks,
                  "ticks", f"max |z| {st.max_abs_z:.6g}, bound {lim.z:.6g}"),
            Check(scope, "|z(t_c+)| <= rho0 J", "eq:jump-upp-HD" if cm.is_complex else "eq:jump-upp-suffpart",
                  st.post_over, st.receptions, "receptions", f"largest |z(t_c+)|/(rho0 J) {st.max_post_ratio:.4g}"),
            Check(scope, "inter-event time >= tau", "le:mine", st.short_intervals, st.intervals, "intervals",
                  f"shortest {min_gap} s, tau {lim.inter_event:.6g} s"),
            delay,
            Check(scope, "R_s <= g (1/tau + 1/T)", "uppertrig1234", int(R_s > finite), 1, "run",
                  f"R_s {R_s:.4g} bit/s; g/tau {bound_run:.4g}, over T = {T:g} s: {finite:.4g} bit/s"),
        ]
    out.append(_divergence(design, monitor))
    return out


def _divergence(design: Design, monitor: Monitor) -> Check:
    """The plant has diverged when a state leaves the bound its design implies (or plant.state_bound)
    or stops being finite; a NaN state can hide from the |z| checks (NaN compares false), never from this one."""
    bound, gone = monitor.state_bound.describe(), monitor.diverged
    if gone is None:
        detail = f"largest |x| {max(monitor.max_abs_x, default=0.0):.6g}, {bound}"
    else:
        detail = (f"diverged at tick {gone.tick} (t = {gone.tick * design.dt:g} s): "
                  f"{design.scenario.plant.names[gone.state]} = {gone.value:.6g}, beyond {bound} = {gone.bound:.6g}")
    return Check("plant", "every state finite and within the state bound (not diverged)", "", monitor.diverged_ticks,
                 monitor.ticks, "ticks", detail)


def _common(cm: ChannelMode, st: ModeStats, T: float, lim: Limits, bounds: dict[str, theory.Bound]) -> dict[str, Any]:
    """What every channel mode reports, whatever its scheme."""
    return {
        **_mode_header(cm),
        "packets": st.packets, "bits": st.bits, "R_s": st.bits / T, "R_tr": st.packets / T,
        "g_min": st.g_min, "g_mean": st.bits / st.packets if st.packets else 0.0, "g_max": st.g_max,
        "max_abs_z": st.max_abs_z, "z_bound": lim.z, "receptions": st.receptions,
        "max_delay": st.max_delay, "delay_ticks": dict(sorted(st.delay_ticks.items())),
        "theory": {k: b.to_dict() for k, b in bounds.items()},
    }


def _mode(cm: ChannelMode, st: ModeStats, lim: Limits, T: float) -> dict[str, Any]:
    """One channel mode's figures in the summary (its checks are in `checks`)."""
    common = _common(cm, st, T, lim, {b.equation: b for b in mode_theory(cm)})
    if cm.quantizer is not None:
        return {**common, "overflows": st.overflows, "period": cm.quantizer.T}
    bound_run, finite = _rate_bounds(cm, st, lim, T)
    return {
        **common,
        "max_post_ratio": st.max_post_ratio, "post_over": st.post_over,
        "min_inter_event": st.min_inter_event if st.packets > 1 else None, "inter_event_bound": lim.inter_event,
        "R_s_bound_run": bound_run, "R_s_bound_finite": finite,
    }


def run_summary(design: Design, monitor: Monitor) -> dict[str, Any]:
    sc = design.scenario
    T = monitor.ticks * sc.dt
    modes = [_mode(cm, st, lim, T) for cm, st, lim in zip(design.channel_modes, monitor.stats, monitor.limits)]
    held = checks(design, monitor)
    bits = sum(st.bits for st in monitor.stats)
    packets = sum(st.packets for st in monitor.stats)
    names = sc.plant.names
    return {
        "scenario": sc.name, "seed": sc.seed, "ticks": monitor.ticks, "duration": T, "dt": sc.dt,
        "gamma": sc.channel.gamma, "delay": sc.channel.delay, "disturbance": sc.plant.disturbance.kind,
        "M": sc.plant.disturbance.bound, "localize": sc.scheme.localize,
        "packets": packets, "delivered": monitor.delivered, "payload_bits": bits, "header_bits": design.header_bits,
        "R_s": bits / T, "R_tr": packets / T,
        "modes": modes,
        "states": [{"name": n, "max_abs": m, "final": f} for n, m, f in zip(names, monitor.max_abs_x, monitor.final_x)],
        "checks": [c.to_dict() for c in held],
        "ok": all(c.ok for c in held),
        "digest": monitor.digest,
        "warnings": list(design.warnings),
    }


def add_realtime(summary: dict[str, Any], figures: dict[str, Any], wall_clock: list[Check]) -> None:
    """A real-time run's wall-clock figures and checks, beside (not among) the run's checks: they
    are not reproducible, so `checks` stays what `ncs sim` and `ncs analyze` give for the run."""
    summary["realtime"] = {**figures, "checks": [c.to_dict() for c in wall_clock]}
    summary["ok"] = not broken_guarantees(summary)


def summary_checks(summary: dict[str, Any]) -> list[Check]:
    """Every check of a summary: the run's, then a real-time run's wall-clock ones."""
    realtime = summary.get("realtime") or {}
    return [Check.from_dict(c) for c in (*summary["checks"], *realtime.get("checks", ()))]


def broken_guarantees(summary: dict[str, Any]) -> list[Check]:
    """The checks of `summary` that broke; empty when every guarantee held."""
    return [c for c in summary_checks(summary) if not c.ok]


def combined(runs: Iterable[Iterable[Check]]) -> list[Check]:
    """The checks of many runs (a sweep), counts summed by name, in the order first seen."""
    total: dict[str, Check] = {}
    broke: Counter[str] = Counter()
    seen: Counter[str] = Counter()
    for run in runs:
        for c in run:
            first = total.get(c.name)
            total[c.name] = c if first is None else replace(first, violations=first.violations + c.violations,
                                                            of=first.of + c.of)
            seen[c.name] += 1
            broke[c.name] += not c.ok
    return [replace(c, detail=f"broken in {broke[n]} of {seen[n]} runs") for n, c in total.items()]


def format_check(c: Check) -> str:
    """One check as a table line: verdict, violations / cases, the rule with its label, its numbers."""
    return f"  {'ok  ' if c.ok else 'FAIL'} {c.violations:>6} / {c.of:<6} {c.unit:<10} {c.name}: {c.detail}"


def format_verdict(all_checks: list[Check], subject: str = "guarantees") -> list[str]:
    """'guarantees: all hold', or every broken check, one line each."""
    bad = [c for c in all_checks if not c.ok]
    if not bad:
        return [f"{subject}: all hold ({len(all_checks)} checks)"]
    return [f"{subject} VIOLATED (violations / cases):", *map(format_check, bad)]


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, list):
        return f"{v[0]:.6g}{v[1]:+.6g}i"
    if isinstance(v, float):
        return f"{v:.6g}" if math.isfinite(v) else str(v)
    return str(v)


def format_summary(s: dict[str, Any]) -> str:
    lines = [
        f"{s['scenario']}: {s['ticks']} ticks, {s['duration']:g} s, dt {s['dt']:g} s, seed {s['seed']}, "
        f"gamma {s['gamma']:g} s ({s['delay']} delays), disturbance {s['disturbance']} (M = {s['M']:g})",
        f"packets {s['packets']} ({s['delivered']} delivered), payload {s['payload_bits']} bits, "
        f"R_s {s['R_s']:.4g} bit/s, R_tr {s['R_tr']:.4g} 1/s",
    ]
    header = f" + {s['header_bits']} mode bit(s)" if s["header_bits"] else ""
    for m in s["modes"]:
        th = m["theory"]
        if "period" in m:
            lines += [
                f"mode {m['mode']} (lambda {_fmt(m['eigenvalue'])}): periodic, {m['g']} bits every {m['period']:g} s"
                f"{header}: R_s {m['R_s']:.4g} bit/s (data-rate A/ln2 {th['A/ln2']['value']:.4g})",
                f"  max |z| {m['max_abs_z']:.5g} <= {m['z_bound']:.5g}; {m['overflows']} of {m['packets']} samples "
                f"outside the quantizer range",
            ]
            continue
        if "necessT" in th:
            nec = th["necessT"]
            rates = (f"eq. inftranrate {th['inftranrate']['value']:.4g}; necessary eq. necessT {_fmt(nec['value'])} "
                     f"({'valid' if nec['valid'] else 'hypotheses fail'}); data-rate A/ln2 {th['A/ln2']['value']:.4g}")
        else:
            rates = (f"eq. inftranratecomplex {_fmt(th['inftranratecomplex']['value'])} (lambda = {m['phase_bits']} "
                     f"phase bits); data-rate 2 Re(A)/ln2 {th['2ReA/ln2']['value']:.4g}")
        lines += [
            f"mode {m['mode']} (lambda {_fmt(m['eigenvalue'])}): M {m['M']:.4g}, J {m['J']:.6g}, g {m['g']}{header} "
            f"(min/mean/max sent {m['g_min']}/{m['g_mean']:.3g}/{m['g_max']})",
            f"  R_s {m['R_s']:.4g} bit/s <= {m['R_s_bound_run']:.4g} (integer g, eq. uppertrig1234 x g); {rates}",
            f"  max |z| {m['max_abs_z']:.5g} <= {m['z_bound']:.5g}; max |z(t_c+)|/(rho0 J) "
            f"{m['max_post_ratio']:.4g} ({m['post_over']} of {m['receptions']} above 1); "
            f"shortest inter-event {_fmt(m['min_inter_event'])} s >= {m['inter_event_bound']:.4g} s",
        ]
    lines.append("states: " + ", ".join(f"{x['name']} max|.| {x['max_abs']:.4g} final {x['final']:.4g}"
                                        for x in s["states"]))
    lines += format_verdict(summary_checks(s))
    for w in s["warnings"]:
        lines.append(f"warning: {w}")
    lines.append(f"digest {s['digest']}")
    return "\n".join(lines)


def format_theory(t: dict[str, Any]) -> str:
    lines = [f"{t['scenario']}: eigenvalues " + ", ".join(_fmt(e) for e in t["eigenvalues"])]
    for m in t["modes"]:
        lines.append(f"mode {m['mode']} (lambda {_fmt(m['eigenvalue'])}), M {m['M']:.4g} (true {m['M_true']:.4g}), "
                     f"J {m['J']:.6g} (> {m['J_floor']:.6g}), rho0 {m['rho0']:g}, b {m['b']:g}, gamma {m['gamma']:g}")
        for b in m["bounds"]:
            flag = "" if b["valid"] else "   [not valid: " + "; ".join(
                c["text"] for c in b["conditions"] if not c["holds"]) + "]"
            lines.append(f"  {b['name']:<34} {_fmt(b['value']):>12} {b['unit']:<6} eq. {b['equation']}{flag}")
            if b.get("note"):
                lines.append(f"  {'':<34} {'':>12} {'':<6} ({b['note']})")
    if "disturbance_through_u" in t:
        d = t["disturbance_through_u"]
        lines.append(f'disturbance through u (plant.fmu.w = "input"): |w_k| <= M = {d["M"]:g} on each input, so '
                     f"|(B w)_j| <= M sum_k |B_jk| = [{', '.join(f'{v:.4g}' for v in d['state_bound'])}] on the state; "
                     "each mode's true M is max |(P^-1 B w)_i|")
    for w in t["warnings"]:
        lines.append(f"warning: {w}")
    return "\n".join(lines)
