"""Scenario files: TOML in, a validated `Scenario` out.

Every rule a scenario can break is reported as one line naming the key and the rule, e.g.
``scheme.rho0 = 1.2: must satisfy 0 < rho0 < 1``. Shape and type rules live in the models
below; rules that need the plant's modes (J above the paper's bound, |z(0)| < J) are checked in
`ncs.scheme.design`, which raises the same `ScenarioError`.
"""

from __future__ import annotations

import copy
import difflib
import inspect
import json
import math
import os
import string
import tomllib
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import ErrorDetails

from ncs import shipped
from ncs.errors import ScenarioError
from ncs.files import open_regular
from ncs.numeric.ticks import in_ticks, whole_ticks
from ncs.paper import cite

# Every number of a scenario, matrix entry or scalar, beyond this makes the design's
# eigen-decomposition, matrix exponentials and the paper's formulas meaningless at double
# precision (e^(A gamma) J overflows, a J of 1e300 never triggers and the plant runs away unseen)
ENTRY_LIMIT = 1e12


def _finite(above: float, rule: str, *, or_equal: bool = False) -> AfterValidator:
    """A number's rule: finite, > `above` (>= with `or_equal`) and at most ENTRY_LIMIT in size;
    `rule` is what a person is told when it breaks the first two."""

    def check(v: float) -> float:
        if (v >= above if or_equal else v > above) and math.isfinite(v):
            return _at_most(v, ENTRY_LIMIT)
        raise ValueError(rule)

    return AfterValidator(check)


Seconds = Annotated[float, _finite(0, "must be a finite number > 0 (s)")]
Finite = Annotated[float, _finite(-math.inf, "must be a finite number")]
Entry = Finite  # of a matrix or a vector
Matrix = list[list[Entry]]
Vector = list[Entry]
MAX_TICKS = 10**9  # duration/dt beyond this is refused unless the scenario sets max_ticks
# The design computes in exact arithmetic (ncs/numeric/exact.py): eigen-decompositions of n x n
# matrices and e^M of a (2n + m)-square one, whose cost grows as the cube of the size: these keep
# it to seconds (docs/running.md, "Limits on a scenario", measures it)
MAX_STATES = 24
MAX_INPUTS = 24
MAX_FILE_BYTES = 2**20  # a scenario is a few kB, one of MAX_STATES states some 100 kB; reading TOML takes seconds per MB
PLACEHOLDERS = ("name", "seed", "stamp")  # what record.mcap may contain in braces
MAX_PATH_CHARS = 4096  # PATH_MAX on Linux
MAX_NAME_CHARS = 255  # NAME_MAX: one folder or file name
MAX_PATH_DEPTH = 200  # folders a recording path may nest (creating each parent recurses once)


def _at_most(v: float, limit: float) -> float:
    if abs(v) > limit:
        raise ValueError(f"must satisfy |value| <= {limit:g} (larger numbers make the design's numerics meaningless)")
    return v


class _Section(BaseModel):
    # protected_namespaces=(): pydantic 2.6 (the floor) warns of every field named model_..., here plant.fmu.model_error_bound
    model_config = ConfigDict(extra="forbid", frozen=True, protected_namespaces=())


# The built-in kinds of each variation point, one list each: validation, the registries of their
# classes (ncs.plugins.Registry), the CLI's help and docs/scenario-keys.md read them from here
DisturbanceKind = Literal["none", "uniform", "constant", "worst", "sine", "adversarial"]
DISTURBANCE_KINDS: tuple[str, ...] = get_args(DisturbanceKind)
DelayKind = Literal["uniform", "max", "fixed", "adversarial", "trace"]
DELAY_KINDS: tuple[str, ...] = get_args(DelayKind)
LossKind = Literal["independent", "gilbert"]  # independent: channel.loss = P; gilbert: its table
LOSS_KINDS: tuple[str, ...] = get_args(LossKind)
NetworkKind = Literal["ideal", "link", "can", "tdma", "ns3"]
NETWORK_KINDS: tuple[str, ...] = get_args(NetworkKind)
SCHEME_KINDS = ("timing", "no-timing", "no-timing-stamp", "periodic")
ChannelFilter = Literal["delay", "loss"]  # the laws channel.order orders
CHANNEL_FILTERS: tuple[str, ...] = get_args(ChannelFilter)


def _is_class_path(v: str) -> bool:
    """'package.module:Class': dotted identifiers, a colon, an identifier."""
    module, colon, name = v.partition(":")
    return bool(colon) and name.isidentifier() and all(part.isidentifier() for part in module.split("."))


def _kind_or_class(v: Any, built_in: Sequence[str], base: str, example: str) -> str:
    """A kind: one of the built-in names, or "module:Class" naming a user's subclass of `base`."""
    if (isinstance(v, str) and v in built_in) or (isinstance(v, str) and _is_class_path(v)):
        return v
    names = ", ".join(f'"{k}"' for k in built_in)
    raise ValueError(f'must be one of {names} or "module:Class" (a user\'s {base} subclass, e.g. "{example}")')


# a plug-in kind's own parameters, checked by its class's Params model when the run is built (ncs.plugins)
Params = dict[str, Any] | None


def _params_only_for_plugins(kind: str, params: Params, key: str = "params") -> None:
    if params is not None and not _is_class_path(kind):
        raise ValueError(f'{key}: only a plug-in kind ("module:Class") takes params; kind = "{kind}" is built in '
                         "and takes the keys beside it")


class Disturbance(_Section):
    """w(t), piecewise constant over each tick, |w_j| <= bound for every element j."""

    # how w is drawn: uniform in [-M, M] each tick, a constant vector, the worst corner, a sine,
    # the closed-loop adversary (docs/adversary.md), none, or a user's "module:Class"
    # (an ncs.DisturbanceLaw subclass, imported only when allowed: docs/plugins.md)
    kind: str = "uniform"
    bound: Annotated[float, _finite(0, "must be a finite number >= 0 (M bounds |w_j|)", or_equal=True)] = Field(
        0.0, description="M of the paper: |w_j(t)| <= M; left out, 0: no disturbance whatever the kind")
    value: Vector | None = None  # constant: the vector w (default: every element = bound)
    frequency: Annotated[float, _finite(0, "must be a finite number >= 0 (Hz)", or_equal=True)] = 1.0  # sine: its frequency
    params: Params = None  # a "module:Class" kind's own parameters (its Params model), e.g. { period = 0.5 }

    @field_validator("kind", mode="before")
    @classmethod
    def _kind(cls, v: Any) -> str:
        return _kind_or_class(v, DISTURBANCE_KINDS, "ncs.DisturbanceLaw", "my_laws:Gust")

    @model_validator(mode="after")
    def _value_within_bound(self) -> Disturbance:
        _params_only_for_plugins(self.kind, self.params)
        if self.value is not None:
            if self.kind != "constant":
                raise ValueError("value: only a constant disturbance takes a value")
            if any(abs(v) > self.bound for v in self.value):
                raise ValueError(f"value: every element must satisfy |w_j| <= bound = {self.bound}")
        return self


