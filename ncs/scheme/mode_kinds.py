"""The kinds of channel mode as types: each owns its packet coding, its estimate of z at a
reception, the limits a run of it is held to, and the paper's bounds for it.

- `RealMode` (Sections III-IV): triggers at |z| = J; bit 1 the sign, then the timing of t_s
  (Algorithms 1, 2); zbar by eq. ctrlapp1.
- `ComplexMode` (Section V): triggers at ||z|| = J; lambda bits quantise the phase of z(t_s), the
  rest carry the timing; zbar by eq. zbar-tc-estimate; a jump moves x^ by 2 Re(v zbar).
- `PeriodicMode` (the baseline, ncs.scheme.periodic): R bits every T, whatever z does.
- `NoTimingMode` (ncs.scheme.cells): the paper's trigger, but t_s travels in the bits, as the
  tolerance cells since the previous packet's; the decoder never uses t_c to learn it.
- `StampMode` (ncs.scheme.stamp): the same, t_s as a stamp on the run's clock [0, H).

A scheme (ncs.scheme.schemes) designs one of these per channel mode; a user's scheme may define
its own kind by subclassing `ChannelMode`, which registers it in `KINDS` by its `kind`, once the
class names a kind of `HELD_KINDS` to be held to (`held_as`) and its `rate_labels` (`check_kind`:
a class held to no row of the guarantee table is refused as it is made).

Everything the roles, the monitor and the report do differently by kind is a method here, so no
caller asks which kind a mode is to decide how to treat it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

from ncs.errors import ScenarioError
from ncs.numeric import exact
from ncs.scheme import cells, coding, periodic, stamp, theory
from ncs.scheme.modes import Mode
from ncs.scheme.recovery import PeriodicRecovery, Recovery

KINDS: dict[str, type[ChannelMode]] = {}  # every kind of mode by its name, filled as each class is made
# the kinds the one guarantee table (ncs.verdict.guarantees) has rows for: a mode is held to one of them
HELD_KINDS = ("real", "complex", "periodic", "no-timing", "no-timing-stamp")


def mode_norm(z: complex) -> float:
    """|z| (||z|| for a complex mode), from exactly rounded operations only."""
    return abs(z) if isinstance(z, float) else exact.modulus(z)


@dataclass(frozen=True)
class Limits:
    """The bounds one channel mode is held to, each computed once from the paper's formula."""

    z: float  # |z(t_k)| at every tick: Lemma lem:uperboundz; the baseline: its quantizer's error bound
    post: float  # |z(t_c+)| at every reception: rho0 J, eq. eq:jump-upp-suffpart (eq:jump-upp-HD)
    inter_event: float  # t_s^{k+1} - t_s^k: Lemma le:mine; 0 for the baseline, which samples every T
    delay: float  # t_c - t_s of every packet: gamma, eq. gammma
    # (how much earlier, how much later than t_s) q(t_s) may be, for a kind that holds it
    # (no-timing: its cell, eq. nt-tol; no-timing-stamp: H/2^g either way, eq. nt-stamp)
    stamp: tuple[float, float] = (math.inf, math.inf)
    cycle: float = 0.0  # t_s^{k+1} - t_s^k: ncs.scheme.cycle's bound; 0 for the baseline
    cycle_off: str = ""  # why the run is not held to that bound (ncs.scheme.cycle.hypotheses_fail)


