"""A run's result as typed values: `RunSummary`, its `ModeSummary`s and `Check`s.

Every reader (the text output, a sweep's rows, baseline, figures, stress, plots, analysis, the
Python API) reads attributes; the summary becomes JSON only where it leaves the process — the
recorder node's summary to the launcher, `ncs up` to a sweep's worker, `--json` for a person —
and `from_dict` reads that JSON back into the same values (`inf` and `nan` back as floats).
"""

from __future__ import annotations

import html
import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import TYPE_CHECKING, Any, Self

from ncs.network.base import DelayBound
from ncs.paper import cite
from ncs.scenario import GilbertLoss
from ncs.scheme.mode_kinds import KINDS
from ncs.scheme.theory import Bound, Condition
from ncs.verdict.guarantees import Guarantee

if TYPE_CHECKING:
    import pandas


@dataclass(frozen=True, kw_only=True)
class Check:
    """One guarantee held against a run: how many of its cases broke it, out of how many.

    `scope` is what it is about ("mode 1", "plant", "real time"), `rule` what must hold, in the
    paper's symbols, `equation` where the paper states it, as the compiled paper numbers it ('eq. (3)',
    'Lemma 1'; given as the paper's LaTeX label, it is numbered here), or "" for a rule of ncs's own
    (such as the periodic baseline's), `of` how many cases were counted, in `unit`s. Held when no
    case broke it.
    `assumed` of the violations came while every assumption of the paper about the channel still
    held (no packet lost, every delay within gamma); the rest only after one broke."""

    scope: str
    rule: str
    equation: str
    violations: int
    of: int
    unit: str
    detail: str
    skipped: str = ""  # why the run is not held to it (its hypotheses do not hold): held, with no case counted
    assumed: int | None = None  # of the violations, those while every channel assumption held; None: all of them
    key: str = ""  # its row of the guarantee table (Guarantee.key); "" in a check an older ncs wrote

    def __post_init__(self) -> None:
        object.__setattr__(self, "equation", cite(self.equation))

    @property
    def violations_assumed(self) -> int:
        """The violations that came while every assumption about the channel held."""
        return self.violations if self.assumed is None else self.assumed

    @classmethod
    def of_guarantee(cls, g: Guarantee, kind: str, scope: str, violations: int, of: int, detail: str,
                     skipped: str = "", assumed: int | None = None) -> Check:
        """The check of guarantee `g` for a mode of `kind` (the label it cites), about `scope`: its
        `violations` of `of` cases, its `detail`, why it was `skipped` ("" if not), and of the
        violations those `assumed` (None: every violation came with the assumptions holding)."""
        return cls(scope=scope, rule=g.rule, equation=g.citation(kind), violations=violations, of=of, unit=g.unit,
                   detail=detail, skipped=skipped, assumed=assumed, key=g.key)

    @property
    def row(self) -> str:
        """The row of the table it holds: its `key` (its rule and label, for a check an older ncs wrote)."""
        return self.key or f"{self.rule} ({self.equation})"

    @property
    def held(self) -> bool:
        """No case broke it."""
        return self.violations == 0

    @property
    def assumption_note(self) -> str:
        """Whether a broken check broke with the paper's assumptions about the channel holding."""
        assumed = self.violations_assumed
        if assumed == self.violations:
            return "with every assumption holding"
        if assumed == 0:
            return "only after an assumption broke"
        return f"{assumed} with every assumption holding, the rest after one broke"

    @property
    def name(self) -> str:
        """The same in `ncs sim`, `ncs up` and `ncs analyze`: 'mode 1: |z(t_c+)| <= rho0 J (eq. (14))'."""
        return f"{self.scope}: {self.rule}" + (f" ({self.equation})" if self.equation else "")

    def to_dict(self) -> dict[str, Any]:
        """As JSON holds it: its fields, its `name` and `ok`."""
        return {"name": self.name, "ok": self.held, **asdict(self)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Check:
        """`to_dict`'s output `d` read back."""
        return cls(scope=d["scope"], rule=d["rule"], equation=d["equation"], violations=int(d["violations"]),
                   of=int(d["of"]), unit=d["unit"], detail=d["detail"], skipped=d.get("skipped", ""),
                   assumed=d.get("assumed"), key=d.get("key", ""))


def broken_while_assumed(checks: Iterable[Check]) -> list[Check]:
    """The checks with a violation that came while every assumption about the channel held (no packet
    lost, every delay within gamma): the paper's guarantees failing on their own terms. The one rule
    a run, a sweep or a comparison exits VIOLATED by (ncs.cli.errors.finish): a violation that came only
    after the channel broke an assumption is what a study of a lossy or late channel sets out to see."""
    return [c for c in checks if not c.held and c.violations_assumed]


def bound_from_dict(d: Mapping[str, Any]) -> Bound:
    """`Bound.to_dict` read back: a non-finite value was written as its name ("inf")."""
    return Bound(name=d["name"], equation=d["equation"], value=float(d["value"]), unit=d["unit"],
                 conditions=tuple(Condition(c["text"], c["holds"]) for c in d["conditions"]), note=d.get("note", ""))


def find_bound(bounds: Iterable[Bound], key: str, where: str) -> Bound:
    """The bound of `bounds` whose name, or equation, is `key` (the paper's label "inftranrate" or its
    number "eq. (21)"); a KeyError naming the bounds there are (and `where`, the mode they belong to)
    for a key none has."""
    bounds, equation = tuple(bounds), cite(key)
    found = next((b for b in bounds if key == b.name or equation == b.equation), None)
    if found is None:
        there = ", ".join(f"{b.name!r} ({b.equation})" for b in bounds)
        raise KeyError(f"{where} has no bound {equation if equation != key else repr(key)}; it has {there}")
    return found


def complex_to_json(z: complex) -> float | list[float]:
    return z.real if z.imag == 0 else [z.real, z.imag]


def _complex_from_json(v: float | list[float]) -> complex:
    return complex(v[0], v[1]) if isinstance(v, list) else complex(v, 0.0)


_EVENT_ONLY = ("max_post_ratio", "post_over", "min_inter_event", "inter_event_bound")
_PERIODIC_ONLY = ("overflows", "period")


@dataclass(frozen=True, kw_only=True)
class ModeDesign:
    """A channel mode's design (ncs.scheme.mode_kinds), as a run's summary and the theory report give it."""

    slot: int
    mode: int  # the mode's number, 1-based, among all the plant's modes
    kind: str  # "real", "complex", "periodic", "no-timing", or a user's (ncs.scheme.mode_kinds.KINDS)
    eigenvalue: complex
    M: float
    M_true: float
    phase_bits: int
    J: float
    J_floor: float
    g: int
    g_paper: int
    rho0: float
    b: float
    gamma: float
    label: str = ""  # what a reader must know beside the kind to read its numbers (ChannelMode.label)


@dataclass(frozen=True, kw_only=True)
class ModeTheory(ModeDesign):
    """One channel mode's design and every bound of the paper for it, as `ncs theory` prints them."""

    bounds: tuple[Bound, ...]

    def bound(self, key: str) -> Bound:
        """The bound named `key` ("sufficient R_s (real g)") or of the paper's label `key` ("inftranrate")."""
        return find_bound(self.bounds, key, f"mode {self.mode} ({self.kind})")

    def to_dict(self) -> dict[str, Any]:
        """As `ncs theory --json` prints it (the kind left out, every bound's to_dict)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("kind", "bounds")}
        return {**out, "eigenvalue": complex_to_json(self.eigenvalue), "bounds": [b.to_dict() for b in self.bounds]}


@dataclass(frozen=True, kw_only=True)
class InputDisturbance:
    """plant.fmu.w = "input": |w_k| <= M on each input, so |(B w)_j| <= state_bound[j] on the state."""

    M: float
    state_bound: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"M": self.M, "state_bound": list(self.state_bound)}


@dataclass(frozen=True, kw_only=True)
class NetworkTheory:
    """A shared network's delay bound at the scenario's design, and the gamma fixed point (docs/network.md)."""

    kind: str
    loops: int
    capacity: float
    dt: float
    gamma: float  # the scenario's channel.gamma
    D: int  # its max_delay_ticks: a delivery within gamma is at most D ticks after it left
    bounds: tuple[DelayBound, ...]  # every flow's, loop by loop and mode by mode, at gamma
    fixed_point: float | None  # the smallest gamma whose design's bound is within it; None: none
    fixed_point_D: int | None
    fixed_point_bound: DelayBound | None  # the largest bound at the fixed point
    why: str = ""  # why there is no fixed point

    @property
    def worst(self) -> DelayBound:
        return max(self.bounds, key=lambda b: b.seconds)

    @property
    def covered(self) -> bool:
        """Whether every flow's bound, in ticks, is within the scenario's gamma: d(bound) <= D."""
        return all((t := b.ticks(self.dt)) is not None and t <= self.D for b in self.bounds)

    def to_dict(self) -> dict[str, Any]:
        point: dict[str, Any] = {"gamma": self.fixed_point, "D": self.fixed_point_D}
        if self.fixed_point_bound is not None:
            point["bound"] = self.fixed_point_bound.to_dict()
        if self.why:
            point["why"] = self.why
        return {"kind": self.kind, "loops": self.loops, "capacity": self.capacity, "gamma": self.gamma, "D": self.D,
                "delay_bound": self.worst.seconds, "covered": self.covered,
                "bounds": [b.to_dict() for b in self.bounds], "fixed_point": point}


@dataclass(frozen=True, kw_only=True)
class TheoryReport:
    """`ncs.theory`'s result, what `ncs theory` prints: the scenario's name, the plant's eigenvalues,
    each channel mode's design with every bound of the paper for it (`modes[i].bounds`, or
    `modes[i].bound(label)`), the design's warnings, and where the disturbance enters with u its
    bound on the state (`disturbance_through_u`)."""

    scenario: str
    eigenvalues: tuple[complex, ...]  # every mode's, the channel's or not
    modes: tuple[ModeTheory, ...]  # the channel modes'
    warnings: tuple[str, ...]
    disturbance_through_u: InputDisturbance | None = None  # only where w enters with u
    network: NetworkTheory | None = None  # only with a shared [network]
    scheme: str = "timing"  # the scheme's own name (RunSummary.scheme)

    def to_pandas(self) -> pandas.DataFrame:
        """A row per (channel mode, bound): mode, kind, eigenvalue (its real and imaginary parts),
        J, g, rho0, gamma, the bound's name, its paper label, value, unit and whether it is valid."""
        from ncs.verdict import display

        return display.pandas_module().DataFrame([
            {"mode": m.mode, "kind": m.kind, "eigenvalue_re": m.eigenvalue.real, "eigenvalue_im": m.eigenvalue.imag,
             "J": m.J, "g": m.g, "rho0": m.rho0, "gamma": m.gamma, "bound": b.name, "equation": b.equation,
             "value": b.value, "unit": b.unit, "valid": b.valid} for m in self.modes for b in m.bounds])

    def __repr__(self) -> str:
        kinds = ", ".join(f"mode {m.mode} {m.kind}" for m in self.modes)
        invalid = sum(not b.valid for m in self.modes for b in m.bounds)
        bounds = sum(len(m.bounds) for m in self.modes)
        return (f"<ncs.TheoryReport {self.scenario}, scheme {self.scheme}: {kinds}; {bounds} bounds, "
                f"{invalid} with hypotheses failing, {len(self.warnings)} warnings>")

    def _repr_html_(self) -> str:
        from ncs.verdict import display

        parts = [display.table(("mode", "kind", "eigenvalue", "M", "J", "g", "rho0", "gamma"),
                               [(m.mode, m.kind, display.number(m.eigenvalue), display.number(m.M), display.number(m.J, 6), m.g,
                                 m.rho0, m.gamma) for m in self.modes]),
                 display.table(("mode", "bound", "value", "unit", "paper", "valid"),
                               [(m.mode, b.name, display.number(b.value), b.unit, b.equation,
                                 "yes" if b.valid else "no: " + "; ".join(c.text for c in b.conditions if not c.holds))
                                for m in self.modes for b in m.bounds])]
        parts += [f"<div>warning: {html.escape(w)}</div>" for w in self.warnings]
        return display.card(repr(self)[1:-1], parts)

    def to_dict(self) -> dict[str, Any]:
        """The report as `ncs theory --json` prints it."""
        through_u = {} if self.disturbance_through_u is None else {"disturbance_through_u": self.disturbance_through_u.to_dict()}
        network = {} if self.network is None else {"network": self.network.to_dict()}
        return {"scenario": self.scenario, "scheme": self.scheme, "eigenvalues": [complex_to_json(e) for e in self.eigenvalues],
                "modes": [m.to_dict() for m in self.modes], **through_u, **network, "warnings": list(self.warnings)}


