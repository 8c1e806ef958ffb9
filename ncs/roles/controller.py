"""Controller / decoder role: decode each delivery (Algorithm 2), jump (eq. eq:jumpst), u = -K x^."""

from __future__ import annotations

from collections.abc import Mapping

from ncs.roles.dataflow import Plain
from ncs.roles.estimator import Estimator
from ncs.roles.frames import ChannelFrame, ControllerFrame
from ncs.scheme.design import Design


class ControllerRole(Plain):
    name = "controller"

    def __init__(self, design: Design) -> None:
        self._estimator = Estimator(design)

    def step(self, tick: int, inputs: Mapping[str, object]) -> ControllerFrame:
        channel = inputs["channel"]
        est = self._estimator
        received: tuple[int, ...] = ()
        if channel is not None:
            assert isinstance(channel, ChannelFrame)
            if channel.deliveries:
                est.receive(tick, channel.deliveries)
                received = tuple(d.slot for d in channel.deliveries)
        u = est.control()
        xhat = est.xhat
        est.advance()
        return ControllerFrame(u, received, xhat)

    def close(self) -> None:
        pass