@dataclass(frozen=True, kw_only=True)
class ChannelMode:
    """One mode that uses the channel, designed as the paper's scalar plant."""

    kind: ClassVar[str]
    # the kind whose rows of the guarantee table (ncs.verdict.guarantees) the mode is held to, one of
    # HELD_KINDS; None: its own kind, which must then be one of them
    held_as: ClassVar[str | None] = None
    event_triggered: ClassVar[bool] = True  # sends when z reaches J (eq. eq:ets), not on a schedule
    # the labels, among `bounds()`, of (the sufficient rate, the necessary rate, the data-rate
    # theorem's rate) a sweep sets beside R_s; None where the paper gives the kind none
    rate_labels: ClassVar[tuple[str | None, str | None, str]]

    slot: int  # position among the channel modes (the packet's mode id)
    mode: Mode
    A: float  # Re(lambda): the paper's A for a real mode, Re(A) for a complex one
    omega: float  # Im(lambda), 0 for a real mode
    # floats for a real mode, complex numbers for a complex one
    vector: tuple[complex, ...]  # column of P: a jump zbar moves x^ by vector * zbar (2 Re(.) if complex)
    row: tuple[complex, ...]  # row of P^-1: s_i = row . x
    M: float  # the disturbance bound the design uses
    M_true: float  # the largest |(P^-1 w)_i| over |w_j| <= M: what the mode can actually see
    phase_bits: int  # lambda of Section V; 0 for a real mode (its sign bit is bit 1)
    J: float
    J_floor: float  # the paper's lower bound on J
    g: int  # bits per packet
    g_paper: int  # the paper's packet size: eq. efkfek!!!45hgree, or eq. SufiHDpacket if complex
    rho0: float
    b: float
    gamma: float
    recovery: Recovery | PeriodicRecovery | None = None  # the recovery packet after a give-up (ncs.scheme.recovery); None: none

    def __init_subclass__(cls, **kwargs: object) -> None:
        """A class that names its own `kind` is a kind of mode every reader can look up (KINDS), once
        it is held to rows of the guarantee table and says which bounds a sweep sets beside R_s; a
        class that breaks one of these rules is refused as it is made (a ScenarioError naming it)."""
        super().__init_subclass__(**kwargs)
        check_kind(cls)
        if "kind" in cls.__dict__:
            KINDS[cls.kind] = cls

    @property
    def label(self) -> str:
        """What a reader must know beside the kind's name to read its numbers ("" for most kinds)."""
        return ""

    @property
    def guarantee_kind(self) -> str:
        """The kind the guarantee table lists the mode's rows under."""
        return self.held_as or self.kind

    @property
    def is_complex(self) -> bool:
        """The mode's eigenvalue has an imaginary part (Section V of the paper)."""
        return self.omega != 0

    @property
    def eigenvalue(self) -> complex:
        """The mode's eigenvalue, A + i omega."""
        return complex(self.A, self.omega)

    @property
    def jump_vector(self) -> tuple[complex, ...]:
        """What x^ moves by per unit of zbar: the eigenvector (a float one for a real mode)."""
        return tuple(c.real for c in self.vector)

    def longest(self, horizon: float) -> int:
        """The longest packet the mode sends in a run of `horizon` s while the paper's assumptions
        hold: g, for a code of fixed size (what a shared network's bound counts: ncs.network)."""
        return self.g

    def due(self, tick: int, z: complex, waiting: bool) -> bool:
        """Whether the sensor sends at `tick`, seeing the error `z`, with a packet still on its way
        when `waiting`: eq. eq:ets, |z| = J once the last packet is in."""
        return not waiting and mode_norm(z) >= self.J

    def schedule(self) -> int:
        """Ticks between samples of a time-triggered mode; 0 for an event-triggered one."""
        return 0

    def sample_period(self) -> float | None:
        """The seconds between samples of a time-triggered mode; None for an event-triggered one."""
        return None

    def range(self, tick: int) -> float:
        """The range z(t_s) must lie in at the sample of `tick` (a quantizer's); inf without one."""
        return math.inf

    def shift(self, zbar: complex | float) -> tuple[float, ...]:
        """What a jump by `zbar` adds to x^ (eq. eq:jumpst): the eigenvector times zbar, in float
        arithmetic for a real mode."""
        return tuple(v.real * float(zbar.real) for v in self.jump_vector)

    def encode(self, z_s: complex, t_s: float, tick: int) -> str:
        """The packet's bits for the error `z_s` at the event time `t_s`, sent at `tick` (Algorithm 1)."""
        raise NotImplementedError

    def decoded_time(self, bits: str, t_c: float) -> float:
        """q(t_s) as the decoder finds it from the packet's `bits` at its arrival `t_c` (Algorithm 2)."""
        raise NotImplementedError

    def zbar(self, bits: str, tick: int, dt: float) -> complex | float:
        """The controller's estimate of z(t_c), t_c = `tick` `dt`, from the packet's `bits` and t_c alone."""
        raise NotImplementedError

    def largest_jump(self, delay: float) -> float | None:
        """The largest |zbar| a reception of a packet of the paper's size with t_c - t_s <= `delay` can
        make, while the delays hold (ncs.scheme.no_return); None for a kind whose jumps are not bounded so."""
        return None

    def _recovered(self, bits: str, tick: int) -> complex | float | None:
        """zbar of a recovery packet (ncs.scheme.recovery); None for a packet of the paper's size."""
        if self.recovery is None or not self.recovery.is_recovery(bits):
            return None
        return self.recovery.zbar(bits, tick)

    def _recovered_time(self, bits: str, t_c: float) -> float | None:
        """t_s of a recovery packet, exactly; None for a packet of the paper's size."""
        rec = self.recovery
        if rec is None or not rec.is_recovery(bits):
            return None
        return rec.sent_tick(bits, round(t_c / rec.dt)) * rec.dt

    # A kind whose code refers to the packets before (the no-timing scheme's cells) keeps what its
    # decoder must remember in one integer, `memory`, which both ends hold alike (ncs.roles.estimator):
    # 0 at the start, `remember` after every delivery (with the tick it was received at, which a
    # no-timing recovery packet's s is found from). A kind without memory ignores it: these
    # four are what every role calls, and by default they are encode, decoded_time and zbar.
    def encode_after(self, memory: int, z_s: complex, t_s: float, tick: int) -> str:
        """`encode` of `z_s`, `t_s`, `tick`, for a decoder that remembers `memory`."""
        return self.encode(z_s, t_s, tick)

    def decoded_time_after(self, memory: int, bits: str, t_c: float) -> float:
        """`decoded_time` of `bits` at `t_c`, for a decoder that remembers `memory`."""
        return self.decoded_time(bits, t_c)

    def zbar_after(self, memory: int, bits: str, tick: int, dt: float) -> complex | float:
        """`zbar` of `bits` at `tick` (`dt` s each), for a decoder that remembers `memory`."""
        return self.zbar(bits, tick, dt)

    def remember(self, memory: int, bits: str, tick: int) -> int:
        """What the decoder remembers once it has decoded `bits` received at `tick`, having remembered `memory`."""
        return memory

    def limits(self) -> Limits:
        """What a run of the mode is held to (Limits): |z| <= Lemma lem:uperboundz's bound, |z(t_c+)|
        <= rho0 J, events at least Lemma le:mine's time apart, delays within gamma."""
        return Limits(theory.error_bound(self.A, self.J, self.M, self.gamma).value, self.rho0 * self.J,
                      theory.inter_event_lower(self.A, self.J, self.M, self.rho0).value, self.gamma)

    def bounds(self) -> list[theory.Bound]:
        """Every bound of the paper for the mode, with its validity."""
        raise NotImplementedError


