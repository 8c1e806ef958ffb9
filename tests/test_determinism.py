"""Same scenario and seed, same trace; another seed, another trace; both estimator copies agree."""

from __future__ import annotations

from ncs.numeric.linmap import compile_dot
from ncs.roles.dataflow import ORDER
from ncs.roles.frames import ControllerFrame, PlantFrame, SensorFrame
from ncs.runtime.roster import make_role
from ncs.scheme import design
from ncs.transport import memory

from support import load, sim


def test_same_seed_same_digest() -> None:
    a = sim("pendulum.toml", "seed=7")
    b = sim("pendulum.toml", "seed=7")
    assert a["digest"] == b["digest"] and a == b


def test_other_seed_other_digest() -> None:
    assert sim("pendulum.toml", "seed=7")["digest"] != sim("pendulum.toml", "seed=8")["digest"]


def test_sensor_copy_of_the_estimate_agrees_to_the_bit() -> None:
    """z(t_c+) as the sensor computes it from its own x^ equals x(t_c) - x^(t_c+) of the controller."""
    d = design.build(load("pendulum.toml", 'plant.disturbance.kind="constant"'))
    row = compile_dot(d.channel_modes[0].row)
    roles = {name: make_role(name, d) for name in ORDER}
    history: dict[int, tuple[PlantFrame, ControllerFrame]] = {}
    checked = []

    def observe(tick: int, frames: dict[str, object]) -> None:
        plant, sensor, ctrl = frames["plant"], frames["sensor"], frames["controller"]
        assert isinstance(plant, PlantFrame) and isinstance(sensor, SensorFrame) and isinstance(ctrl, ControllerFrame)
        history[tick] = (plant, ctrl)
        for _, z_post in sensor.z_post:
            x, c = history[tick - 1]
            assert z_post == row(x.x) - row(c.xhat)  # bit-equal, not approximately
            checked.append(tick)

    memory.run(roles, d.scenario.ticks, observe)
    assert len(checked) > 10