class FmuMapping(_Section):
    """[plant.fmu]: the FMU and how its variables map onto the model x' = A x + B u + w.

    The scheme works in deviations from the operating point: x = (FMU outputs `x`) - x_op, and the
    FMU inputs `u` receive u_op + u, `w` receive w. plant.x0, xhat0, A and B are deviations too."""

    path: str  # "fmus/<name>": a model shipped in fmus/, built on first use; or a file ending in .fmu
    u: list[str]  # FMU inputs receiving u, in the order of B's columns
    # FMU inputs receiving w, one per state; [] if the FMU has none (no disturbance then); or "input":
    # w enters through the FMU's control inputs, which receive u_op + u + w (w has m elements, and
    # the disturbance on the state is B w, bounded elementwise by |B| M)
    w: list[str] | Literal["input"]
    x: list[str]  # FMU outputs read as the state
    x_start: list[str]  # FMU parameters set to x_op + x0 before initialization, one per state
    start: dict[str, Finite] = {}  # other start values, e.g. { m1 = 0.25 }
    x_op: Vector | None = None  # operating point (FMU units); default 0
    # a bound, per tick, on how far each channel mode's error z moves beyond the linear model's
    # e^{lambda dt} z + (e^{lambda dt} - 1)/lambda (P^-1 w)_i; declaring it lets `ncs up` run in
    # windows (docs/distributed.md), and the sensor checks it every tick. None: windows off
    model_error_bound: Annotated[float, _finite(0, "must be a finite number >= 0", or_equal=True)] | None = None
    u_op: Vector | None = None  # the inputs' operating point (FMU units), one per input; default 0

    @model_validator(mode="after")
    def _lengths(self) -> FmuMapping:
        n = len(self.x)
        if n == 0:
            raise ValueError("x: must name at least one FMU output")
        if not self.u:
            raise ValueError("u: must name at least one FMU input")
        for key in ("w", "x_start", "x_op"):
            value = getattr(self, key)
            if key == "w" and value in ([], "input"):
                continue  # an FMU without disturbance inputs, or w through u
            if value is not None and len(value) != n:
                raise ValueError(f"{key}: must have one element per state, n = len(x) = {n} (got {len(value)})")
        if self.u_op is not None and len(self.u_op) != len(self.u):
            raise ValueError(f"u_op: must have one element per input, m = len(u) = {len(self.u)}")
        return self

    @property
    def w_through_u(self) -> bool:
        """w = "input": the disturbance is added to the FMU's control inputs."""
        return self.w == "input"

    @property
    def w_names(self) -> list[str]:
        """The FMU inputs that receive w alone ([] when it has none, or when w enters through u)."""
        return [] if self.w == "input" else self.w

    @property
    def x_operating(self) -> list[float]:
        return self.x_op if self.x_op is not None else [0.0] * len(self.x)

    @property
    def u_operating(self) -> list[float]:
        return self.u_op if self.u_op is not None else [0.0] * len(self.u)


class Plant(_Section):
    """[plant]: the plant x' = A x + B u + w, native linear or an FMU."""

    kind: Literal["linear", "fmu"] = "linear"  # x' = A x + B u + w from A and B, or an FMU ([plant.fmu])
    A: Matrix | None = None  # kind = "fmu": omit A and B to linearize the FMU at the operating point
    B: Matrix | None = None  # n x m; kind = "fmu": omit with A
    x0: Vector  # the plant's initial state x(0), one element per state
    xhat0: Vector | None = None  # the estimators' x^(0); default x0
    state_names: list[str] | None = None  # one per state; default x1, x2, ... (an FMU: its output names)
    # names and units recordings label their fields with (an FMU's units come from its model description)
    state_units: list[str] | None = None
    input_names: list[str] | None = None  # one per input; default u1, u2, ...
    input_units: list[str] | None = None  # one per input
    disturbance: Disturbance = Disturbance()
    fmu: FmuMapping | None = None
    # |x_j| beyond this at any tick is divergence (exit 3); default: 10 times the bound the design
    # implies (ncs/scheme/state_bound.py)
    state_bound: Annotated[float, _finite(0, "must be a finite number > 0 (|x_j| beyond it is divergence)")] | None = None

    @model_validator(mode="after")
    def _kind(self) -> Plant:
        if self.kind == "fmu" and self.fmu is None:
            raise ValueError('fmu: kind = "fmu" needs a [plant.fmu] table (path, u, w, x, x_start)')
        if self.kind == "linear" and self.fmu is not None:
            raise ValueError('fmu: only kind = "fmu" takes a [plant.fmu] table')
        if self.fmu is not None and not self.fmu.w and self.disturbance.kind != "none" and self.disturbance.bound > 0:
            raise ValueError(f'disturbance: kind = "{self.disturbance.kind}" needs FMU inputs to act on, but plant.fmu.w = [] '
                             'names none; set plant.disturbance.kind = "none" or map one input per state')
        if self.kind == "linear" and (self.A is None or self.B is None):
            raise ValueError(f'{"A" if self.A is None else "B"}: required for kind = "linear"')
        if (self.A is None) != (self.B is None):
            raise ValueError(f'{"A" if self.A is None else "B"}: give both A and B, or neither '
                             "(then they are linearized from the FMU)")
        return self

    @model_validator(mode="after")
    def _shapes(self) -> Plant:
        n = len(self.A) if self.A is not None else len(self.fmu.x)  # type: ignore[union-attr]
        _check_size("A" if self.A is not None else "fmu.x", n, MAX_STATES, "states")
        if self.B is not None and self.B:
            _check_size("B", len(self.B[0]), MAX_INPUTS, "inputs (columns)")
        elif self.fmu is not None:
            _check_size("fmu.u", len(self.fmu.u), MAX_INPUTS, "inputs")
        if self.A is not None and self.B is not None:
            if n == 0 or any(len(row) != n for row in self.A):
                raise ValueError(f"A: must be a square n x n matrix (got {len(self.A)} rows of lengths "
                                 f"{[len(r) for r in self.A]})")
            if len(self.B) != n or len({len(r) for r in self.B}) != 1 or len(self.B[0]) == 0:
                raise ValueError(f"B: must be n x m with n = {n} rows of equal length")
            if self.fmu is not None and (n, len(self.B[0])) != (len(self.fmu.x), len(self.fmu.u)):
                raise ValueError(f"A: with kind = \"fmu\", A must be n x n and B n x m with n = len(fmu.x) = "
                                 f"{len(self.fmu.x)} and m = len(fmu.u) = {len(self.fmu.u)}")
        for key in ("x0", "xhat0"):
            vec = getattr(self, key)
            if vec is not None and len(vec) != n:
                raise ValueError(f"{key}: must have n = {n} elements (got {len(vec)})")
        for key in ("state_names", "state_units"):
            if getattr(self, key) is not None and len(getattr(self, key)) != n:
                raise ValueError(f"{key}: must have n = {n} elements, one per state")
        m = len(self.B[0]) if self.B else len(self.fmu.u) if self.fmu is not None else 0
        for key in ("input_names", "input_units"):
            if getattr(self, key) is not None and len(getattr(self, key)) != m:
                raise ValueError(f"{key}: must have m = {m} elements, one per input")
        d = self.disturbance
        through_u = self.w_through_u
        if d.value is not None and through_u and len(d.value) != m:
            raise ValueError(f'disturbance.value: must have m = {m} elements, one per input (plant.fmu.w = "input")')
        if d.value is not None and not through_u and len(d.value) != n:
            raise ValueError(f"disturbance.value: must have n = {n} elements")
        if through_u and d.kind == "adversarial":
            raise ValueError('disturbance: kind = "adversarial" pushes on the state; with plant.fmu.w = "input" '
                             'choose "worst" (the corner of the input box that pushes the first mode hardest)')
        return self

    @property
    def w_through_u(self) -> bool:
        """The disturbance enters with u (plant.fmu.w = "input"): w has m elements, the state sees B w."""
        return self.fmu is not None and self.fmu.w_through_u

    # An FMU plant is not opened here: validation reads nothing but the scenario. Its FMU is
    # built, checked and (without A and B) linearized when a design is made for it
    # (ncs.plants.model.design_for).

    @property
    def n(self) -> int:
        return len(self.A) if self.A is not None else len(self.fmu.x) if self.fmu is not None else 0

    @property
    def m(self) -> int:
        return len(self.B[0]) if self.B is not None else len(self.fmu.u) if self.fmu is not None else 0

    @property
    def names(self) -> list[str]:
        if self.state_names:
            return self.state_names
        return list(self.fmu.x) if self.fmu is not None else [f"x{i + 1}" for i in range(self.n)]

    @property
    def xhat_initial(self) -> list[float]:
        return self.xhat0 if self.xhat0 is not None else self.x0