def check_kind(cls: type[ChannelMode]) -> None:
    """A kind of mode names itself, is held to a kind the guarantee table has rows for, and gives its
    rate labels as (sufficient or None, necessary or None, data-rate)."""
    name = f"{cls.__module__}.{cls.__qualname__}"
    kind = getattr(cls, "kind", None)
    if not (isinstance(kind, str) and kind):
        raise ScenarioError(f"{name}: a ChannelMode subclass sets kind, its name (a non-empty string, e.g. "
                            f'kind: ClassVar[str] = "sign-only"); it has {kind!r}')
    held = cls.held_as or kind
    if held not in HELD_KINDS:
        known = ", ".join(f'"{k}"' for k in HELD_KINDS)
        raise ScenarioError(f"{name}: held_as = {cls.held_as!r} names no kind of the guarantee table, so the mode "
                            f"would be held to nothing; set held_as to the kind whose rows it meets: one of {known}")
    labels = getattr(cls, "rate_labels", None)
    if not (isinstance(labels, tuple) and len(labels) == 3 and isinstance(labels[2], str)
            and all(x is None or isinstance(x, str) for x in labels[:2])):
        raise ScenarioError(f"{name}: rate_labels = {labels!r}; give three bound labels of its bounds(): (the "
                            "sufficient rate or None, the necessary rate or None, the data-rate theorem's rate)")


