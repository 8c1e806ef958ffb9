"""What the sensor can promise about its next packets, and the check that it keeps its word.

A conservative parallel simulation runs ahead as far as its lookahead; the 1-tick edges of
`ncs.roles.dataflow` say little, but the scheme knows more (docs/distributed.md, "Windows"):
between its packets a channel mode's error evolves, whatever u is, as

    z_{k+1} = e^{lam dt} z_k + ((e^{lam dt} - 1)/lam) (P^-1 w_k)_i,   |(P^-1 w_k)_i| <= M_i

(x and x^ see the same u, and a jump of another mode moves x^ along a vector row_i ignores), so
from z_k the sensor knows the earliest tick at which |z| could reach J (eq. eq:ets): until then
it sends nothing on that mode. Where the plant's disturbance is open loop (a seeded stream that
looks at the tick alone, ncs.plants.disturbance), the promise replays that stream instead of its
bound: w_k is known ahead, so z_{k+j} is known to roundoff (and to a declared model error), and
the promise reaches the tick before the mode's next packet. The replay serves the promise only:
the sensor's frames never see it, and every tick the check holds it to the plant's own w.

A mode with a packet in flight sends nothing until the acknowledgement (the channel, which
knows the delivery tick, turns that into a tick); the periodic baseline samples on its schedule.
The promise travels sensor -> channel only: the controller sees bits and arrival ticks, never |z|.

Past the paper's channel (docs/channel.md) a mode whose packet is lost or late is given up D + 1
ticks after it left, and a packet given up may still arrive and move z: the channel, which knows
both, ends a blocked mode's promise at the give-up tick and a free mode's at such a delivery.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

from ncs.errors import RunError
from ncs.numeric import exact
from ncs.numeric.linmap import compile_dot
from ncs.plants import disturbance
from ncs.roles.frames import SensorFrame
from ncs.scheme.design import Design
from ncs.scheme.mode_kinds import mode_norm

BLOCKED = -1  # a mode's promise "nothing until my packet in flight is acknowledged"
WINDOW_MAX = 1000  # ticks a promise reaches ahead at most: bounds a window's message and the roundoff it rests on
# slack on the per-tick bound, for roundoff in z = row (x - x^): relative to J, and to the state's size
SLACK_J = 1e-9
SLACK_STATE = 1e-11


class PromiseBroken(RunError):
    """A promise a window rests on did not hold: the run stops rather than differ from `ncs sim`."""


@dataclass(frozen=True)
class ModeFlow:
    """How one channel mode's error can move per tick: |z_{k+1} - e z_k| <= c, |e| = a."""

    slot: int
    e: complex | float  # e^{lam dt}, a float for a real mode
    a: float  # |e^{lam dt}| = e^{Re(lam) dt}
    log_a: float  # Re(lam) dt
    c: float  # bound on the disturbance's (and a declared model error's) share of one tick
    J: float
    period: int  # the periodic baseline's sampling period in ticks; 0: event-triggered
    row_norm: float  # sum |row_i|: scales the roundoff slack with the state
    model_error: float  # a declared model error's share of c alone (0 for the linear plant)
    # w_k -> its share of z_{k+1} - e z_k, (row_i Wd) w_k: how a replayed disturbance moves z
    share: Callable[[Sequence[float]], complex]


def windows_off_reason(design: Design) -> str | None:
    """Why the sensor promises nothing beyond its last tick (None: it can)."""
    sc = design.scenario
    if not sc.clock.windows:
        return "clock.windows = false"
    if sc.plant.kind == "fmu" and (sc.plant.fmu is None or sc.plant.fmu.model_error_bound is None):
        return ("an FMU is not the linear model the promises rest on; declare plant.fmu.model_error_bound "
                "to run in windows (checked every tick)")
    return None