def _check_size(key: str, size: int, most: int, what: str) -> None:
    if size > most:
        raise ValueError(f"{key}: a plant of at most {most} {what} (got {size}): the design's exact arithmetic "
                         "grows as the cube of the size; reduce the model (e.g. keep its dominant modes)")


class Controller(_Section):
    """[controller]: the state feedback u = -K x^ on the controller's estimate."""

    K: Matrix  # u = -K x^



class Scheme(_Section):
    """The scheme: the paper's event-triggered design (Sections III-V), a baseline, or a user's own."""

    # "timing" (the paper's), "no-timing" (its trigger, t_s sent as tolerance cells since the last
    # packet), "no-timing-stamp" (t_s as a stamp over the run), "periodic" (period, bits), or
    # "module:Class" (a user's ncs.Scheme subclass, importable from PYTHONPATH; imported only when
    # installed as a plug-in or allowed: --allow-plugin MODULE, NCS_ALLOW_PLUGINS; in Python the
    # class itself, ncs.load(..., {"scheme.kind": MyScheme}); docs/schemes.md)
    kind: str = "timing"
    period: Seconds | None = None  # periodic: s between samples, a whole number of ticks
    bits: int | None = None  # periodic: bits per sample of each channel mode
    rho0: float = 0.9  # rho0 of eq. eq:jump-upp-suffpart: |z(t_c+)| <= rho0 J after every reception
    # b of the timing code: intervals of length b gamma (Algorithms 1-2)
    b: Annotated[float, _finite(1, "must satisfy b > 1 (the parity bit needs intervals longer than gamma)")] = 1.0001
    J: float | str = "auto"  # the trigger level |z| = J: "auto" is the paper's bound plus J_margin, or a number
    # J = "auto": the paper's bound plus this (Appendix A uses 0.005)
    J_margin: Annotated[float, _finite(0, "must be > 0 (J must lie strictly above the paper's bound)")] = 0.005
    packet: int | str = "paper"  # eq. efkfek!!!45hgree, or a fixed number of bits
    phase_bits: int | str = "auto"  # lambda of Section V for complex modes: the smallest admissible, or a number
    localize: bool = True  # locate the |z| = J crossing inside the tick and encode that time
    disturbance_bound: Literal["mode", "paper"] = "mode"  # each mode's M from P^-1, or M as printed
    modes: Literal["unstable", "unstable+marginal"] = "unstable"  # which modes the channel carries
    # after a give-up, a mode's next packet tells how far z went (ncs.scheme.recovery); false: the paper's packet
    recovery: bool = True
    params: Params = None  # a "module:Class" scheme's own parameters (its Params model)

    @field_validator("rho0")
    @classmethod
    def _rho0(cls, v: float) -> float:
        if not 0 < v < 1:
            raise ValueError(f"must satisfy 0 < rho0 < 1 (paper, {cite('eq:jump-upp-suffpart')})")
        return v

    @field_validator("kind", mode="before")
    @classmethod
    def _kind(cls, v: Any) -> str:
        if v == "event":  # the paper's scheme under its former name, as older recordings carry it
            return "timing"
        return _kind_or_class(v, SCHEME_KINDS, "ncs.Scheme", "my_scheme:SignOnly")

    @field_validator("J", mode="before")
    @classmethod
    def _j(cls, v: Any) -> float | str:
        if v == "auto":
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0 and math.isfinite(v)):
            raise ValueError('must be "auto" (the paper\'s rule) or a finite number > 0')
        return _at_most(float(v), ENTRY_LIMIT)

    @model_validator(mode="after")
    def _periodic(self) -> Scheme:
        _params_only_for_plugins(self.kind, self.params)
        if self.kind == "periodic":
            if self.period is None or self.bits is None:
                raise ValueError('period: kind = "periodic" needs period = <seconds> and bits = <bits per sample>')
            if not 1 <= self.bits <= 30:
                raise ValueError("bits: must be a whole number from 1 to 30")
        elif self.period is not None or self.bits is not None:
            raise ValueError('kind: period and bits belong to kind = "periodic"')
        return self

    @field_validator("phase_bits", mode="before")
    @classmethod
    def _phase_bits(cls, v: Any) -> int | str:
        return _word_or_count(v, "auto", 30, f'"auto" (the smallest lambda {cite("loweboundonrho012")} admits)')

    @field_validator("packet", mode="before")
    @classmethod
    def _packet(cls, v: Any) -> int | str:
        return _word_or_count(v, "paper", 62, f'"paper" ({cite("efkfek!!!45hgree")})')


def _word_or_count(v: Any, word: str, most: int, meaning: str) -> int | str:
    """A setting that is either a keyword or a whole number of bits from 1 to `most`."""
    if v == word or (isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= most):
        return v
    raise ValueError(f"must be {meaning} or a whole number of bits from 1 to {most}")


def _probability(v: float) -> float:
    if not 0 <= v <= 1:
        raise ValueError("must be a probability from 0 to 1")
    return v


Probability = Annotated[float, _finite(-math.inf, "must be a probability from 0 to 1"), AfterValidator(_probability)]


class GilbertLoss(_Section):
    """channel.loss = { kind = "gilbert", ... }: bursty losses from the two-state Gilbert-Elliott
    chain, stepped once per packet, with the parameter names of Hasslinger and Hohlfeld (2008)."""

    kind: Literal["gilbert"]  # the two-state Gilbert-Elliott chain
    p: Probability  # P(good -> bad) per packet
    r: Probability  # P(bad -> good) per packet
    k: Probability = 1.0  # P(delivered) in the good state
    h: Probability = 0.0  # P(delivered) in the bad state

    @property
    def rate(self) -> float:
        """The long-run loss probability: pi_G (1 - k) + pi_B (1 - h), pi_B = p / (p + r)."""
        bad = self.p / (self.p + self.r) if self.p + self.r > 0 else 0.0
        return (1 - bad) * (1 - self.k) + bad * (1 - self.h)