@dataclass(frozen=True, kw_only=True)
class RealMode(ChannelMode):
    kind: ClassVar[str] = "real"
    rate_labels: ClassVar[tuple[str | None, str | None, str]] = ("inftranrate", "necessT", "A/ln2")

    def encode(self, z_s: complex, t_s: float, tick: int) -> str:
        return coding.encode_real(z_s.real, t_s, self.g, self.b, self.gamma)

    def decoded_time(self, bits: str, t_c: float) -> float:
        """A sign-only packet is taken as sent at t_c, the time its jump assumes."""
        if (recovered := self._recovered_time(bits, t_c)) is not None:
            return recovered
        q = coding.decode_real(bits, t_c, self.b, self.gamma)[1]
        return t_c if q is None else q

    def zbar(self, bits: str, tick: int, dt: float) -> float:
        """eq. ctrlapp1: sign(z(t_s)) J e^{A (t_c - q(t_s))}, or +-J for a sign-only packet."""
        if (recovered := self._recovered(bits, tick)) is not None:
            return recovered.real  # a real mode's code jumps along the real line
        t_c = tick * dt
        sign, q = coding.decode_real(bits, t_c, self.b, self.gamma)
        return sign * self.J if q is None else sign * self.J * exact.exp(self.A * (t_c - q))

    def largest_jump(self, delay: float) -> float:
        """J for a sign-only packet; else J e^{A (delay + b gamma / 2^(g-1))} (eq. Quntrulesuff1)."""
        if self.g == 1:
            return self.J
        return self.J * exact.exp(self.A * (delay + coding.timing_error_bound(self.g, self.b, self.gamma)))

    def bounds(self) -> list[theory.Bound]:
        A, J, M, rho0, b, gamma = self.A, self.J, self.M, self.rho0, self.b, self.gamma
        return [
            theory.inter_event_lower(A, J, M, rho0),
            theory.trigger_rate_upper(A, J, M, rho0),
            theory.packet_size_real(A, J, M, rho0, b, gamma),
            theory.packet_size_integer(A, J, M, rho0, b, gamma),
            theory.sufficient_rate(A, J, M, rho0, b, gamma),
            theory.sufficient_rate_integer(A, J, M, rho0, self.g),
            theory.error_bound(A, J, M, gamma),
            theory.necessary_packet_size(A, J, M, gamma),
            theory.necessary_trigger_rate(A, J, M, gamma),
            theory.necessary_rate(A, J, M, gamma),
            theory.necessary_rate_any_policy(A, J, M, gamma),
            theory.data_rate_real(A),
        ]


