"""Sensor / encoder role: the trigger of eq. eq:ets (eq:etsHHD) and the encoder of Algorithm 1.

A channel mode triggers when |z| (||z|| for a complex mode) reaches J, and only once its
previous packet is acknowledged, or given up when its acknowledgement is overdue (ncs.scheme.acks).
The plant is sampled at ticks, so |z| is found at or above J one tick late; with
`scheme.localize` the sensor locates the crossing inside the tick and encodes that time, so
that z(t_s) = +-J as the decoder assumes. Between two ticks u and w are constant, so
z(t_{k-1} + tau) = e^{A tau} z_{k-1} + w (e^{A tau} - 1)/A with the w that links z_{k-1} to z_k:
for the linear plant the located time is exact, for other plants a close approximation.
"""

from __future__ import annotations

from collections.abc import Mapping

from ncs.numeric import exact
from ncs.roles.dataflow import Plain
from ncs.roles.estimator import Estimator
from ncs.roles.frames import ControllerFrame, Packet, PlantFrame, SensorFrame
from ncs.roles.promises import SensorPromises, windows_off_reason
from ncs.scheme.acks import AckPolicy
from ncs.scheme.design import ChannelMode, Design
from ncs.scheme.mode_kinds import mode_norm


def _flow(lam: complex, tau: float) -> tuple[complex, complex]:
    """(e^{lam tau}, (e^{lam tau} - 1)/lam): how z and a unit disturbance move z over tau.

    A real lam stays in float arithmetic, from one expm1 (stable as lam tau -> 0)."""
    if lam.imag == 0:
        x = lam.real * tau
        m = exact.expm1(x)
        return 1.0 + m, tau if x == 0 else tau * (m / x)
    e = exact.cexp(lam * tau)
    return e, (e - 1) / lam


def locate_crossing(z0: complex, z1: complex, lam: complex, J: float, dt: float) -> tuple[float, complex]:
    """The first tau in [0, dt] with |z(t_{k-1} + tau)| = J, and z there, given z0 = z(t_{k-1}), z1 = z(t_k)."""
    e_dt, g_dt = _flow(lam, dt)
    w = (z1 - e_dt * z0) / g_dt

    def z(tau: float) -> complex:
        e, g = _flow(lam, tau)
        return e * z0 + w * g

    if mode_norm(z0) >= J:
        return 0.0, z0
    lo, hi = 0.0, dt
    for _ in range(60):  # to the last bit of dt
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (lo, mid) if mode_norm(z(mid)) >= J else (mid, hi)
    return hi, z(hi)


def _reported(z: complex) -> float:
    """What the sensor's frame carries: z for a real mode, ||z|| for a complex one."""
    return z if isinstance(z, float) else exact.modulus(z)


