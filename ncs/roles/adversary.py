"""The closed-loop adversary: the disturbance |w_j| <= M that watches the loop and does the most damage.

The paper's guarantees hold for every w with |w| <= M (eq. noiseupp), including one chosen from
the state of the loop. This one plays, per channel mode, the moves that hurt most:

* channel free (no packet of the mode in flight): push |z| (||z|| for a complex mode) up as
  fast as it can go, so |z| reaches J soonest after every reception: the most events, the
  largest R_tr (but see the third move);
* a packet in flight: push the error the controller will be left with, e(t) = z(t) - zbar(t),
  zbar(t) being the jump the controller would make if the packet arrived at t (eq. ctrlapp1, eq.
  zbar-tc-estimate, decoded from the packet's bits). e obeys e' = lambda e + (P^-1 w)_i like z
  itself, so pushing along e makes |z(t_c+)| = |e(t_c)| as large as it can be for every t_c at
  once. For a real mode e(t_s) = sign(z(t_s)) J (1 - e^{A (t_s - q)}): the push is
  M sign(z(t_s)) sign(q - t_s), eq. eq:jump-upp-suffpart's worst case (w is held over a tick, so
  the push of the crossing's tick acts past t_s too and can set the sign of e first).

A third move times the crossing, for a lone real channel mode whose packets carry timing bits:
the decoder's q is the centre of the timing cell that holds t_s, so the adversary slows |z| just
enough (a push below M, or against) for the crossing to fall just after a cell's left edge:
t_s - q = -delta, the largest timing error (eq. Quntrulesuff1), with e(t_s) of the sign the push
already has, so the rest of the crossing's tick and the flight push it further the same way (at
the right edge e(t_s) would point against the push still held over that tick). Every reception is
then near the worst eq. eq:jump-upp-suffpart allows, and the next cycle starts from the largest
error the decoder can leave. The wait costs up to one cell; it waits only when the next cycle is
shortened by more than that (most events first, as the free move wants).

The mode sees (P^-1 w)_i = row_i . w, so the push towards a direction d is the corner of the box
|w_j| <= M with w_j = M sign(Re(conj(d) row_ij)) (sign(row_i) for a real row: design.worst_vertex).
With several channel modes one w serves them all: the corner that maximizes the sum of the
modes' pushes, each relative to the most it can get (M_true of the mode).

It is the environment, not a role, so it may know everything the run knows; it knows it from
what the plant role sees, so that `ncs up` (the plant role in its own process) gives the same w as
`ncs sim`: x, and the controller's frame (u, the acknowledged slots, x^(t_k+)). From these it runs
private shadow copies of the sensor (whose inputs are exactly plant and controller frames) and of
the channel (whose input is the sensor's frame), all deterministic per seed, so it knows every
packet's t_s and bits, and the tick each is delivered at, as the real ones do.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from ncs.numeric import exact
from ncs.plants.disturbance import Vector
from ncs.roles.channel import ChannelRole
from ncs.roles.estimator import Estimator
from ncs.roles.frames import ControllerFrame, Delivery, PlantFrame
from ncs.roles.sensor import SensorRole
from ncs.scheme.design import ChannelMode, Design, worst_vertex
from ncs.scheme.mode_kinds import RealMode


def push_corner(rows: list[tuple[tuple[complex, ...], complex, float]], M: float, n: int) -> Vector:
    """The corner w of |w_j| <= M maximizing sum_i Re(conj(d_i) row_i . w)/(|d_i| M_i), for
    (row_i, d_i, M_i) triples: each mode pushed along its direction d_i, relative to the most it can see.

    A linear objective over a box peaks at the corner of its coefficients' signs (ties: +M)."""
    coefficients = [0.0] * n
    for row, d, most in rows:
        scale = abs(d) * most
        if scale == 0:
            continue
        unit = d.conjugate() / scale if isinstance(d, complex) else d / scale
        for j, c in enumerate(row):
            coefficients[j] += (unit * c).real
    return tuple([M if c >= 0 else -M for c in coefficients])


def timeable(cm: ChannelMode) -> bool:
    """Whether the crossing timer plays for this mode: real, unstable, event-triggered, with timing bits."""
    return isinstance(cm, RealMode) and cm.g >= 2 and cm.A > 0