@dataclass(frozen=True, kw_only=True)
class ComplexMode(ChannelMode):
    kind: ClassVar[str] = "complex"
    rate_labels: ClassVar[tuple[str | None, str | None, str]] = ("inftranratecomplex", None, "2ReA/ln2")

    @property
    def jump_vector(self) -> tuple[complex, ...]:
        """A complex mode and its conjugate move x^ by v zbar + conj(v zbar) = 2 Re(v zbar)."""
        return tuple(2 * c for c in self.vector)

    def shift(self, zbar: complex | float) -> tuple[float, ...]:
        return tuple((v * zbar).real for v in self.jump_vector)

    def encode(self, z_s: complex, t_s: float, tick: int) -> str:
        return coding.encode_complex(complex(z_s), t_s, self.g, self.phase_bits, self.b, self.gamma)

    def decoded_time(self, bits: str, t_c: float) -> float:
        if (recovered := self._recovered_time(bits, t_c)) is not None:
            return recovered
        return coding.decode_complex(bits, self.phase_bits, t_c, self.b, self.gamma)[1]

    def zbar(self, bits: str, tick: int, dt: float) -> complex:
        """eq. zbar-tc-estimate: e^{A (t_c - q(t_s))} J e^{i phi_q}; a recovery packet's own jump."""
        if (recovered := self._recovered(bits, tick)) is not None:
            return complex(recovered)
        t_c = tick * dt
        phase, q = coding.decode_complex(bits, self.phase_bits, t_c, self.b, self.gamma)
        return exact.cexp(self.eigenvalue * (t_c - q)) * self.J * exact.cexp(1j * phase)

    def largest_jump(self, delay: float) -> float:
        """J e^{Re(A) (delay + b gamma / 2^(g - lambda))} (eq. Quntrulesuff1C)."""
        error = coding.timing_error_bound(self.g, self.b, self.gamma, self.phase_bits)
        return self.J * exact.exp(self.A * (delay + error))

    def bounds(self) -> list[theory.Bound]:
        """Section V: Remark akhar12 carries the triggering bounds over with Re(A)."""
        A, J, M, rho0, b, gamma = self.A, self.J, self.M, self.rho0, self.b, self.gamma
        zeta = theory.zeta_for(self.omega, b, gamma, self.g, self.phase_bits)
        g_bar = theory.packet_size_complex(A, J, M, rho0, b, gamma, self.phase_bits, zeta)
        return [
            theory.inter_event_lower(A, J, M, rho0),
            theory.trigger_rate_upper(A, J, M, rho0),
            g_bar,
            theory.packet_size_complex_integer(A, self.omega, J, M, rho0, b, gamma, self.phase_bits),
            theory.sufficient_rate_complex(A, J, M, rho0, g_bar.value),
            theory.sufficient_rate_integer(A, J, M, rho0, self.g),
            theory.error_bound(A, J, M, gamma),
            theory.data_rate_complex(A),
        ]


