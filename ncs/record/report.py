"""What a run and a scenario's theory look like to a person: summary dicts and their text form."""

from __future__ import annotations

import math
from typing import Any

from ncs.roles.monitor import ModeStats, Monitor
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
            theory.Bound("estimation error |z|, upper", "periodic |z|", periodic.error_bound(A, M, gamma, max(L_star, q.L0)), ""),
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
        "warnings": list(design.warnings),
    }


def _complex(z: complex) -> float | list[float]:
    return z.real if z.imag == 0 else [z.real, z.imag]


def _check(name: str, ok: bool, detail: str) -> dict[str, Any]:
    return {"name": name, "ok": ok, "detail": detail}


def _common(cm: ChannelMode, st: ModeStats, T: float, z_bound: float, bounds: dict[str, theory.Bound]) -> dict[str, Any]:
    """What every channel mode reports, whatever its scheme."""
    return {
        **_mode_header(cm),
        "packets": st.packets, "bits": st.bits, "R_s": st.bits / T, "R_tr": st.packets / T,
        "g_min": st.g_min, "g_mean": st.bits / st.packets if st.packets else 0.0, "g_max": st.g_max,
        "max_abs_z": st.max_abs_z, "z_bound": z_bound, "receptions": st.receptions,
        "max_delay": st.max_delay, "delay_ticks": dict(sorted(st.delay_ticks.items())),
        "theory": {k: b.to_dict() for k, b in bounds.items()},
    }


def _delay_check(cm: ChannelMode, st: ModeStats, label: str) -> dict[str, Any]:
    return _check(f"{label}: t_c - t_s <= gamma for every packet", st.max_delay <= cm.gamma * (1 + 1e-12),
                  f"longest {st.max_delay:.6g} s, gamma {cm.gamma:g} s")


def _periodic_mode(cm: ChannelMode, st: ModeStats, T: float, label: str) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    assert cm.quantizer is not None
    bounds = {b.equation: b for b in mode_theory(cm)}
    z_bound = bounds["periodic |z|"].value
    mode = {**_common(cm, st, T, z_bound, bounds), "overflows": st.overflows, "period": cm.quantizer.T}
    return mode, [
        _check(f"{label}: z(t_s) inside the quantizer range at every sample", st.overflows == 0,
               f"{st.overflows} of {st.packets} samples outside"),
        _check(f"{label}: |z| <= e^(A gamma) L + (M/A)(e^(A gamma) - 1)", st.max_abs_z <= z_bound,
               f"max |z| = {st.max_abs_z:.6g}, bound {z_bound:.6g} (at ticks)"),
        _delay_check(cm, st, label),
    ]


def _event_mode(cm: ChannelMode, st: ModeStats, T: float, label: str) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    bounds = {b.equation: b for b in mode_theory(cm)}
    z_bound = bounds["upponz"].value
    tau = bounds["le:mine"].value
    R_s = st.bits / T
    g_sent = st.g_max or cm.g
    # over a finite run N packets span N - 1 inter-event times, so N <= 1 + T/tau
    finite = g_sent * (1 / tau + 1 / T)
    bound_run = theory.sufficient_rate_integer(cm.A, cm.J, cm.M, cm.rho0, g_sent).value
    mode = {
        **_common(cm, st, T, z_bound, bounds),
        "max_post_ratio": st.max_post_ratio, "post_over": st.post_over,
        "min_inter_event": st.min_inter_event if st.packets > 1 else None, "inter_event_bound": tau,
        "R_s_bound_run": bound_run, "R_s_bound_finite": finite,
    }
    return mode, [
        _check(f"{label}: |z| <= J e^(A gamma) + (M/A)(e^(A gamma) - 1) (Lemma lem:uperboundz)",
               st.max_abs_z <= z_bound, f"max |z| = {st.max_abs_z:.6g}, bound {z_bound:.6g} (at ticks)"),
        _check(f"{label}: |z(t_c+)| <= rho0 J at every reception (eq:jump-upp-suffpart)", st.post_over == 0,
               f"{st.post_over} of {st.receptions} above, largest ratio {st.max_post_ratio:.4g}"),
        _check(f"{label}: inter-event time >= Lemma le:mine", st.min_inter_event >= tau * (1 - 1e-9),
               f"shortest {st.min_inter_event:.6g} s, bound {tau:.6g} s"),
        _delay_check(cm, st, label),
        _check(f"{label}: R_s <= the bound the run obeys", R_s <= finite,
               f"R_s = {R_s:.4g} bit/s; g/tau = {bound_run:.4g}, over T = {T:g} s: {finite:.4g}"),
    ]


def run_summary(design: Design, monitor: Monitor) -> dict[str, Any]:
    sc = design.scenario
    T = monitor.ticks * sc.dt
    modes, checks = [], []
    for cm, st in zip(design.channel_modes, monitor.stats):
        describe = _periodic_mode if cm.quantizer is not None else _event_mode
        mode, mode_checks = describe(cm, st, T, f"mode {cm.mode.index + 1}")
        modes.append(mode)
        checks += mode_checks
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
        "checks": checks,
        "ok": all(c["ok"] for c in checks),
        "digest": monitor.digest,
        "warnings": list(design.warnings),
    }


def broken_guarantees(summary: dict[str, Any], checks: list[dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """The failed ones of `checks` (default: the summary's), and the plant if a state left the finite
    numbers (a NaN state can hide from the |z| checks: NaN compares false). Empty: all held."""
    broken = [c for c in (summary["checks"] if checks is None else checks) if not c["ok"]]
    lost = [x["name"] for x in summary["states"] if not (math.isfinite(x["max_abs"]) and math.isfinite(x["final"]))]
    if lost:
        broken.append(_check("plant: |x| < inf (the state diverged)", False, f"{', '.join(lost)} not finite"))
    return broken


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
    bad = broken_guarantees(s)
    lines.append("guarantees: all hold" if not bad else
                 "guarantees VIOLATED:\n" + "\n".join(f"  {c['name']}: {c['detail']}" for c in bad))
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
    for w in t["warnings"]:
        lines.append(f"warning: {w}")
    return "\n".join(lines)
