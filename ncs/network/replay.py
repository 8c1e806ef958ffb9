"""A network that decides nothing: each tick's step is given, as a recording holds it (`ncs analyze`
of many loops replays the network role over the recorded steps, so every loop's monitor reads the
fates the run's did), the medium's airtime its model's own."""

from __future__ import annotations

from fractions import Fraction

from ncs.network.base import Offer, SharedNetwork, Step


class Replayed(SharedNetwork):
    """The steps of `model`'s network as recorded: `give` each tick's before it is stepped."""

    def __init__(self, model: SharedNetwork) -> None:
        super().__init__(float(model.dt))
        self._model = model
        self._steps: dict[int, Step] = {}

    def give(self, tick: int, step: Step) -> None:
        """The step the network took at `tick`: what it dropped then and delivers at tick + 1."""
        self._steps[tick] = step

    def step(self, tick: int, offers: tuple[Offer, ...] | list[Offer] = ()) -> Step:
        return self._steps.pop(tick, Step())

    def airtime(self, bits: int) -> Fraction:
        return self._model.airtime(bits)