@dataclass(frozen=True, kw_only=True)
class PeriodicMode(ChannelMode):
    """The periodic baseline: R = g bits every `period` ticks (T s), no threshold (J = inf)."""

    kind: ClassVar[str] = "periodic"
    event_triggered: ClassVar[bool] = False
    rate_labels: ClassVar[tuple[str | None, str | None, str]] = ("periodic R/T", None, "A/ln2")

    period: int  # ticks between samples
    shortest_period: float  # s: the floor of T, (D + 1) dt (ncs.scheme.periodic, Scenario.shortest_period_ticks)
    quantizer: periodic.Quantizer

    @property
    def label(self) -> str:
        return f"T >= (D + 1) dt = {self.shortest_period:g} s"

    def due(self, tick: int, z: complex, waiting: bool) -> bool:
        """On its schedule, whatever z does."""
        return tick % self.period == 0

    def schedule(self) -> int:
        return self.period

    def sample_period(self) -> float:
        return self.quantizer.T

    def encode(self, z_s: complex, t_s: float, tick: int) -> str:
        return self.quantizer.encode(z_s.real, tick // self.period)

    def decoded_time(self, bits: str, t_c: float) -> float:
        """No timing bits: taken as sent at t_c, the time its jump assumes (a recovery packet: jT)."""
        if (recovered := self._recovered_time(bits, t_c)) is not None:
            return recovered
        return t_c

    def zbar(self, bits: str, tick: int, dt: float) -> float:
        """t_s = jT is the last sample (T exceeds every delay), so zbar(t_c) = e^{A (t_c - jT)}
        times the centre of the quantizer cell; a recovery packet's centre of its own cell."""
        if (recovered := self._recovered(bits, tick)) is not None:
            return recovered.real
        j = tick // self.period
        return self.quantizer.decode(bits, j) * exact.exp(self.A * (tick - j * self.period) * dt)

    def range(self, tick: int) -> float:
        """The quantizer's range at the sample of `tick`: a z beyond it overflows."""
        return self.quantizer.range(tick // self.period)

    def limits(self) -> Limits:
        """What a run of the mode is held to (Limits): |z| <= Lemma lem:uperboundz's bound, |z(t_c+)|
        <= rho0 J, events at least Lemma le:mine's time apart, delays within gamma."""
        return Limits(periodic.worst_error(self.quantizer, self.gamma), math.inf, 0.0, self.gamma)

    def bounds(self) -> list[theory.Bound]:
        A, M, q = self.A, self.M, self.quantizer
        L_star = periodic.stationary_range(A, M, q.T, q.R)
        return [
            theory.Bound(name="stationary range L*", equation="periodic L*", value=L_star, unit=""),
            theory.Bound(name="estimation error |z|, upper", equation="periodic |z|",
                         value=periodic.worst_error(q, self.gamma), unit=""),
            theory.Bound(name="rate R/T", equation="periodic R/T", value=q.R / q.T, unit="bit/s",
                         conditions=(theory.Condition("R/T > A/ln 2 (e^(AT) < 2^R)", math.exp(A * q.T) < 2**q.R),)),
            theory.Bound(name="shortest period T, (D + 1) dt", equation=periodic.EQ_FLOOR,
                         value=self.shortest_period, unit="s",
                         conditions=(theory.Condition(f"T = {q.T:g} s >= (D + 1) dt", q.T >= self.shortest_period),)),
            theory.data_rate_real(A),
        ]


@dataclass(frozen=True, kw_only=True)
class StampMode(ChannelMode):
    """The paper's trigger without its timing code: bit 1 the sign, then g - 1 bits stamp t_s on
    the run's clock [0, horizon) (ncs.scheme.stamp); the decoder reads q(t_s) from them alone.
    Its packet grows with the horizon: it has no R_s on an unbounded one."""

    kind: ClassVar[str] = "no-timing-stamp"
    rate_labels: ClassVar[tuple[str | None, str | None, str]] = (stamp.EQ_RATE, None, "A/ln2")

    horizon: float  # H: the run's duration, the span of the shared clock a stamp covers

    @property
    def label(self) -> str:
        return f"stamp over H = {self.horizon:g} s"

    def encode(self, z_s: complex, t_s: float, tick: int) -> str:
        return stamp.encode(z_s.real, t_s, self.g, self.horizon)

    def decoded_time(self, bits: str, t_c: float) -> float:
        """q(t_s) from the stamp: t_c is not looked at (but for a recovery packet's)."""
        if (recovered := self._recovered_time(bits, t_c)) is not None:
            return recovered
        return stamp.decode(bits, self.horizon)[1]

    def zbar(self, bits: str, tick: int, dt: float) -> float:
        """eq. ctrlapp1 with the stamp's q: sign J e^{A (t_c - q)}."""
        if (recovered := self._recovered(bits, tick)) is not None:
            return recovered.real  # a real mode's code jumps along the real line
        sign, q = stamp.decode(bits, self.horizon)
        return sign * self.J * exact.exp(self.A * (tick * dt - q))

    def largest_jump(self, delay: float) -> float:
        """J e^{A (delay + H/2^g)}: the stamp's q lies within its resolution of t_s."""
        return self.J * exact.exp(self.A * (delay + stamp.resolution(self.g, self.horizon)))

    def limits(self) -> Limits:
        event = super().limits()
        resolution = stamp.resolution(self.g, self.horizon)
        return replace(event, stamp=(resolution, resolution))

    def bounds(self) -> list[theory.Bound]:
        A, J, M, rho0, gamma = self.A, self.J, self.M, self.rho0, self.gamma
        return [
            theory.inter_event_lower(A, J, M, rho0),
            theory.trigger_rate_upper(A, J, M, rho0),
            stamp.packet_size(A, J, M, rho0, gamma, self.horizon),
            stamp.sufficient_rate(A, J, M, rho0, self.g),
            theory.error_bound(A, J, M, gamma),
            theory.data_rate_real(A),
        ]


@dataclass(frozen=True, kw_only=True)
class NoTimingMode(ChannelMode):
    """The paper's trigger without its timing code and without a horizon: bit 1 the sign, then the
    tolerance cells t_s lies past the first one it can lie in, Elias-coded (ncs.scheme.cells);
    the decoder finds q(t_s) from the bits and what it remembers of the packets before. g is its
    shortest packet; a packet's size grows with the time since the one before, never with the run."""

    kind: ClassVar[str] = "no-timing"
    rate_labels: ClassVar[tuple[str | None, str | None, str]] = (cells.EQ_RATE, None, "A/ln2")

    grid: cells.Cells  # the mode's tolerance cells

    def encode_after(self, memory: int, z_s: complex, t_s: float, tick: int) -> str:
        return self.grid.encode(z_s.real, t_s, memory)

    def decoded_time_after(self, memory: int, bits: str, t_c: float) -> float:
        """q(t_s) from the cell count and the memory: t_c is not looked at (but for a recovery
        packet's s, found from s mod D as a real mode's)."""
        if (recovered := self._recovered_time(bits, t_c)) is not None:
            return recovered
        return self.grid.decode(bits, memory)[1]

    def zbar_after(self, memory: int, bits: str, tick: int, dt: float) -> float:
        """eq. ctrlapp1 with the cell's q: sign J e^{A (t_c - q)}; a recovery packet's own jump."""
        if (recovered := self._recovered(bits, tick)) is not None:
            return recovered.real  # a real mode's code jumps along the real line
        sign, q, _ = self.grid.decode(bits, memory)
        return sign * self.J * exact.exp(self.A * (tick * dt - q))

    def largest_jump(self, delay: float) -> float:
        """J e^{A (delay + early)}: the cell is decoded exactly whatever the channel did, and its q is
        at most `early` before t_s (eq. nt-tol); J when one cell holds every t_s (A = 0)."""
        return self.J if math.isinf(self.grid.width) else self.J * exact.exp(self.A * (delay + self.grid.early))

    def remember(self, memory: int, bits: str, tick: int) -> int:
        """After a recovery packet sent at tick s (found from `tick`, as its jump finds it), the cell
        of s dt plus skip: it left |z(t_c+)| <= rho0 J, so Lemma le:mine puts the next t_s at least
        tau later (docs/no-timing.md section 8); after any other, its cell plus skip."""
        rec = self.recovery
        if rec is None or not rec.is_recovery(bits):
            return self.grid.remember(bits, memory)
        if math.isinf(self.grid.width):
            return memory
        return self.grid.cell(rec.sent_tick(bits, tick) * rec.dt) + self.grid.skip

    def longest(self, horizon: float) -> int:
        """A packet grows with the time since its predecessor (ncs.scheme.cells.Cells.longest)."""
        return self.grid.longest(horizon)

    def limits(self) -> Limits:
        """What a run of the mode is held to (Limits): |z| <= Lemma lem:uperboundz's bound, |z(t_c+)|
        <= rho0 J, events at least Lemma le:mine's time apart, delays within gamma."""
        return replace(super().limits(), stamp=(self.grid.early, self.grid.late))

    def bounds(self) -> list[theory.Bound]:
        A, J, M, rho0, gamma = self.A, self.J, self.M, self.rho0, self.gamma
        return [
            theory.inter_event_lower(A, J, M, rho0),
            theory.trigger_rate_upper(A, J, M, rho0),
            *cells.bounds(A, J, M, rho0, gamma),
            theory.error_bound(A, J, M, gamma),
            theory.data_rate_real(A),
        ]