@dataclass(frozen=True, kw_only=True)
class ModeSummary(ModeDesign):
    """One channel mode's figures over a run (its checks are the run's `checks`). The fields of
    the other kind are None: `period` and `overflows` are the periodic baseline's, the post-jump
    ratio, inter-event time and rate bounds the event-triggered modes'."""

    packets: int
    bits: int
    R_s: float
    R_tr: float
    g_min: int
    g_mean: float
    g_max: int
    max_abs_z: float
    z_bound: float
    receptions: int
    max_delay: float
    delay_ticks: Mapping[int, int]  # histogram of t_c - sent tick, in ticks
    theory: Mapping[str, Bound]  # by equation, as the paper numbers it ('eq. (21)'): Bound.equation
    # the channel past the paper's assumptions (ncs.network.delay, ncs.network.loss, ncs.scheme.acks)
    lost: int = 0  # packets the channel lost
    delays_over_gamma: int = 0  # packets delivered later than the longest delay within gamma
    retransmissions: int = 0  # packets sent at the tick the previous one was given up at
    overflows: int | None = None
    period: float | None = None
    max_post_ratio: float | None = None
    post_over: int | None = None
    min_inter_event: float | None = None  # None with fewer than two packets
    inter_event_bound: float | None = None
    R_s_bound_run: float | None = None
    R_s_bound_finite: float | None = None
    # the equations, among `theory`'s keys (as the paper numbers them), of (the sufficient rate, the
    # necessary rate, the data-rate theorem's rate) of its kind (ChannelMode.rate_labels, cited), so
    # that a summary read where the kind's code is not imported (a user's scheme) still knows them;
    # None in a summary an older ncs wrote
    rate_labels: tuple[str | None, str | None, str] | None = None

    def bound(self, key: str) -> Bound:
        """The bound of the mode's theory named `key` ("necessary R_s") or of the paper's label `key` ("necessT")."""
        return find_bound(self.theory.values(), key, f"mode {self.mode} ({self.kind})")

    def rate_bound(self, which: int) -> Bound | None:
        """The kind's rate bound number `which` (0 sufficient, 1 necessary, 2 data rate); None where it has none."""
        label = self.rates[which]
        return None if label is None else self.theory[cite(label)]

    @property
    def rates(self) -> tuple[str | None, str | None, str]:
        """`rate_labels`, or for a summary an older ncs wrote without them, its kind's (a LookupError
        saying so when the kind's code is not imported here)."""
        if self.rate_labels is not None:
            return self.rate_labels
        kind = KINDS.get(self.kind)
        if kind is None:
            raise LookupError(f"mode {self.mode}: this summary (written by an older ncs) does not carry its rate labels, "
                              f'and the kind "{self.kind}" is not imported here: load its scheme (allow its plug-in: '
                              "--allow-plugin MODULE) to read its rate bounds, or read them by label in `theory`")
        return kind.rate_labels

    @property
    def sufficient_rate(self) -> Bound | None:
        """eq. inftranrate (a complex mode: eq. inftranratecomplex)."""
        return self.rate_bound(0)

    @property
    def necessary_rate(self) -> Bound | None:
        """eq. necessT: a real mode's alone."""
        return self.rate_bound(1)

    @property
    def data_rate(self) -> Bound:
        """The data-rate theorem's A/ln 2 (2 Re(A)/ln 2 for a complex mode)."""
        return self.theory[cite(self.rates[2])]

    def to_dict(self) -> dict[str, Any]:
        """As JSON holds it: the other kind's fields left out, the eigenvalue as [re, im] when complex."""
        skip = _EVENT_ONLY if self.period is not None else _PERIODIC_ONLY
        out: dict[str, Any] = {}
        for f in fields(self):
            if f.name in skip:
                continue
            v = getattr(self, f.name)
            out[f.name] = (complex_to_json(v) if f.name == "eigenvalue" else dict(v) if f.name == "delay_ticks"
                           else {k: b.to_dict() for k, b in v.items()} if f.name == "theory"
                           else list(v) if f.name == "rate_labels" and v is not None else v)
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ModeSummary:
        """`to_dict`'s output `d` read back."""
        names = {f.name for f in fields(cls)}
        values = {k: v for k, v in d.items() if k in names}
        values["eigenvalue"] = _complex_from_json(d["eigenvalue"])
        values["delay_ticks"] = {int(k): int(n) for k, n in d["delay_ticks"].items()}  # JSON keys are strings
        values["theory"] = {k: bound_from_dict(b) for k, b in d["theory"].items()}
        if d.get("rate_labels") is not None:
            sufficient, necessary, data_rate = d["rate_labels"]
            values["rate_labels"] = (sufficient, necessary, data_rate)
        return cls(**values)


