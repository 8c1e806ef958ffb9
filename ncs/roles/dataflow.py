"""The run's dataflow graph: who reads whose frame, with what lookahead, in one place.

Consumer role -> {producer role: lookahead L}: at tick k the consumer reads the producer's frame
of tick k - L (None before the run starts). Every edge carries one frame per tick, and a role
computes tick k as soon as it holds all its inputs for tick k (a conservative, null-message
dataflow): no global barrier, and nothing depends on how processes are scheduled. Every cycle
of the graph has a lookahead-1 edge, so it cannot deadlock.
"""

from __future__ import annotations

from typing import Protocol

from ncs.roles.frames import ChannelFrame, HoldFrame, SensorFrame

INPUTS: dict[str, dict[str, int]] = {
    "plant": {"controller": 1},  # u_{k-1}, held over [t_{k-1}, t_k)
    "sensor": {"plant": 0, "controller": 1},  # x(t_k); the acknowledgement of tick k-1
    "channel": {"sensor": 0},  # the packets sent at t_k
    "controller": {"channel": 1},  # what the channel emitted at k-1 is due at k
}

# an order in which one process can compute a tick, keeping one frame per role: every lookahead-0
# producer steps before its consumer, every lookahead-1 producer after it (so when a role steps,
# the latest frame of each of its producers is exactly the one it must read)
ORDER: tuple[str, ...] = ("plant", "sensor", "controller", "channel")

# Over Zenoh a producer sends its consumers only the frames that carry what they read: the
# channel reads only the sensor's packets, the controller only the channel's deliveries (the
# recorder gets every frame whole, in the log); plant and controller frames always matter.
# EVENTS: the field that makes a frame worth sending; EMPTY: what a consumer reads for one not sent.
# A shared network's holds (ncs.roles.network) go to each loop's sensor the same way, "hold".
EVENTS: dict[str, str] = {"sensor": "packets", "channel": "deliveries", "hold": "holds"}
EMPTY: dict[str, object] = {"sensor": SensorFrame((), (), ()), "channel": ChannelFrame(()), "hold": HoldFrame(())}


class Promises(Protocol):
    """What a role promises its consumers about its next frames, and the check that it keeps its
    word (the sensor's, ncs.roles.promises.SensorPromises; docs/distributed.md, "Windows")."""

    def promise(self, tick: int) -> tuple[int, ...]:
        """After `tick`: per channel mode, the last tick through which the role sends nothing."""
        ...

    def check(self, tick: int, frame: object) -> None:
        """After every tick, in tick order: the frame keeps every promise made (else it raises)."""
        ...


class Role(Protocol):
    """One role of the loop, as every runner drives it; what a runner needs to know of it beyond its
    steps, the role declares here (a runner never asks which role it is)."""

    name: str

    def step(self, tick: int, inputs: dict[str, object]) -> object: ...

    def close(self) -> None: ...

    def promises(self) -> Promises | None:
        """What the role promises about its frames beyond its last tick, for a run in windows
        (None: nothing; its consumers wait for each of its frames)."""
        ...

    def quiet_through(self, promise: tuple[int, ...], blocked: int) -> int:
        """The last tick through which a producer's `promise` (one tick per channel mode, or
        `blocked`) says the producer's frames are empty, as this role reads it (-1: it reads none)."""
        ...


class Plain:
    """The `Role` defaults of a role that promises nothing and reads no promise."""

    def promises(self) -> Promises | None:
        return None

    def quiet_through(self, promise: tuple[int, ...], blocked: int) -> int:
        return -1