def flows(design: Design) -> tuple[ModeFlow, ...]:
    """Each channel mode's one-tick flow, its disturbance bound plus any declared model error."""
    sc = design.scenario
    fmu = sc.plant.fmu
    model_error = fmu.model_error_bound if sc.plant.kind == "fmu" and fmu is not None else None
    dt = design.dt
    law = disturbance.law(design)  # the largest |(P^-1 w)_i| its w produces, per mode: its mode_bound
    out = []
    for cm in design.channel_modes:
        lam = cm.eigenvalue
        e: complex | float = exact.cexp(lam * dt) if cm.is_complex else exact.exp(cm.A * dt)
        g = (exact.modulus((e - 1) / lam) if cm.is_complex else abs((e.real - 1) / cm.A)) if lam != 0 else dt
        c = g * law.mode_bound(cm) * (1 + SLACK_J) + (model_error or 0.0)
        period = cm.schedule()
        Wd = design.model.Wd
        share = compile_dot([sum(r * Wd[j][k] for j, r in enumerate(cm.row)) for k in range(len(Wd[0]))])
        out.append(ModeFlow(cm.slot, e, exact.exp(cm.A * dt), cm.A * dt, c, cm.J, period,
                            sum(abs(r) for r in cm.row), model_error or 0.0, share))
    return tuple(out)


class Replay:
    """The plant's open-loop disturbance stream drawn a second time, from the same seed, ahead of
    the run: `at(k)` is the w the plant draws at tick k (a second ncs.plants.disturbance.law, called
    once per tick in tick order as the plant calls it). Ticks before `forget(k)`'s are let go."""

    def __init__(self, draw: disturbance.Draw) -> None:
        self._draw = draw
        self._first = 0  # the tick of _ahead[0]
        self._ahead: deque[tuple[float, ...]] = deque()

    def at(self, tick: int) -> tuple[float, ...]:
        ahead = self._ahead
        while self._first + len(ahead) <= tick:
            ahead.append(self._draw(self._first + len(ahead), (), {}))
        return ahead[tick - self._first]

    def forget(self, tick: int) -> None:
        ahead = self._ahead
        while ahead and self._first < tick:
            ahead.popleft()
            self._first += 1


def replay_for(design: Design) -> Replay | None:
    """The plant's disturbance as a replay, where it is one: a law known ahead, on the state (None
    for one that watches the loop, the closed-loop adversary's, whose w depends on the run, and for
    w entering with u, where the state sees the FMU's nonlinear B)."""
    law = disturbance.law(design)  # its own stream, from the seed the plant's starts from
    if not law.known_ahead or design.scenario.plant.w_through_u:
        return None
    return Replay(law.draw)


class _Tube:
    """One mode's z predicted from a known z_b and the replayed w: for each tick k from b on, the
    centre z^_k and a radius S_k with |z_k - z^_k| <= S_k, whatever the roundoff (and the model
    error) per tick up to `u` did: z^_{k+1} = e z^_k + share(w_k), S_{k+1} = a S_k + u."""

    __slots__ = ("first", "points", "stuck", "u")

    def __init__(self, tick: int, z: complex, u: float) -> None:
        self.first = tick  # the tick of points[0]
        self.points: deque[tuple[complex, float]] = deque([(z, 0.0)])
        self.u = u
        self.stuck = False  # the next tick may reach J: extending stops there

    @property
    def last(self) -> int:
        return self.first + len(self.points) - 1

    def holds(self, tick: int, z: complex) -> bool:
        """Whether the real z of `tick` lies in the tube (then every later tick's does too, the
        per-tick moves staying within u): an event since the tube was made (a reception's jump)
        puts it out."""
        if not self.first <= tick <= self.last:
            return False
        points = self.points
        while self.first < tick:
            points.popleft()
            self.first += 1
        centre, radius = points[0]
        return abs(z - centre) <= radius

    def extend(self, f: ModeFlow, replay: Replay, target: float, through: int) -> int:
        """Extend the tube through `through` or to the tick before the first one whose bound
        |z^| + S reaches `target`; the last tick it shows below it."""
        points, e, a, u, share = self.points, f.e, f.a, self.u, f.share
        centre, radius = points[-1]
        k = self.last
        while not self.stuck and k < through:
            centre, radius = e * centre + share(replay.at(k)), a * radius + u
            if abs(centre) + radius >= target:
                self.stuck = True
                break
            points.append((centre, radius))
            k += 1
        return k


