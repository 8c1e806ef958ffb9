"""Sensor / encoder role: the trigger of eq. eq:ets and the encoder of Algorithm 1.

A channel mode triggers when |z| reaches J, and only once its previous packet is acknowledged.
The plant is sampled at ticks, so |z| is found at or above J one tick late; with
`scheme.localize` the sensor locates the crossing inside the tick and encodes that time, so
that z(t_s) = +-J as the decoder assumes. Between two ticks u and w are constant, so
z(t_{k-1} + tau) = e^{A tau} z_{k-1} + w (e^{A tau} - 1)/A with the w that links z_{k-1} to z_k:
for the linear plant the located time is exact, for other plants a close approximation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from ncs import coding
from ncs.design import ChannelMode, Design
from ncs.roles.estimator import Estimator
from ncs.roles.frames import ControllerFrame, Packet, PlantFrame, SensorFrame
from ncs.theory import growth


def locate_crossing(z0: float, z1: float, A: float, J: float, dt: float) -> float:
    """The first tau in [0, dt] with |z(t_{k-1} + tau)| = J, given z0 = z(t_{k-1}), z1 = z(t_k)."""
    e = math.exp(A * dt)
    w = (z1 - e * z0) / growth(A, dt)

    def over(tau: float) -> bool:
        return abs(math.exp(A * tau) * z0 + w * growth(A, tau)) >= J

    if over(0.0):
        return 0.0
    lo, hi = 0.0, dt
    for _ in range(60):  # to the last bit of dt
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (lo, mid) if over(mid) else (mid, hi)
    return hi


class SensorRole:
    name = "sensor"

    def __init__(self, design: Design) -> None:
        self._modes = design.channel_modes
        self._dt = design.dt
        self._localize = design.scenario.scheme.localize
        self._estimator = Estimator(design)
        self._in_flight: list[Packet | None] = [None] * len(self._modes)
        self._x_prev: tuple[float, ...] = ()
        self._z_prev: list[float] = [0.0] * len(self._modes)

    def step(self, tick: int, inputs: Mapping[str, object]) -> SensorFrame:
        plant = inputs["plant"]
        assert isinstance(plant, PlantFrame)
        est = self._estimator
        post: list[tuple[int, float]] = []
        if tick > 0:
            ctrl = inputs["controller"]
            assert isinstance(ctrl, ControllerFrame)
            if ctrl.received:
                est.receive(tick - 1, [(s, self._packet(s).bits) for s in ctrl.received])
                for s in ctrl.received:
                    self._in_flight[s] = None
                    self._z_prev[s] = est.error(self._modes[s], self._x_prev)
                    post.append((s, self._z_prev[s]))
            est.advance()
        x = plant.x
        z = [est.error(cm, x) for cm in self._modes]
        packets = []
        for cm, z_now in zip(self._modes, z):
            s = cm.slot
            if self._in_flight[s] is None and abs(z_now) >= cm.J:
                t_s = self._trigger_time(tick, cm, self._z_prev[s], z_now)
                packet = Packet(s, coding.encode_real(z_now, t_s, cm.g, cm.b, cm.gamma), t_s)
                self._in_flight[s] = packet
                packets.append(packet)
        self._x_prev = x
        self._z_prev = z
        return SensorFrame(tuple(packets), tuple(z), tuple(post))

    def _packet(self, slot: int) -> Packet:
        packet = self._in_flight[slot]
        if packet is None:
            raise RuntimeError(f"acknowledgement for mode slot {slot}, which has no packet in flight")
        return packet

    def _trigger_time(self, tick: int, cm: ChannelMode, z_prev: float, z_now: float) -> float:
        if not self._localize or tick == 0:
            return tick * self._dt
        return (tick - 1) * self._dt + locate_crossing(z_prev, z_now, cm.A, cm.J, self._dt)

    def close(self) -> None:
        pass