@dataclass(frozen=True, kw_only=True)
class StateSummary:
    """One plant state over a run: its `name` (plant.state_names), the largest |x| it reached
    (`max_abs`), and its value at the last tick (`final`)."""

    name: str
    max_abs: float
    final: float


@dataclass(frozen=True, kw_only=True)
class RealtimeSummary:
    """What the wall clock saw in a real-time run: not reproducible, so apart from the run's checks."""

    lateness_p50: float
    lateness_p99: float
    lateness_max: float
    lateness_limit: float  # s: the p99 lateness the run is held to (clock.lateness_limit, dt by default)
    packets: int
    delay_max: float
    delay_over_gamma: int
    checks: tuple[Check, ...]

    def to_dict(self) -> dict[str, Any]:
        return {**{f.name: getattr(self, f.name) for f in fields(self) if f.name != "checks"},
                "checks": [c.to_dict() for c in self.checks]}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RealtimeSummary:
        figures = {f.name: d[f.name] for f in fields(cls) if f.name != "checks"}
        return cls(**figures, checks=tuple(Check.from_dict(c) for c in d["checks"]))


@dataclass(frozen=True)
class LawModel:
    """A channel law as a summary holds it: its `kind` (a built-in name or a plug-in's
    "module:Class") and its parameters, typed in the summary and as JSON `{"kind": ..., **params}`;
    its words (`str`) only where text is printed."""

    kind: str
    params: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The law as JSON holds it: `{"kind": ..., **params}`."""
        return {"kind": self.kind, **self.params}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Self:
        """`to_dict`'s output `d` read back."""
        return cls(kind=d["kind"], params={k: v for k, v in d.items() if k != "kind"})