class CrossingTimer:
    """The third move: w for a free real mode that puts its next crossing just after a cell's left edge.

    A full push from z crosses J at the earliest time t_e = t + ln((J + M/A)/(|z| + M/A))/A; the
    target is the first left edge of a timing cell after t_e (plus a thousandth of a cell, so the
    located t_s is inside it), or t_e itself when waiting does not pay (`_plan`). Each tick the
    push is the one that leaves, at the tick's end, the level from which a full push reaches J at
    the target, clipped to the box; in the tick that holds the target, the push that crosses J there."""

    def __init__(self, cm: ChannelMode, M: float, dt: float) -> None:
        self._cm, self._dt = cm, dt
        self._cell = cm.b * cm.gamma / 2 ** (cm.g - 2)  # eq. Quntrulesuff1: 2^(g-2) cells of b gamma
        self._corner = tuple(M * c for c in worst_vertex(cm.row))  # the mode sees M_true through it
        self._flow = exact.exp(cm.A * dt)
        self._gain = exact.expm1(cm.A * dt) / cm.A
        self._offset = cm.M_true / cm.A  # M/A of the mode
        self.target: float | None = None

    def push(self, tick: int, z: float) -> Vector:
        cm, t = self._cm, tick * self._dt
        size = abs(z)
        if size >= cm.J:
            return self._scaled(1.0 if z >= 0 else -1.0)
        earliest = t + exact.log((cm.J + self._offset) / (size + self._offset)) / cm.A
        if self.target is None or self.target + 0.01 * self._cell < earliest:
            self.target = self._plan(earliest)
        sign = 1.0 if z >= 0 else -1.0
        ahead = self.target - t - self._dt
        if ahead > 0:  # the level at the tick's end from which a full push crosses at the target
            level = (cm.J + self._offset) * exact.exp(-cm.A * ahead) - self._offset
            w = (sign * level - self._flow * z) / self._gain
        else:  # the target is inside this tick: cross J there
            tau = self.target - t
            w = (sign * cm.J - exact.exp(cm.A * tau) * z) * cm.A / exact.expm1(cm.A * tau)
        return self._scaled(max(-1.0, min(1.0, w / cm.M_true)))

    def _plan(self, earliest: float) -> float:
        """The crossing time to aim at: the next left edge if the wait buys a shorter next cycle than it
        costs, else the earliest crossing itself.

        A crossing at t_s leaves the error eps J with eps = |e^{A (t_s - q)} - 1| (q the cell's centre),
        and the next cycle lasts ln((J A + M)/(eps J A + M))/A (ncs.scheme.cycle): waiting for the edge
        pays when it is shorter than the difference this makes."""
        cm, cell = self._cm, self._cell
        index = math.floor(earliest / cell)
        edge = (index + 1.001) * cell

        def residual(t_s: float, centre: float) -> float:
            return abs(exact.expm1(cm.A * (t_s - centre)))

        now, then = residual(earliest, (index + 0.5) * cell), residual(edge, (index + 1.5) * cell)
        gain = exact.log((then * cm.J * cm.A + cm.M_true) / (now * cm.J * cm.A + cm.M_true)) / cm.A
        return edge if edge - earliest < gain else earliest

    def _scaled(self, fraction: float) -> Vector:
        """The corner that pushes the mode hardest, scaled: the mode sees fraction * M_true."""
        return tuple([fraction * c for c in self._corner])


class Adversary:
    """The draw w(t_k) of `plant.disturbance.kind = "adversarial"` (see the module's docstring)."""

    def __init__(self, design: Design) -> None:
        self._modes = design.channel_modes
        self._dt = design.dt
        self._M = design.scenario.plant.disturbance.bound
        self._n = design.scenario.plant.n
        self._sensor = SensorRole(design)
        self._channel = ChannelRole(design)
        self._estimator = Estimator(design)  # the controller's x^, rebuilt from its frames
        # per mode: the jump zbar(t_k) the packet in flight would cause, None while the channel is
        # free; it moves like the mode itself, zbar(t + dt) = e^{lambda dt} zbar(t), so it is
        # decoded once, when sent, and carried forward a tick at a time
        self._zbar: list[complex | None] = [None] * len(self._modes)
        self._flow = [exact.cexp(cm.eigenvalue * self._dt) if cm.is_complex else exact.exp(cm.A * self._dt)
                      for cm in self._modes]
        self._due: tuple[Delivery, ...] = ()  # what the shadow channel delivers at this tick
        lone = self._modes[0] if len(self._modes) == 1 else None
        self._timer = CrossingTimer(lone, self._M, self._dt) if lone is not None and timeable(lone) else None

    def __call__(self, tick: int, x: Vector, inputs: Mapping[str, object]) -> Vector:
        ctrl = inputs.get("controller")
        sent = self._sensor.step(tick, {"plant": PlantFrame(x, ()), "controller": ctrl})
        arriving, self._due = self._due, self._channel.step(tick, {"sensor": sent}).deliveries
        self._zbar = [None if zb is None else zb * flow for zb, flow in zip(self._zbar, self._flow)]
        for p in sent.packets:
            cm = self._modes[p.slot]
            if cm.event_triggered:  # the periodic baseline has no timing to attack: it only grows |z|
                self._zbar[p.slot] = cm.zbar_after(self._estimator.memory[p.slot], p.bits, tick, self._dt)
        est = self._estimator
        if ctrl is not None:
            assert isinstance(ctrl, ControllerFrame)
            est.xhat = ctrl.xhat  # x^(t_{k-1}+), then one tick of x^' = A x^ + B u
            est.advance()
        if arriving:  # the controller jumps at t_k: from now on that mode's channel is free
            est.receive(tick, arriving)
            for d in arriving:
                self._zbar[d.slot] = None
        errors = est.errors(x)
        if self._timer is not None:
            if self._zbar[0] is None:
                return self._timer.push(tick, errors[0].real)
            self._timer.target = None  # in flight: the next cycle gets its own target
        # along z while the mode's channel is free, along z - zbar while a packet flies
        directions = [z if zb is None else z - zb for z, zb in zip(errors, self._zbar)]
        return push_corner([(cm.row, d, cm.M_true) for cm, d in zip(self._modes, directions)], self._M, self._n)