class UniformDelay(_Section):
    """channel.delay = { kind = "uniform", max = S }: whole ticks uniform in {1 ... max/dt}, max
    allowed past gamma (a network worse than the design assumes)."""

    kind: Literal["uniform"]  # whole ticks drawn uniformly
    max: Seconds  # s, the longest delay drawn


class PluginLaw(_Section):
    """{ kind = "module:Class", params = { ... } }: a user's law (docs/plugins.md), imported only when
    allowed (ncs.plugins), its own parameters in `params`, checked by the class's Params model."""

    kind: str  # "module:Class": the user's law class
    params: dict[str, Any] = {}  # its own parameters (the class's Params model)

    @field_validator("kind", mode="before")
    @classmethod
    def _kind(cls, v: Any) -> str:
        if isinstance(v, str) and _is_class_path(v):
            return v
        raise ValueError('must be "module:Class" (a plug-in law; the built-in kinds are written as the key\'s own '
                         "value or table, docs/scenario-keys.md)")


def _shape(v: Any) -> str:
    """Which member of a key that is a word (or number), a built-in table or a plug-in's table
    ({ kind = "module:Class" }) validates it: only that one's error is shown."""
    if not isinstance(v, (dict, BaseModel)):
        return "value"
    kind = v.get("kind") if isinstance(v, dict) else getattr(v, "kind", None)
    return "plugin" if isinstance(kind, str) and _is_class_path(kind) else "table"


UNION_TAGS = ("value", "table", "plugin")  # the members' names pydantic puts in an error's location, dropped from the key


ByShape = Discriminator(_shape)


class Channel(_Section):
    """[channel]: the shaper between sensor and controller, every packet delayed by whole ticks up to gamma
    (the paper's channel), or past it, or lost (docs/channel.md)."""

    gamma: Seconds = 0.1  # delay upper bound
    # whole ticks d in {1 ... D}: uniform, always D, a fixed one, the d that hurts the decoder most,
    # or read from a trace file; a table { kind = "uniform", max = S } draws up to S, past gamma if S is;
    # or a user's law, { kind = "module:Class", params = { ... } } (an ncs.DelayLaw subclass: docs/plugins.md)
    delay: Annotated[Annotated[DelayKind, Tag("value")] | Annotated[UniformDelay, Tag("table")]
                     | Annotated[PluginLaw, Tag("plugin")], ByShape] = "uniform"
    fixed: Seconds | None = None  # s, with delay = "fixed"
    # with delay = "trace": a file of delays in s, one a line (or CSV with a delay column), used in
    # order and cycled; "traces/<name>" names one ncs ships (docs/channel.md); read only with delay = "trace"
    trace: str | None = None
    # every trace delay multiplied by this before it is rounded to ticks
    trace_scale: Annotated[float, _finite(0, "must be a finite number > 0")] = 1.0
    # probability each packet is lost (independent), or { kind = "gilbert", p, r, k, h } (bursty), or a
    # user's { kind = "module:Class", params = { ... } } (an ncs.LossLaw subclass: docs/plugins.md)
    loss: Annotated[Annotated[Probability, Tag("value")] | Annotated[GilbertLoss, Tag("table")]
                    | Annotated[PluginLaw, Tag("plugin")], ByShape] = 0.0
    # the order the channel applies its laws to each packet in; a later law sees what the earlier
    # decided (a loss law after the delay sees the packet's delay); every law is drawn for every packet
    order: list[ChannelFilter] = ["delay", "loss"]

    @model_validator(mode="after")
    def _fixed(self) -> Channel:
        if self.delay == "fixed" and self.fixed is None:
            raise ValueError('fixed: delay = "fixed" needs fixed = <seconds>')
        if self.fixed is not None and self.delay != "fixed":
            raise ValueError('fixed: only delay = "fixed" takes a fixed delay')
        if self.delay == "trace" and self.trace is None:
            raise ValueError('trace: delay = "trace" needs trace = "<file>" (or a shipped "traces/<name>")')
        if sorted(self.order) != sorted(CHANNEL_FILTERS):
            raise ValueError('order: must name "delay" and "loss" once each, in the order the channel applies them')
        return self

    @property
    def lossy(self) -> bool:
        """Whether the channel may lose a packet (a plug-in loss law may)."""
        return isinstance(self.loss, (GilbertLoss, PluginLaw)) or self.loss > 0


MAX_LOOPS = 10**5  # loops one network carries in a scenario: each is a role set of its own


def _positive_count(key_rule: str) -> AfterValidator:
    def check(v: int) -> int:
        if v < 1:
            raise ValueError(key_rule)
        return v

    return AfterValidator(check)


class Background(_Section):
    """[network.background]: traffic besides the loops', constant rate, on a link."""

    rate: Annotated[float, _finite(0, "must be a finite number > 0 (bit/s)")]  # bit/s, packets size/rate apart
    size: Annotated[int, _positive_count("must be a whole number >= 1 (bits per packet, framing included)")]  # bits