def quiet_ticks(r: float, f: ModeFlow, slack: float) -> int:
    """How many ticks after one with |z| = r certainly keep |z| < J, at most WINDOW_MAX.

    After j ticks |z| <= a^j r + c (a^j - 1)/(a - 1) (c j if a = 1), c here with the roundoff
    slack; the earliest j at which that bound reaches J is a logarithm. Rounded down and taken
    against J less a relative margin, so the answer errs early, never late. The platform's
    logarithm (within an ulp) is enough here: the margin of SLACK_J moves j by far more than an
    ulp does, and a promise only sets how far a run goes ahead, never a frame (the digest); the
    exactly rounded one (ncs.numeric.exact) cost half of each window's promise."""
    c = f.c + slack
    target = f.J * (1 - SLACK_J)
    if r >= target:
        return 0
    if f.log_a == 0:
        j = (target - r) / c if c > 0 else float(WINDOW_MAX)
    elif f.log_a > 0:
        q = c / (f.a - 1)
        j = math.log((target + q) / (r + q)) / f.log_a
    else:  # a stable mode: the bound tends to c / (1 - a) from r
        limit = c / (1 - f.a)
        if limit < target:
            return WINDOW_MAX
        j = math.log((limit - target) / (limit - r)) / f.log_a
    return max(0, math.ceil(j) - 1) if j < WINDOW_MAX + 1 else WINDOW_MAX


class Sensed(Protocol):
    """What the promises read of the sensor after its tick (ncs.roles.sensor.SensorRole), without changing it."""

    @property
    def errors(self) -> list[complex]: ...
    @property
    def in_flight(self) -> list[bool]: ...
    @property
    def state(self) -> tuple[float, ...]: ...
    @property
    def disturbance(self) -> tuple[float, ...]: ...
    @property
    def estimate(self) -> tuple[float, ...]: ...


