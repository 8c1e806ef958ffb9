"""The messages roles exchange, one frame per role per tick (empty fields when nothing happens)."""

from __future__ import annotations

from typing import NamedTuple

Vector = tuple[float, ...]


class PlantFrame(NamedTuple):
    x: Vector  # x(t_k)
    w: Vector  # the disturbance held over [t_k, t_{k+1})


class Packet(NamedTuple):
    slot: int  # which channel mode triggered
    bits: str  # the payload, g characters of '0'/'1'
    t_s: float  # the triggering time encoded in the bits (recorded; the channel never forwards it)


class SensorFrame(NamedTuple):
    packets: tuple[Packet, ...]  # sent at this tick
    z: Vector  # z of every channel mode at t_k (||z|| if complex), before a reception at t_k is known
    z_post: tuple[tuple[int, float], ...]  # (slot, z(t_c+), ||.|| if complex) for receptions acknowledged now


class Delivery(NamedTuple):
    slot: int
    bits: str


class ChannelFrame(NamedTuple):
    deliveries: tuple[Delivery, ...]  # due at the next tick; the controller learns t_c from that alone


class ControllerFrame(NamedTuple):
    u: Vector  # u_k, held over [t_k, t_{k+1})
    received: tuple[int, ...]  # slots received at t_k: the acknowledgement the sensor relies on
    xhat: Vector  # x^(t_k+), after the jumps



class HoldFrame(NamedTuple):
    """What a shared network tells one loop's sensor at a tick (`ncs up` of many loops): per mode
    whose acknowledgement reaches the sensor later than the tick after its delivery,
    (slot, tick the packet was sent at, tick the acknowledgement arrives) (ncs.roles.network)."""

    holds: tuple[tuple[int, int, int], ...]