class Network(_Section):
    """[network]: the network the loops share (docs/network.md); "ideal" is each loop's own
    [channel], as without this table."""

    # each loop's own [channel]; one shared link; a CAN bus; a TDMA cycle; ns-3 (docs/network.md); or a
    # user's "module:Class" (an ncs.NetworkModel subclass, imported only when allowed: docs/plugins.md)
    kind: str = "ideal"
    # identical copies of the scenario's loop the bounds, the fixed point and capacity are taken for
    loops: Annotated[int, _positive_count("must be a whole number >= 1"), Field(le=MAX_LOOPS)] = 1
    # bit/s of the link or the TDMA medium, the bit rate of a CAN bus
    capacity: Annotated[float, _finite(0, "must be a finite number > 0 (bit/s; the bit rate on CAN)")] | None = None
    framing: Literal["none", "udp-ipv4-ppp", "udp-ipv4-ppp-ns3", "802.15.4"] | None = None  # overhead presets (link, tdma)
    # ns3: the network ns-3 simulates, a point-to-point link or 802.11a ad hoc (docs/network.md, "ns-3"); default "p2p"
    model: Literal["p2p", "wifi"] | None = None
    overhead: Annotated[int, Field(ge=0, le=10**6)] | None = None  # bits per packet besides the payload
    propagation: Annotated[float, _finite(0, "must be a finite number >= 0 (s)", or_equal=True)] = 0.0  # s, link and tdma
    queue: Literal["fifo", "priority"] = "fifo"  # link
    # packets waiting or in transmission on a link; none: unbounded
    buffer: Annotated[int, _positive_count("must be a whole number >= 1 (packets; a full buffer drops)")] | None = None
    background: Background | None = None  # link
    priorities: list[int] | None = None  # one per loop, smaller first (CAN identifiers); default 0, 1, 2, ...
    slot: Seconds | None = None  # tdma: s per slot
    slots: Annotated[int, _positive_count("must be a whole number >= 1")] | None = None  # tdma: default one per loop
    params: Params = None  # a "module:Class" kind's own parameters (its Params model)

    @field_validator("kind", mode="before")
    @classmethod
    def _kind(cls, v: Any) -> str:
        return _kind_or_class(v, NETWORK_KINDS, "ncs.NetworkModel", "my_networks:Slowed")

    @model_validator(mode="after")
    def _kind_keys(self) -> Network:
        _params_only_for_plugins(self.kind, self.params)
        if self.kind == "ideal":
            return self
        if self.capacity is None and not _is_class_path(self.kind):
            raise ValueError(f'capacity: kind = "{self.kind}" needs capacity = <bit/s>')
        if self.framing is not None and self.overhead is not None:
            raise ValueError("overhead: give framing (a preset) or overhead (bits), not both")
        if self.priorities is not None:
            if len(self.priorities) != self.loops:
                raise ValueError(f"priorities: needs one per loop ({self.loops}), got {len(self.priorities)}")
            twice = sorted({p for p in self.priorities if self.priorities.count(p) > 1})
            if twice and self.kind == "can":
                raise ValueError(f"priorities: {', '.join(map(str, twice))} given twice; every CAN identifier "
                                 "must be unique (two loops would collide on the bus)")
        if self.kind == "can" and (self.framing is not None or self.overhead is not None):
            raise ValueError("overhead: CAN frames carry their own overhead (47 bits + stuff bits); leave it out")
        if self.kind == "ns3" and (self.framing is not None or self.overhead is not None):
            key = "framing" if self.framing is not None else "overhead"
            raise ValueError(f"{key}: ns-3 adds its own headers (UDP, IPv4 and the model's frame); leave framing "
                             "and overhead out")
        if self.model is not None and self.kind != "ns3":
            raise ValueError(f'model: model belongs to kind = "ns3", not "{self.kind}"')
        if self.kind != "link" and (self.queue != "fifo" or self.buffer is not None or self.background is not None):
            raise ValueError(f'queue: queue, buffer and background belong to kind = "link", not "{self.kind}"')
        if self.kind == "tdma":
            if self.slot is None:
                raise ValueError('slot: kind = "tdma" needs slot = <seconds per slot>')
            if self.slots is not None and self.loops > self.slots:
                raise ValueError(f"loops: {self.loops} loops need {self.loops} slots; the cycle has slots = {self.slots}")
        elif self.slot is not None or self.slots is not None:
            raise ValueError(f'slot: slot and slots belong to kind = "tdma", not "{self.kind}"')
        return self

    def priority(self, loop: int) -> int:
        return self.priorities[loop] if self.priorities is not None else loop

    @property
    def shared(self) -> bool:
        """Whether the run is of many loops or on a shared network (ncs.runtime.local.simulate_network)."""
        return self.kind != "ideal" or self.loops > 1


class LoopTable(_Section):
    """[[loop]]: one loop of many on the network (docs/network.md): a scenario's loop, by name or
    path, with its own seed and tables of keys set over that scenario's."""

    # the loop's scenario: a shipped one by name or a file (relative to this one); none: this file's own loop
    scenario: str | None = None
    seed: Annotated[int, Field(ge=0, lt=2**63)] | None = None  # the loop's random streams; default: seed + its index
    plant: dict[str, Any] | None = None  # [plant] keys set over the loop scenario's, key by key
    controller: dict[str, Any] | None = None  # [controller] keys set over the loop scenario's
    scheme: dict[str, Any] | None = None  # [scheme] keys set over the loop scenario's
    disturbance: dict[str, Any] | None = None  # [plant.disturbance] keys set over the loop scenario's


class Clock(_Section):
    """[clock]: virtual time (as fast as the roles go) or real time (ticks held to the wall clock)."""

    mode: Literal["virtual", "realtime"] = "virtual"  # as fast as it goes, same digest; or ticks held to the wall clock
    # virtual time over Zenoh: run ahead in windows the channel and the trigger promise
    # (docs/distributed.md); false: every cycle of two ticks waits for its four hops
    windows: bool = True
    # realtime: the run kept real time when at most 1 % of its ticks were published later than
    # this after their due time t0 + k dt (p99 lateness); left out, dt: a tick late by a whole tick
    lateness_limit: Seconds | None = None

    def limit(self, dt: float) -> float:
        """The lateness a realtime run is held to (s): lateness_limit, or dt when left out."""
        return dt if self.lateness_limit is None else self.lateness_limit


class Record(_Section):
    """[record]: the MCAP recording a run writes (`ncs sim`, and `ncs up`'s recorder process)."""

    mcap: str | None = None  # path of the MCAP recording; {name}, {seed} and {stamp} are filled in
    # write the per-tick topics at every Nth tick only (and at every tick with a packet, a delivery or
    # a reception, and the last): a fraction of the messages, for a sweep's files (docs/performance.md);
    # `ncs analyze` re-simulates the ticks between from the recorded scenario and checks every
    # recorded tick against it bit for bit. Native linear plants in virtual time only
    every: Annotated[int, Field(ge=1, le=int(ENTRY_LIMIT))] = 1
    # replace a file already at the recording path (`--force`); without it, a run refuses to start
    # rather than overwrite any file, an earlier ncs recording too
    overwrite: bool = False

    @field_validator("mcap")
    @classmethod
    def _template(cls, v: str | None) -> str | None:
        if v is not None:
            check_record_template(v)
        return v


def check_record_template(template: str) -> None:
    """A recording path's rules, checked without filling it in (a format spec such as
    {seed:>999999999} would build the string it asks for): only the bare placeholders {name},
    {seed} and {stamp}, and a path the file system can create."""
    try:
        fields = [(f, spec, conv) for _, f, spec, conv in string.Formatter().parse(template) if f is not None]
    except ValueError:
        fields = [("{", None, None)]  # an unmatched brace
    for field, spec, conversion in fields:
        if field not in PLACEHOLDERS or spec or conversion:
            shown = "{" + field + (f"!{conversion}" if conversion else "") + (f":{spec}" if spec else "") + "}"
            raise ValueError(f"unknown or malformed placeholder {shown[:40]}; the placeholders are {{name}}, {{seed}} and "
                             "{stamp}, without format specs, conversions or attributes (write {{ and }} for braces)")
    parts = Path(template).parts
    if len(template) > MAX_PATH_CHARS or len(parts) > MAX_PATH_DEPTH:
        raise ValueError(f"the path must be at most {MAX_PATH_CHARS} characters and {MAX_PATH_DEPTH} folders deep "
                         f"(got {len(template)} characters, {len(parts)} folders)")
    if any(len(part) > MAX_NAME_CHARS for part in parts):
        raise ValueError(f"every folder and file name in the path must be at most {MAX_NAME_CHARS} characters")


@dataclass(frozen=True, kw_only=True)
class Origin:
    """Where a loaded scenario came from, as provenance: a recording keeps its text, and `ncs up`
    prints the command a remote role types. Nothing reads the file again: the validated value is
    what every run, sweep point and role gets."""

    source: str  # the path, or a shipped scenario's name, as given
    overrides: tuple[str, ...]  # the `--set` assignments applied to it
    text: str  # the file as written