class SensorPromises:
    """The sensor's promises to the channel, made after its last tick, and their check every tick.

    `promise(tick)`: per channel mode, the last tick through which it sends nothing (BLOCKED:
    until its packet in flight is acknowledged). `check(tick, frame)`: a packet at a tick some
    promise covered, or a one-tick move of z beyond the bound the promises rest on, fails the
    run naming both."""

    def __init__(self, design: Design, sensor: Sensed) -> None:
        self._sensor = sensor
        self._flows = flows(design)
        self._ticks = design.scenario.ticks
        self._committed = [-1] * len(self._flows)  # the latest tick each mode promised to keep quiet through
        self._since = [-1] * len(self._flows)  # the tick that promise was made at
        self._declared = design.scenario.plant.kind == "fmu"
        self._z_prev: list[complex] = []
        self._replay = replay_for(design)
        self._tubes: list[_Tube | None] = [None] * len(self._flows)
        self._w_prev: tuple[float, ...] = ()
        # per mode, the one-tick move of z the check lets pass without sizing the roundoff slack
        self._fast = [f.model_error + SLACK_J * f.J if self._replay is not None else f.c + SLACK_J * f.J
                      for f in self._flows]

    def _slack(self) -> float:
        s = self._sensor
        scale = max(map(abs, s.state), default=0.0) + max(map(abs, s.estimate), default=0.0)
        return SLACK_STATE * scale

    def promise(self, tick: int) -> tuple[int, ...]:
        out = []
        slack_state = self._slack()
        last = self._ticks - 1
        if self._replay is not None:
            self._replay.forget(tick)
        for f, z, in_flight in zip(self._flows, self._sensor.errors, self._sensor.in_flight):
            if f.period:
                quiet = (tick // f.period + 1) * f.period - 1
            elif in_flight:
                out.append(BLOCKED)
                continue
            elif self._replay is not None:
                quiet = self._replayed(tick, f, z, SLACK_J * f.J + slack_state * f.row_norm)
            else:
                quiet = tick + quiet_ticks(mode_norm(z), f, SLACK_J * f.J + slack_state * f.row_norm)
            quiet = min(quiet, last)
            if quiet > self._committed[f.slot]:
                self._committed[f.slot], self._since[f.slot] = quiet, tick
            out.append(self._committed[f.slot])
        return tuple(out)

    def _replayed(self, tick: int, f: ModeFlow, z: complex, slack: float) -> int:
        """The last tick through which the mode's tube stays below J: the tube of the last
        promise while z is still in it, else one made from z now."""
        assert self._replay is not None
        tube = self._tubes[f.slot]
        if tube is None or not tube.holds(tick, z):
            tube = self._tubes[f.slot] = _Tube(tick, z, f.model_error + slack)
        return tube.extend(f, self._replay, f.J * (1 - SLACK_J), min(tick + WINDOW_MAX, self._ticks - 1))

    def check(self, tick: int, frame: object) -> None:
        """Called after every tick, in tick order (it keeps the last tick's z and w)."""
        assert isinstance(frame, SensorFrame)  # the sensor's step returns one
        replay, w = self._replay, None
        if replay is not None:
            w, w_now = self._w_prev, replay.at(tick)  # w: the replay's w of the last tick
            if self._sensor.disturbance != w_now:
                raise PromiseBroken(
                    f"sensor: the promises replay the plant's disturbance stream, and the plant's w of tick {tick} "
                    f"{self._sensor.disturbance} is not the replay's {w_now}; set clock.windows = false "
                    "to run without windows")
            self._w_prev = w_now
        acked: tuple[int, ...] | list[int] = ()
        if frame.z_post:
            acked = [slot for slot, _ in frame.z_post]
            for slot in acked:
                # a reception (of a packet given up, on a lossy or late channel: ncs.scheme.acks) moved z:
                # the promise made from the old z ends at the delivery tick, where the channel ends it too
                self._committed[slot] = min(self._committed[slot], tick - 1)
        for p in frame.packets:
            if tick <= self._committed[p.slot]:
                raise PromiseBroken(
                    f"sensor: the promise of tick {self._since[p.slot]} 'no packet on channel mode {p.slot} "
                    f"through tick {self._committed[p.slot]}' is broken at tick {tick}: the mode triggered "
                    f"(|z| reached J = {self._flows[p.slot].J:.6g}) earlier than its per-tick bound allows; "
                    + self._advice())
        z = self._sensor.errors
        if self._z_prev:
            # replayed, w's share of the move is known and the rest is roundoff (and a declared model
            # error); from the bound alone, the whole move is within c
            for f, fast, z0, z1 in zip(self._flows, self._fast, self._z_prev, z):
                if f.period or f.slot in acked:
                    continue  # a sample, or a reception: z jumps there by design
                moved = z1 - f.e * z0 if w is None else z1 - f.e * z0 - f.share(w)
                if abs(moved) <= fast:
                    continue  # well inside the bound (abs: within an ulp of |.|): no need to size the slack
                allowed = fast + self._slack() * f.row_norm
                if mode_norm(moved) > allowed:
                    known = "" if w is None else " - (row_i Wd) w_k"
                    raise PromiseBroken(
                        f"sensor: the promises on channel mode {f.slot} rest on |z_(k+1) - e^(lambda dt) z_k{known}| "
                        f"<= {allowed:.6g} per tick, broken at tick {tick} (moved {mode_norm(moved):.6g}); "
                        + self._advice())
        self._z_prev = z

    def _advice(self) -> str:
        if self._declared:
            return ("the FMU moves z further than plant.fmu.model_error_bound declares: raise the bound, or "
                    "remove it to run without windows")
        return "the plant or its disturbance left the bound |w_j| <= M; set clock.windows = false to run without windows"