class LossModel(LawModel):
    """`channel.loss` as the run had it: "none", "independent" (params `p`), "gilbert" (`p`, `r`,
    `k`, `h`: ncs.network.loss) or a plug-in's "module:Class" with its own params."""

    def __str__(self) -> str:
        if self.kind == "gilbert":
            chain = GilbertLoss(kind="gilbert", **self.params)
            return f"gilbert p {chain.p:g} r {chain.r:g} k {chain.k:g} h {chain.h:g} (mean {chain.rate:.4g})"
        if self.kind == "independent":
            return f"independent {self.params['p']:g}"
        return f"{self.kind} {dict(self.params)}" if self.params else self.kind


class DelayModel(LawModel):
    """`channel.delay` as the run had it: a built-in kind ("uniform", "max", "fixed", "trace", ...;
    "uniform" with params `max` past gamma), a plug-in's "module:Class" with its own params, or
    "shared" (params `network`: the kind of the network the loops share)."""

    def __str__(self) -> str:
        if self.kind == "shared":
            return f"shared {self.params['network']}"
        return f"uniform up to {self.params['max']:g} s" if self.kind == "uniform" and self.params else self.kind


@dataclass(frozen=True, kw_only=True)
class Transport:
    """How `ncs up` ran: its run id, the router's endpoints, wall time, and each process's CPU
    seconds, windows and dropped messages (ncs.runtime.launcher; in JSON as its fields)."""

    run_id: str
    router: tuple[str, ...]  # the endpoints the run's router listened on
    wall_s: float  # s of wall time from go to done
    ticks_per_s: float | None  # None: no wall time passed
    cpu_s: Mapping[str, float]  # CPU seconds of each process from go to done (remote roles: their host's)
    windows: Mapping[str, int]  # the frame messages (windows) each role sent
    drops: Mapping[str, Mapping[str, int]]  # messages each process dropped, by why
    drops_by_key: Mapping[str, Mapping[str, int]]  # the same, by the key they came on
    recording: str | None  # the MCAP the recorder wrote; None: none

    @property
    def dropped(self) -> dict[str, int]:
        """The messages each process that dropped any dropped."""
        return {role: n for role, d in self.drops.items() if (n := sum(d.values()))}

    def to_dict(self) -> dict[str, Any]:
        """The figures as JSON holds them (the keys of `ncs up --json`'s "transport")."""
        return {**asdict(self), "router": list(self.router)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Transport:
        """`to_dict`'s output `d` read back."""
        return cls(**{**d, "router": tuple(d["router"])})


@dataclass(frozen=True, kw_only=True)
class RunSummary:
    """A run's summary, as `ncs sim`, `ncs up` and `ncs analyze` print it."""

    scenario: str
    seed: int
    ticks: int
    duration: float
    dt: float
    gamma: float
    delay: DelayModel  # channel.delay as the run had it
    disturbance: str
    M: float
    localize: bool
    packets: int
    delivered: int
    payload_bits: int
    header_bits: int
    R_s: float
    R_tr: float
    modes: tuple[ModeSummary, ...]
    states: tuple[StateSummary, ...]
    checks: tuple[Check, ...]
    digest: str
    warnings: tuple[str, ...]
    loss: LossModel  # channel.loss as the run had it
    scheme: str = "timing"  # the scheme's own name (Scheme.name; a user's class name when it gives none)
    assumptions_broken_at: float | None = None  # t (s) the first assumption about the channel broke; None: all held
    diverged_at: float | None = None  # t (s) the run diverged (the plant check's first tick); None: it did not
    realtime: RealtimeSummary | None = None
    transport: Transport | None = None  # `ncs up`'s: run id, router, wall and CPU time, drops

    @property
    def all_checks(self) -> tuple[Check, ...]:
        """The run's checks, then a real-time run's wall-clock ones."""
        return self.checks + (self.realtime.checks if self.realtime is not None else ())

    @property
    def broken(self) -> list[Check]:
        """The checks that broke; empty when every guarantee held."""
        return [c for c in self.all_checks if not c.held]

    @property
    def ok(self) -> bool:
        """Every guarantee held."""
        return not self.broken

    @property
    def assumptions_held(self) -> bool:
        """Whether the channel kept the paper's assumptions all run: no packet lost, no delay past gamma."""
        return self.assumptions_broken_at is None

    @property
    def broken_while_assumed(self) -> list[Check]:
        """The checks broken while every assumption held: the paper's guarantees failing on their own terms."""
        return broken_while_assumed(self.broken)

    def to_dict(self) -> dict[str, Any]:
        """The summary as JSON holds it (`ncs sim --json`, the recorder's summary to the launcher)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("modes", "checks"):
                v = [x.to_dict() for x in v]
            elif f.name == "states":
                v = [asdict(x) for x in v]
            elif f.name == "warnings":
                v = list(v)
            elif f.name in ("delay", "loss"):
                v = v.to_dict()
            elif f.name in ("realtime", "transport"):
                if v is None:
                    continue
                v = v.to_dict()
            out[f.name] = v
            if f.name == "checks":
                out["ok"] = self.ok
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RunSummary:
        """`to_dict`'s output `d` read back (`inf` and `nan` as floats)."""
        names = {f.name for f in fields(cls)}
        values = {k: v for k, v in d.items() if k in names}
        values["modes"] = tuple(ModeSummary.from_dict(m) for m in d["modes"])
        values["states"] = tuple(StateSummary(**s) for s in d["states"])
        values["checks"] = tuple(Check.from_dict(c) for c in d["checks"])
        values["warnings"] = tuple(d["warnings"])
        values["delay"] = DelayModel.from_dict(d["delay"])
        values["loss"] = LossModel.from_dict(d["loss"])
        if d.get("realtime") is not None:
            values["realtime"] = RealtimeSummary.from_dict(d["realtime"])
        if d.get("transport") is not None:
            values["transport"] = Transport.from_dict(d["transport"])
        return cls(**values)


@dataclass(frozen=True, kw_only=True)
class LoopOnNetwork:
    """One loop's packets on a shared network: delays against its gamma and the derived bound, drops."""

    loop: int
    seed: int
    gamma: float
    delivered: int
    delay_max: float  # s: the longest delay, from the tick a packet left to its arrival
    delay_bound: float  # s: the largest bound its deliveries were held to (inf: some to none)
    over_bound: int  # deliveries past the bound each was held to
    delays_past_gamma: int  # packets delayed past the loop's gamma (a broken assumption)
    dropped: Mapping[str, int]  # by reason ("full buffer", "too large"; a broken assumption)
    utilization: float  # the share of the run the network spent transmitting the loop's packets
    design_bound: float = math.inf  # s: the bound derived at its design's packets (its largest over its modes)
    unbounded: int = 0  # deliveries held to no finite bound (after a give-up: docs/network.md)


@dataclass(frozen=True, kw_only=True)
class NetworkSummary:
    """The network many loops shared (docs/network.md): its kind, the derived bound with its terms,
    the measured delays, drops and utilization, per loop and in all."""

    kind: str
    loops: int
    capacity: float
    analysis: str
    delay_max: float
    delay_bound: float  # the largest bound a delivery was held to, at least the design's (inf: some held to none)
    bound: Mapping[str, Any]  # the worst flow's bound at the run's end (or at the design): DelayBound.to_dict
    delays_past_gamma: int
    dropped: Mapping[str, int]
    utilization: float  # of the loops' packets, over the run
    queue_max: int  # the most packets in the network at once
    per_loop: tuple[LoopOnNetwork, ...]
    design_bound: float = math.inf  # the largest flow's bound at the design's packets, no packet given up
    unbounded: int = 0  # deliveries held to no finite bound

    def to_dict(self) -> dict[str, Any]:
        return {**{f.name: getattr(self, f.name) for f in fields(self) if f.name != "per_loop"},
                "dropped": dict(self.dropped), "bound": dict(self.bound),
                "per_loop": [{**asdict(p), "dropped": dict(p.dropped)} for p in self.per_loop]}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> NetworkSummary:
        figures = {f.name: d[f.name] for f in fields(cls) if f.name != "per_loop"}
        return cls(**figures, per_loop=tuple(LoopOnNetwork(**p) for p in d["per_loop"]))


@dataclass(frozen=True, kw_only=True)
class LoopsSummary:
    """A run of many loops (network.loops): each loop's own summary, guarantees and checks, and the
    network they shared (None: kind = "ideal", each loop on its own channel). `digest` covers
    every loop's deliveries, loop by loop."""

    scenario: str
    loops: tuple[RunSummary, ...]
    network: NetworkSummary | None
    digest: str

    @property
    def broken(self) -> list[Check]:
        return [c for s in self.loops for c in s.broken]

    @property
    def ok(self) -> bool:
        return not self.broken

    @property
    def assumptions_held(self) -> bool:
        return all(s.assumptions_held for s in self.loops)

    def to_dict(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "ok": self.ok, "assumptions_held": self.assumptions_held,
                "loops": [s.to_dict() for s in self.loops],
                "network": None if self.network is None else self.network.to_dict(), "digest": self.digest}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> LoopsSummary:
        return cls(scenario=d["scenario"], loops=tuple(RunSummary.from_dict(s) for s in d["loops"]),
                   network=None if d["network"] is None else NetworkSummary.from_dict(d["network"]),
                   digest=d["digest"])
