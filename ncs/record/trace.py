"""A run tick by tick, as numpy arrays: what `ncs.simulate(..., trace=True)` and `ncs.open_recording` give.

`Trace.observe` is an observer of a run (ncs.runtime.local.simulate): it keeps, per tick, the
plant's state x and disturbance w, the controller's command u and estimate x^, each channel
mode's z (||z|| if complex) and the bits sent; `arrays` stacks them once the run is over.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ncs.roles.frames import ControllerFrame, PlantFrame, SensorFrame

if TYPE_CHECKING:
    import pandas


@dataclass
class Trace:
    """Every tick of a run. Fields, once `arrays` is called: t (s), x, w, xhat (ticks x states),
    u (ticks x inputs), z and bits (ticks x channel modes; bits 0 where no packet left)."""

    dt: float
    states: tuple[str, ...]
    modes: int
    header_bits: int = 0
    _rows: dict[str, list[Any]] = field(default_factory=lambda: {k: [] for k in ("x", "w", "u", "xhat", "z", "bits")})

    def observe(self, tick: int, frames: Mapping[str, object]) -> None:
        plant, sensor, ctrl = frames["plant"], frames["sensor"], frames["controller"]
        assert isinstance(plant, PlantFrame) and isinstance(sensor, SensorFrame) and isinstance(ctrl, ControllerFrame)
        rows = self._rows
        rows["x"].append(plant.x)
        rows["w"].append(plant.w)
        rows["u"].append(ctrl.u)
        rows["xhat"].append(ctrl.xhat)
        rows["z"].append(sensor.z)
        bits = [0] * self.modes
        for p in sensor.packets:
            bits[p.slot] = len(p.bits) + self.header_bits
        rows["bits"].append(bits)

    @property
    def ticks(self) -> int:
        return len(self._rows["x"])

    def arrays(self) -> dict[str, np.ndarray]:
        n = self.ticks
        out = {"t": np.arange(n) * self.dt}
        for key, rows in self._rows.items():
            width = self.modes if key in ("z", "bits") else len(rows[0]) if rows else 0
            out[key] = np.asarray(rows, dtype=np.int64 if key == "bits" else float).reshape(n, width)
        return out

    def __getattr__(self, name: str) -> np.ndarray:
        if name in ("t", "x", "w", "u", "xhat", "z", "bits"):
            return self.arrays()[name]
        raise AttributeError(name)

    def to_pandas(self) -> pandas.DataFrame:
        """One row per tick: t, then x.<state>, w.<state>, xhat.<state>, u<i>, z<mode>, bits<mode>."""
        import pandas as pd  # an optional extra: ncs[pandas]

        a = self.arrays()
        columns: dict[str, Any] = {"t": a["t"]}
        for key in ("x", "w", "xhat"):
            columns |= {f"{key}.{name}": a[key][:, j] for j, name in enumerate(self.states)}
        columns |= {f"u{j + 1}": a["u"][:, j] for j in range(a["u"].shape[1])}
        for key in ("z", "bits"):
            columns |= {f"{key}{j + 1}": a[key][:, j] for j in range(self.modes)}
        return pd.DataFrame(columns, index=pd.RangeIndex(self.ticks, name="tick"))