class Scenario(_Section):
    """A validated scenario: what `ncs.load` gives and every run, sweep and report takes. Its
    sections, each a table of the TOML file (docs/scenario-keys.md lists every key):

    - name, duration (s), dt (s), seed, max_ticks: the run
    - plant: x' = A x + B u + w, native linear or an FMU, with its disturbance w
    - controller: the feedback u = -K x^ on the controller's estimate
    - scheme: the paper's event-triggered design, a baseline, or a user's "module:Class"
    - channel: the delay bound gamma, the delays, losses and acknowledgements
    - network: the network the loops share ("ideal": each loop its own channel)
    - clock: virtual or real time
    - record: the MCAP recording a run writes

    Change one with `ncs.with_overrides(sc, {"channel.gamma": 0.05})` (validated again); `ticks`
    is duration/dt, `origin` the file it was loaded from (None when built in Python)."""

    name: str = "scenario"  # names the run, its run id and its recording ({name})
    duration: Seconds = 5.0  # s of run time T; ticks = duration / dt
    dt: Seconds = 0.005  # s per tick: tick k is t_k = k dt
    seed: Annotated[int, Field(ge=0, lt=2**63)] = 1  # the random streams of disturbance and delays
    max_ticks: Annotated[int, Field(ge=1, le=int(ENTRY_LIMIT))] = MAX_TICKS  # raise it to run longer than duration/dt = 1e9 ticks
    plant: Plant
    controller: Controller
    scheme: Scheme = Scheme()
    channel: Channel = Channel()
    network: Network = Network()
    # the loops on the network, each a scenario's loop with overrides; none: network.loops copies of this one
    loop: list[LoopTable] = []
    clock: Clock = Clock()
    record: Record = Record()
    _origin: Origin | None = PrivateAttr(default=None)  # set by `load`: None for a scenario built in Python

    @property
    def origin(self) -> Origin | None:
        """Where it was loaded from (its file's text and the overrides applied); None when built in Python."""
        return self._origin

    def to_toml(self) -> str:
        """The scenario as a TOML file, every key with its resolved value (defaults filled in, a
        loaded file's paths as resolved at load): what `ncs show` prints and `ncs.save` writes,
        read back by `ncs.load` to an equal scenario (floats written to the last bit)."""
        import tomlkit  # only for writing: loading a scenario reads TOML with tomllib

        return tomlkit.dumps(self.model_dump(mode="json", exclude_none=True))

    def __eq__(self, other: object) -> bool:
        """Equal values are the same scenario, wherever each was loaded from."""
        return isinstance(other, Scenario) and self.__dict__ == other.__dict__

    @model_validator(mode="after")
    def _cross(self) -> Scenario:
        n, m = self.plant.n, self.plant.m
        K = self.controller.K
        if len(K) != m or any(len(row) != n for row in K):
            raise ValueError(f"controller.K: must be m x n = {m} x {n} (u = -K x^)")
        if not self.duration / self.dt <= self.max_ticks:
            raise ValueError(f"duration: duration/dt = {self.duration:g}/{self.dt:g} = {self.duration / self.dt:.3g} "
                             f"ticks is more than max_ticks = {self.max_ticks:g}; shorten duration, lengthen dt, or "
                             "set max_ticks = <ticks> at the top of the scenario if you mean it")
        if self.ticks < 1:
            raise ValueError("duration: must be at least one tick dt")
        if self.loop and self.network.loops != len(self.loop):
            raise ValueError(f"network.loops: {len(self.loop)} [[loop]] tables need network.loops = {len(self.loop)}")
        if self.record.every > 1 and (self.plant.kind != "linear" or self.clock.mode != "virtual"):
            raise ValueError("record.every: a recording of every Nth tick is replayed by re-simulating the run, which "
                             "needs a native linear plant (plant.kind = \"linear\") in virtual time (clock.mode = "
                             "\"virtual\"); record every tick (record.every = 1)")
        if not self.channel.gamma / self.dt <= self.max_ticks:
            raise ValueError(f"channel.gamma: gamma/dt = {self.channel.gamma / self.dt:.3g} ticks is more than "
                             f"max_ticks = {self.max_ticks:g}; gamma must be at most max_ticks dt")
        if self.channel.gamma < self.dt * (1 - 1e-9):
            raise ValueError(f"channel.gamma: must satisfy gamma >= dt = {self.dt} "
                             "(the channel delays by whole ticks, at least one)")
        if self.max_delay_ticks < 1:
            raise ValueError(f"channel.gamma: with scheme.localize = true must satisfy gamma >= 2 dt = "
                             f"{2 * self.dt} (the crossing is located up to one tick before it is sent)")
        if self.scheme.kind == "periodic":
            p = whole_ticks(self.scheme.period, self.dt)  # type: ignore[arg-type]
            if p is None or p < self.shortest_period_ticks:
                raise ValueError(
                    f"scheme.period: must be a whole number of ticks of at least (D + 1) dt = "
                    f"{self.shortest_period_ticks * self.dt:g} s (the largest delay D dt and the tick the "
                    "acknowledgement takes, so the controller can tell t_s from t_c and the sensor knows every "
                    "jump before its next sample)")
        if isinstance(self.channel.delay, UniformDelay) and self.delay_ticks(self.channel.delay.max) < 1:
            raise ValueError(f"channel.delay.max: must be at least {(2 if self.scheme.localize else 1) * self.dt:g} s "
                             "(one whole tick after the encoded t_s)")
        if self.channel.fixed is not None:
            d = whole_ticks(self.channel.fixed, self.dt)
            if d is None or not 1 <= d <= self.max_delay_ticks:
                raise ValueError(f"channel.fixed: must be a whole number of ticks from dt to "
                                 f"{self.max_delay_ticks * self.dt:g} s (so that t_c - t_s <= gamma)")
        return self

    @property
    def ticks(self) -> int:
        """The run's ticks, duration/dt."""
        return in_ticks(self.duration, self.dt)

    @property
    def max_delay_ticks(self) -> int:
        """Largest channel draw d (ticks) with t_c - t_s <= gamma for the encoded t_s.

        With in-tick localization the encoded t_s can lie up to one tick before the tick the
        packet leaves at, so the longest draw is one tick shorter (docs/paper.md)."""
        return self.delay_ticks(self.channel.gamma)

    @property
    def shortest_period_ticks(self) -> int:
        """The periodic baseline's shortest period, D + 1 ticks: a sample sent at tick k arrives at
        k + d <= k + D, so the controller finds t_s = jT from t_c when D < T/dt, and the sensor sees
        its acknowledgement at k + d + 1 <= k + D + 1, before it samples there (ncs.scheme.periodic)."""
        return self.max_delay_ticks + 1

    def delay_ticks(self, seconds: float) -> int:
        """The whole ticks d with t_c - t_s <= `seconds` for the encoded t_s: the rule gamma sets
        the longest draw by, and that a trace's delays and a `delay.max` are rounded by."""
        return in_ticks(seconds, self.dt, "down") - (1 if self.scheme.localize else 0)