class SensorRole(Plain):
    name = "sensor"

    def __init__(self, design: Design) -> None:
        self._design = design
        self._modes = design.channel_modes
        self._dt = design.dt
        self._localize = design.scenario.scheme.localize
        self._estimator = Estimator(design)
        # a delivery within gamma is acknowledged D + 1 ticks after it left at the latest
        self._acks = AckPolicy(len(self._modes), design.scenario.max_delay_ticks + 1)
        self._x_prev: tuple[float, ...] = ()
        self._w: tuple[float, ...] = ()
        self._z_prev: list[complex] = [0.0] * len(self._modes)
        self._held = [0] * len(self._modes)  # per mode: the tick its acknowledgement reaches it on a shared network
        self._holding = [-1] * len(self._modes)  # per mode: the tick of the packet `_held` waits for
        self._recover = [False] * len(self._modes)  # per mode: a packet was given up, the next one recovers

    def step(self, tick: int, inputs: Mapping[str, object]) -> SensorFrame:
        plant = inputs["plant"]
        assert isinstance(plant, PlantFrame)
        est = self._estimator
        post: list[tuple[int, float]] = []
        if tick > 0:
            ctrl = inputs["controller"]
            assert isinstance(ctrl, ControllerFrame)
            if ctrl.received:
                self._acknowledged(tick, ctrl)
                for s in ctrl.received:
                    self._z_prev[s] = est.error(self._modes[s], self._x_prev)
                    post.append((s, _reported(self._z_prev[s])))
            est.advance()
            for s in self._acks.expire(tick):
                self._recover[s] = self._modes[s].recovery is not None
        x = plant.x
        z = est.errors(x)
        packets = []
        for cm, z_now in zip(self._modes, z):
            s = cm.slot
            busy = self._acks.in_flight[s] is not None or tick < self._held[s]
            if not cm.due(tick, z_now, busy):  # eq. eq:ets, or the baseline's schedule
                continue
            if self._recover[s] and cm.recovery is not None:  # ncs.scheme.recovery: t_s is this tick
                self._recover[s] = False
                packet = Packet(s, cm.recovery.encode(z_now, tick), tick * self._dt)
            else:
                t_s, z_s = self._trigger(tick, cm, self._z_prev[s], z_now) if cm.event_triggered else (tick * self._dt, z_now)
                packet = Packet(s, cm.encode_after(est.memory[s], z_s, t_s, tick), t_s)
            self._acks.sent(s, packet.bits, tick)
            packets.append(packet)
        self._x_prev = x
        self._w = plant.w
        self._z_prev = z
        return SensorFrame(tuple(packets), tuple(map(_reported, z)), tuple(post))

    def hold(self, slot: int, sent: int, until: int) -> None:
        """A shared network's acknowledgement of mode `slot`'s packet sent at `sent` reaches the
        sensor at tick `until`, later than the tick after its delivery (ncs.roles.network): the
        mode waits for it, as for any acknowledgement, but no longer than its time-out. A hold of the
        packet already held moves its end, after the delivery too (a model that learns of the
        acknowledgement only as it arrives holds the mode a tick further at each step: ncs.roles.network)."""
        in_flight = self._acks.in_flight[slot]
        if (in_flight is not None and in_flight.tick == sent) or self._holding[slot] == sent:
            self._holding[slot] = sent
            self._held[slot] = min(until, sent + self._acks.timeout)

    def promises(self) -> SensorPromises | None:
        """The sensor's promises to the channel (a run in windows), unless the scenario keeps it from them."""
        return None if windows_off_reason(self._design) is not None else SensorPromises(self._design, self)

    # what the window promises (ncs.roles.promises) read after a tick, without changing it
    @property
    def errors(self) -> list[complex]:
        """z of every channel mode at the last tick (complex for a complex mode)."""
        return self._z_prev

    @property
    def in_flight(self) -> list[bool]:
        """Per channel mode: a packet sent and not yet acknowledged."""
        return [p is not None for p in self._acks.in_flight]

    @property
    def state(self) -> tuple[float, ...]:
        return self._x_prev

    @property
    def disturbance(self) -> tuple[float, ...]:
        """w over the last tick, as the plant's frame carried it."""
        return self._w

    @property
    def estimate(self) -> tuple[float, ...]:
        return self._estimator.xhat

    def _acknowledged(self, tick: int, ctrl: ControllerFrame) -> None:
        """The controller's receptions at t_{k-1}: the jumps of the packets in flight; or, when a
        packet given up may be among them, x^ as the controller's frame gives it (ncs.scheme.acks)."""
        est, acks = self._estimator, self._acks
        if acks.plain(ctrl.received):
            est.receive(tick - 1, [(s, acks.acknowledge(s)) for s in ctrl.received])
            return
        found = acks.resolve(ctrl.received, lambda deliveries: est.jumped(tick - 1, deliveries), ctrl.xhat)
        est.remember(tick - 1, found)  # the decoder's memory after the packets found (none found: as it was)
        est.xhat = ctrl.xhat

    def _trigger(self, tick: int, cm: ChannelMode, z_prev: complex, z_now: complex) -> tuple[float, complex]:
        """(t_s, z(t_s)): the located crossing, or the tick itself."""
        if not self._localize or tick == 0:
            return tick * self._dt, z_now
        tau, z_s = locate_crossing(z_prev, z_now, cm.eigenvalue, cm.J, self._dt)
        return (tick - 1) * self._dt + tau, z_s

    def close(self) -> None:
        pass