# help(Scenario) opens with its sections, not pydantic's signature of every field's validators
Scenario.__signature__ = inspect.Signature(
    [inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY) for name in Scenario.model_fields])


def dotted_keys(model: type[BaseModel] = Scenario, prefix: str = "") -> list[str]:
    """Every leaf key of the scenario as `--set` names it (channel.gamma, plant.disturbance.kind)."""
    out = []
    for name, field in model.model_fields.items():
        tables = [a for a in (field.annotation, *get_args(field.annotation))
                  if isinstance(a, type) and issubclass(a, BaseModel)]
        out += [k for t in tables for k in dotted_keys(t, f"{prefix}{name}.")] if tables else [prefix + name]
    return out


def closest_key(key: str) -> str | None:
    """The scenario key a mistyped or half-given `key` most likely means ("gamma": channel.gamma)."""
    known = dotted_keys()
    same_leaf = [k for k in known if k.rsplit(".", 1)[-1] == key.rsplit(".", 1)[-1]]
    close = same_leaf or difflib.get_close_matches(key, known, n=1, cutoff=0.6)
    return close[0] if close else None


def _known_keys(model: type[BaseModel], loc: tuple[Any, ...]) -> list[str]:
    """The keys allowed at `loc` (the parent of an unknown key), for a "did you mean"."""
    current: Any = model
    for part in loc:
        field = current.model_fields.get(part) if isinstance(part, str) else None
        if field is None:
            return []
        annotation = field.annotation
        current = annotation if isinstance(annotation, type) and issubclass(annotation, BaseModel) else None
        if current is None:
            return []
    return list(current.model_fields)


def _describe(error: ErrorDetails, data: dict[str, Any]) -> str:
    loc = tuple(p for p in error["loc"] if p not in UNION_TAGS)
    path = [p for p in loc if isinstance(p, str)]
    key = ".".join(str(p) if isinstance(p, str) else f"[{p}]" for p in loc).replace(".[", "[")
    msg: str = error["msg"]
    if error["type"] == "extra_forbidden":
        known = _known_keys(Scenario, tuple(path[:-1]))
        close = difflib.get_close_matches(path[-1], known, n=1, cutoff=0.5)
        hint = f" (did you mean '{'.'.join(path[:-1] + close)}'?)" if close else ""
        allowed = f"; allowed here: {', '.join(known)}" if known else ""
        return f"{key}: unknown key{hint}{allowed}"
    if error["type"] == "missing":
        return f"{key}: required key is missing"
    msg = msg.removeprefix("Value error, ")
    if error["type"] == "value_error" and ":" in msg.split(" ")[0]:
        # a model-level rule names its own key ("A: must be ...")
        sub, _, rest = msg.partition(": ")
        key = f"{key}.{sub}" if key else sub
        return f"{key} = {_shown(_lookup(data, key))}: {rest}"
    if "input" in error and not isinstance(error["input"], dict):
        return f"{key} = {error['input']!r}: {msg}"
    return f"{key}: {msg}"


def keyed_error(sc: Scenario, key: str, message: str) -> ScenarioError:
    """An error found after validation (e.g. in the plant's FMU), worded as validation words its own."""
    return ScenarioError(f"{key} = {_shown(_lookup(sc.model_dump(), key))}: {message}")


def _shown(value: Any, most: int = 60) -> str:
    """A value as an error quotes it: a matrix of many rows is cut, so the rule stays in sight."""
    text = str(value)
    return text if len(text) <= most else f"{text[:most]}... ({len(text)} characters)"


def _lookup(data: dict[str, Any], dotted: str) -> Any:
    current: Any = data
    for part in dotted.split("."):
        if not isinstance(current, dict) or part not in current:
            return "(not set)"
        current = current[part]
    return current


def parse_override(assignment: str) -> tuple[list[str], Any]:
    """`channel.gamma=0.05` -> (["channel", "gamma"], 0.05); a value is read as TOML, else a string."""
    key, sep, raw = assignment.partition("=")
    if not sep or not key.strip():
        raise ScenarioError(f"--set {assignment!r}: expected KEY=VALUE, e.g. channel.gamma=0.05")
    with _nesting(f"--set {key.strip()}"):
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw
    return key.strip().split("."), value


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    for assignment in overrides:
        path, value = parse_override(assignment)
        _put(data, path, value, f"--set {assignment!r}")
    return data


def put(data: dict[str, Any], key: str, value: Any) -> None:
    """`value` as it is (no TOML text in between) at the dotted `key` of a scenario's tables."""
    _put(data, key.split("."), value, key)


def _put(data: dict[str, Any], path: list[str], value: Any, given: str) -> None:
    """`value` at the key `path` of the scenario's tables, tables made on the way; `given` names
    the assignment in the error of a key below a value that is not a table."""
    target = data
    for part in path[:-1]:
        target = target.setdefault(part, {})
        if not isinstance(target, dict):
            raise ScenarioError(f"{given}: {part} is not a table")
    target[path[-1]] = value


def _tables(sc: Scenario) -> dict[str, Any]:
    """The scenario's tables as a file would hold them: the values it sets (defaults left out, so a
    key set below an absent table reads as it would in the file), its paths as resolved at load."""
    return sc.model_dump(mode="json", exclude_defaults=True)


def with_values(sc: Scenario, values: Mapping[str, Any], source: str) -> Scenario:
    """The scenario with dotted keys set to values as they are (`{"channel.gamma": 0.05}`, no
    TOML text in between), validated once as a whole; `source` names it in an error."""
    data = _tables(sc)
    for key, value in values.items():
        put(data, key, value)
    return from_dict(data, source)


def overridden(sc: Scenario, overrides: Sequence[str]) -> Scenario:
    """The scenario with more `--set` assignments applied to its value, validated once; no file is
    read. A loaded scenario keeps its origin, with these assignments added to it."""
    if not overrides:
        return sc
    source = sc.origin.source if sc.origin is not None else sc.name
    out = from_dict(apply_overrides(_tables(sc), list(overrides)), source)
    if sc.origin is not None:
        out._origin = replace(sc.origin, overrides=(*sc.origin.overrides, *overrides))
    return out


def loop_scenarios(sc: Scenario) -> list[Scenario]:
    """The loops of a scenario on its network, each a scenario of one loop on its own (no [network],
    no [[loop]]): its [[loop]] tables, or else network.loops copies of its own loop; loop i's seed
    is seed + i unless its table gives one, its duration the scenario's (docs/network.md)."""
    base = sc.model_copy(update={"network": Network(), "loop": []})
    if not sc.loop:
        return [base.model_copy(update={"seed": sc.seed + i}) for i in range(sc.network.loops)]
    return [_loop_scenario(base, i, table) for i, table in enumerate(sc.loop)]


def _loop_scenario(base: Scenario, i: int, table: LoopTable) -> Scenario:
    where = f"loop[{i}]"
    start = base
    if table.scenario is not None:
        try:
            start = load(table.scenario)[0]
        except ScenarioError as exc:
            raise ScenarioError(f"{where}.scenario = {table.scenario!r}: {exc}") from None
    values: dict[str, Any] = {"duration": base.duration, "seed": base.seed + i if table.seed is None else table.seed,
                              "network": {}, "loop": []}
    for prefix, keys in (("plant", table.plant), ("controller", table.controller), ("scheme", table.scheme),
                         ("plant.disturbance", table.disturbance)):
        values.update({f"{prefix}.{key}": value for key, value in (keys or {}).items()})
    out = with_values(start, values, where)
    if out.dt != base.dt:
        raise ScenarioError(f"{where}.scenario = {table.scenario!r}: dt = {out.dt:g} s, not this scenario's "
                            f"dt = {base.dt:g} s (the loops share one network on one tick grid)")
    return out


def from_dict(data: dict[str, Any], source: str = "scenario") -> Scenario:
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        lines = [_describe(e, data) for e in exc.errors()]
        raise ScenarioError(f"{source}: " + "\n  ".join(lines)) from None


def with_scheme(sc: Scenario, source: str, **settings: Any) -> Scenario:
    """The scenario with some scheme keys changed, validated again as a whole."""
    data = sc.model_dump()
    data["scheme"].update(settings)
    return from_dict(data, source)


def locate(given: str | Path) -> Path:
    """The file a scenario argument names: the path itself when it exists, else the scenario ncs
    ships under that name (`pendulum` is ncs/shipped/scenarios/pendulum.toml)."""
    if Path(given).exists():
        return Path(given)
    found = shipped.scenario(str(given))
    if found is None:
        raise ScenarioError(f"{given}: cannot read the scenario (no such file), and ncs ships none of that name; "
                            f"the shipped scenarios are: {', '.join(shipped.scenario_names())}")
    return found


MCAP_MAGIC = b"\x89MCAP"  # how every MCAP file begins (its first byte is no UTF-8 text)


def read_file(path: str | Path) -> tuple[dict[str, Any], str]:
    """A scenario file's TOML as data, not yet validated, and the text it was read from; `path` may
    name a shipped scenario (see `locate`). A file ending in .json holds a scenario's JSON instead
    (`Scenario.model_dump_json()`, its lossless form: what a sweep hands `ncs up` for a point). A
    file that cannot be read or parsed raises a ScenarioError naming the scenario as it was given."""
    file = locate(path)
    try:
        with open_regular(file) as handle:  # a FIFO would block here forever
            raw = handle.read(MAX_FILE_BYTES + 1)
        text = raw.decode()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the scenario ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        if raw.startswith(MCAP_MAGIC):
            raise ScenarioError(f"{path}: this is a run's recording (MCAP), not a scenario; read it with "
                                f"`ncs analyze {path}` (in Python: ncs.open_recording)") from None
        raise ScenarioError(f"{path}: not a text file (byte {exc.start} is not UTF-8)") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(f"{path}: the scenario is larger than {MAX_FILE_BYTES // 2**20} MB; a scenario is a few kB")
    with _nesting(str(path)):
        if file.suffix == ".json":
            return _json_tables(path, text), text
        try:
            return tomllib.loads(text), text
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{path}: not valid TOML ({exc})") from None


def _json_tables(path: str | Path, text: str) -> dict[str, Any]:
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise ScenarioError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: a scenario's JSON is an object of its tables, as Scenario.model_dump_json() writes it")
    return data


@contextmanager
def _nesting(where: str) -> Iterator[None]:
    """tomllib reads nested arrays and tables by recursion: one nested past Python's recursion
    limit is refused as a scenario mistake, not a crash."""
    try:
        yield
    except RecursionError:
        raise ScenarioError(f"{where}: arrays or tables nested too deeply (a scenario nests a few levels)") from None


def load(path: str | Path, overrides: list[str] | None = None) -> tuple[Scenario, str]:
    """Read and validate a scenario file, or a shipped scenario given by name (see `locate`);
    returns the scenario and the text it was read from. Paths written in the file are resolved
    here, once, relative to the file; paths given with --set stay as given, relative to the working
    folder (where the user typed them). Nothing reads the file again."""
    path = Path(path)
    data, text = read_file(path)
    data = _paths_from(locate(path).absolute().parent, data)
    data = apply_overrides(data, overrides or [])
    sc = from_dict(data, str(path))
    sc._origin = Origin(source=str(path), overrides=tuple(overrides or ()), text=text)
    return sc, text


def _paths_from(folder: Path, data: dict[str, Any], confine: bool = True) -> dict[str, Any]:
    """A user's .fmu file (plant.fmu.path), delay trace (channel.trace), a [[loop]]'s scenario
    file (loop.scenario) and the recording (record.mcap) taken from `folder`; a shipped model
    (`fmus/<name>`) or trace (`traces/<name>`) is a name, not a path, and stays as it is. With
    `confine` (a scenario file's own paths) the recording must stay inside `folder` or the
    working folder."""
    loops = data.get("loop")
    for table in loops if isinstance(loops, list) else []:
        if isinstance(table, dict) and isinstance(table.get("scenario"), str) and table["scenario"].endswith(".toml"):
            table["scenario"] = str(folder / Path(table["scenario"]).expanduser())  # a name stays a name
    plant = data.get("plant")
    fmu = plant.get("fmu") if isinstance(plant, dict) else None
    if isinstance(fmu, dict) and isinstance(fmu.get("path"), str) and fmu["path"].endswith(".fmu"):
        fmu["path"] = str(folder / Path(fmu["path"]).expanduser())
    channel = data.get("channel")
    if isinstance(channel, dict) and isinstance(channel.get("trace"), str) and shipped.trace(channel["trace"]) is None:
        channel["trace"] = str(folder / Path(channel["trace"]).expanduser())
    record = data.get("record")
    if isinstance(record, dict) and isinstance(record.get("mcap"), str) and record["mcap"]:  # "": no recording
        record["mcap"] = _recording_inside(folder, record["mcap"]) if confine else str(folder / Path(record["mcap"]).expanduser())
    return data


def _recording_inside(folder: Path, given: str) -> str:
    """A scenario file's record.mcap, taken from `folder`, the scenario's: it must end up in that
    folder or the working folder, symlinks followed, or the file could make a run write anywhere
    the user can (`../victim/important.txt`); a path given on the command line goes anywhere."""
    path = folder / Path(given).expanduser()
    real = Path(os.path.realpath(path))
    if not any(real.is_relative_to(os.path.realpath(base)) for base in (folder, Path.cwd())):
        raise ScenarioError(f"record.mcap = {given!r}: a scenario file records inside its own folder or the working "
                            "folder; to record elsewhere, give the path on the command line (--record PATH)")
    return str(path)


def absolute_paths(sc: Scenario) -> Scenario:
    """The scenario with the paths given relative to the working folder (with --set, or in a dict)
    made absolute: a Dask worker, or `ncs up` of a sweep's point in a folder of its own, opens them
    from elsewhere. A file's own paths are absolute already (resolved at load, and its recording
    confined then); these are the user's own, so they go anywhere."""
    data = _tables(sc)
    resolved = _paths_from(Path.cwd(), copy.deepcopy(data), confine=False)
    return sc if resolved == data else from_dict(resolved, sc.name)
